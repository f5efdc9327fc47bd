"""``vid2gait demo [-o OUT]``: make a small synthetic video folder and run everything on it."""

from __future__ import annotations

import argparse
import sys

from . import progress_enabled

__all__ = ["add_parser"]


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
    bars = BatchBars(enabled=progress_enabled(args))
    try:
        batch = run_demo(progress=bars.batch, video_progress=bars.video, **kwargs)
    finally:
        bars.close()
    return report(batch)
