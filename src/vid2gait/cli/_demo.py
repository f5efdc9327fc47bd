"""``vid2gait demo [-o OUT] [--real]``: make a small synthetic video folder (and, with ``--real``, a clip of
real footage beside it) and run everything on it."""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from . import progress_enabled

__all__ = ["REAL_CLIP", "add_parser", "add_real_clip"]

#: The real clip of ``--real``: 8.5 s of OpenCV's vtest.avi (frames 480-565, a woman in a red top walking
#: left across a path, 73 px tall, another pedestrian entering at the end; 10 fps, cropped to 380x140;
#: provenance and licence in ``fixtures/people/README.md``). Found in a source checkout only.
REAL_CLIP = Path(__file__).resolve().parents[3] / "fixtures" / "people" / "vtest_walker.mp4"
#: Its name in the demo's video folder.
REAL_NAME = "real_vtest_walker"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``demo``; defaults live in :func:`vid2gait.pipeline.run_demo`."""
    p = subparsers.add_parser(
        "demo",
        help="make a synthetic video folder (a walk and a run) and run everything on it",
        description="Render two short synthetic clips (a walk on a plain background, a run on clutter, "
        "320x240, with keypoints), then track, model, synthesize and report on them as `vid2gait run` "
        "does. Prints where the report is.",
        argument_default=argparse.SUPPRESS,
    )
    p.add_argument("-o", "--out", dest="out_dir", metavar="OUT", help="output folder (default demo_out)")
    p.add_argument("--jobs", type=int, metavar="N", help="videos processed in parallel")
    p.add_argument("--seed", type=int, dest="rng", metavar="S", help="random seed")
    p.add_argument("--overwrite", action="store_true", help="redo finished videos")
    p.add_argument("--real", action="store_true",
                   help="also a clip of real footage (vtest.avi, a walker among pedestrians), tracked with "
                   "automatic initialisation; its verdict is in the report (not 'ok' today: the legs of a "
                   "73-px walker at 10 fps are not yet a trustworthy gait, so the demo exits 1)")
    p.set_defaults(func=_main)
    return p


def _main(args: argparse.Namespace) -> int:
    from ..pipeline import run_demo
    from ._progress import BatchBars
    from ._run import check_arguments, report

    kwargs = {k: getattr(args, k) for k in ("out_dir", "jobs", "rng", "overwrite") if hasattr(args, k)}
    problem = check_arguments(kwargs)
    if problem:
        print(f"vid2gait demo: {problem}", file=sys.stderr)
        return 2
    if getattr(args, "real", False):
        try:
            add_real_clip(kwargs.get("out_dir"))
        except FileNotFoundError as exc:
            print(f"vid2gait demo: {exc}", file=sys.stderr)
            return 2
    bars = BatchBars(enabled=progress_enabled(args))
    try:
        batch = run_demo(progress=bars.batch, video_progress=bars.video, **kwargs)
    finally:
        bars.close()
    return report(batch)


def add_real_clip(out_dir: str | None = None, clip: Path = REAL_CLIP) -> Path:
    """Copy the real clip into the demo's video folder (``out_dir/videos``; the demo's default folder
    where None), beside the rendered ones, without keypoints: it is tracked automatically.

    Raises
    ------
    FileNotFoundError
        The clip is not there (an installed package carries no fixtures: ``--real`` needs a checkout).
    """
    import inspect

    from ..pipeline import run_demo

    if not clip.is_file():
        raise FileNotFoundError(f"--real needs the real clip {clip}, which is not there (it comes with a "
                                "source checkout of vid2gait, not with the installed package)")
    out = Path(out_dir if out_dir is not None else inspect.signature(run_demo).parameters["out_dir"].default)
    videos = out / "videos"
    videos.mkdir(parents=True, exist_ok=True)
    target = videos / f"{REAL_NAME}{clip.suffix}"
    if not target.is_file():
        shutil.copyfile(clip, target)
    return target
