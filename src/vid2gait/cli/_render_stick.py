"""``vid2gait render-stick OUT``: a synthetic stick-figure video with its ground truth."""

from __future__ import annotations

import argparse
import logging
import re

__all__ = ["add_parser"]

logger = logging.getLogger(__name__)


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(
            f"size must look like WIDTHxHEIGHT, for example 320x240; got {text!r}"
        )
    return int(m.group(1)), int(m.group(2))


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``render-stick``. Options left out take the defaults of ``vid2gait.synthetic``."""
    p = subparsers.add_parser(
        "render-stick",
        help="render a synthetic walking/running stick figure with known angles",
        description="Write OUT/video.mp4 (or OUT/frames/), OUT/angles.csv (the true angles and root "
        "pose) and OUT/keypoints.json (frame 0). Defaults are those of vid2gait.synthetic.render_gait.",
    )
    p.add_argument("out", metavar="OUT", help="output folder")
    p.add_argument("--gait", choices=("walk", "run"), default=None, help="gait (default walk)")
    p.add_argument("--frames", type=int, default=None, metavar="N", help="number of frames (default 90)")
    p.add_argument("--fps", type=float, default=None, help="frame rate (default 30)")
    p.add_argument("--size", type=_size, default=None, metavar="WxH", help="frame size (default 320x240)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="random seed (default 0, as run: the same command gives the same files)")
    p.add_argument("--facing", choices=("left", "right"), default=None, help="walking direction")
    p.add_argument("--yaw", type=float, default=None, metavar="DEG", help="oblique view angle, degrees")
    p.add_argument("--noise", type=float, default=None, metavar="SIGMA", help="sensor noise, grey levels")
    p.add_argument("--blur", type=float, default=None, metavar="SIGMA", help="Gaussian blur, pixels")
    p.add_argument("--background", choices=("plain", "texture", "clutter"), default=None)
    p.add_argument("--texture", choices=("plain", "textured"), default=None, help="limb appearance")
    p.add_argument("--same-shade", action="store_true", default=None, help="near and far limbs alike")
    p.add_argument("--in-place", action="store_true", default=None, help="walk on the spot")
    p.add_argument("--frame-folder", action="store_true", help="write PNG frames instead of video.mp4")
    p.add_argument("--thickness", type=float, default=None, metavar="K", help="limb thickness factor")
    p.add_argument("--variability", type=float, default=None, help="stride-to-stride variability scale")
    p.add_argument("--stride-length", type=float, default=None, metavar="UNITS",
                   help="distance per stride in thigh lengths (about 2.9 walking, 4.8 running "
                   "keeps the stance foot still)")
    p.set_defaults(func=_run)
    return p


_OPTION_MAP = {
    "gait": "gait",
    "frames": "n_frames",
    "fps": "fps",
    "size": "size",
    "seed": "rng",
    "facing": "facing",
    "yaw": "yaw_deg",
    "noise": "noise_sigma",
    "blur": "blur_sigma",
    "background": "background",
    "texture": "texture",
    "same_shade": "same_shade",
    "in_place": "in_place",
    "thickness": "limb_thickness",
    "variability": "variability",
    "stride_length": "stride_length",
}


def _run(args: argparse.Namespace) -> int:
    from ..synthetic import render_gait

    kwargs = {api: getattr(args, cli) for cli, api in _OPTION_MAP.items() if getattr(args, cli) is not None}
    try:
        video = render_gait(**kwargs)  # type: ignore[arg-type]
    except ValueError as exc:
        logger.error("render-stick: %s", exc)
        return 2
    out = video.save(args.out, frame_folder=args.frame_folder)
    print(f"wrote {out} ({video.n_frames} frames, with angles.csv and keypoints.json)")
    return 0
