"""``vid2gait render-person OUT --motion FILE``: real mocap as a clothed person on a photograph."""

from __future__ import annotations

import argparse
import logging

from ._render_stick import _size

__all__ = ["add_parser"]

logger = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``render-person``. Options left out take the defaults of ``render_person``."""
    p = subparsers.add_parser(
        "render-person",
        help="render a mocap take as a clothed person on a photograph, with its true angles",
        description="Write OUT/video.mp4 (or OUT/frames/), OUT/angles.csv (the mocap's sagittal angles "
        "and the root pose) and OUT/keypoints.json (frame 0), like render-stick. Defaults are those of "
        "vid2gait.synthetic.person.render_person.",
    )
    p.add_argument("out", metavar="OUT", help="output folder")
    p.add_argument("--motion", required=True, metavar="FILE", help="a .bvh or .amc take")
    p.add_argument(
        "--asf", metavar="FILE", help="the ASF skeleton of an .amc take (default: found beside it)"
    )
    p.add_argument("--gait", choices=("walk", "run"), default=None, help="gait label (default: inferred)")
    p.add_argument("--size", type=_size, default=None, metavar="WxH", help="frame size (default 320x240)")
    p.add_argument("--facing", choices=("left", "right"), default=None, help="walking direction")
    p.add_argument("--yaw", type=float, default=None, metavar="DEG", help="oblique view angle, degrees")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="random seed (default: fresh entropy)")
    p.add_argument("--frames", type=int, default=None, metavar="N", help="frames to render (default all)")
    p.add_argument("--start", type=int, default=None, metavar="K", help="first frame of the take")
    p.add_argument("--fps", type=float, default=None, help="frame rate (default 30)")
    p.add_argument("--in-place", action="store_true", default=None, help="walk on the spot")
    p.add_argument(
        "--second-person",
        action="store_true",
        default=None,
        help="a second person farther away, walking the other way",
    )
    p.add_argument(
        "--second-motion",
        metavar="FILE",
        default=None,
        help="the second person's take (implies --second-person; default: the same take)",
    )
    p.add_argument("--background", choices=("photo", "plain"), default=None)
    p.add_argument("--shade", action=argparse.BooleanOptionalAction, default=None, help="sun and shade")
    p.add_argument("--shadow", action=argparse.BooleanOptionalAction, default=None, help="shadows")
    p.add_argument("--long-hair", action=argparse.BooleanOptionalAction, default=None, help="hair length")
    p.add_argument("--noise", type=float, default=None, metavar="SIGMA", help="sensor noise, grey levels")
    p.add_argument(
        "--codec",
        default=None,
        metavar="FOURCC",
        help="encode/decode through this fourcc (default mp4v); 'none' for no compression",
    )
    p.add_argument("--frame-folder", action="store_true", help="write PNG frames instead of video.mp4")
    p.set_defaults(func=_run)
    return p


_OPTION_MAP = {
    "gait": "gait",
    "size": "size",
    "facing": "facing",
    "yaw": "yaw_deg",
    "seed": "rng",
    "frames": "n_frames",
    "start": "start",
    "fps": "fps",
    "in_place": "in_place",
    "background": "background",
    "shade": "shade",
    "shadow": "shadow",
    "long_hair": "long_hair",
    "noise": "noise_sigma",
}


def _run(args: argparse.Namespace) -> int:
    from ..synthetic.person import render_person

    kwargs = {api: getattr(args, cli) for cli, api in _OPTION_MAP.items() if getattr(args, cli) is not None}
    if args.codec is not None:
        kwargs["codec"] = None if args.codec.lower() == "none" else args.codec
    if args.second_motion is not None:
        kwargs["second_person"] = args.second_motion
    elif args.second_person:
        kwargs["second_person"] = True
    try:
        video = render_person(args.motion, asf=args.asf, **kwargs)  # type: ignore[arg-type]
    except ValueError as exc:
        if type(exc) is not ValueError:  # FileFormatError and friends: exit 1 via main()
            raise
        logger.error("render-person: %s", exc)
        return 2
    out = video.save(args.out, frame_folder=args.frame_folder)
    logger.info("render-person: wrote %d frames to '%s'", video.n_frames, out)
    return 0
