"""``vid2gait synth MODEL_DIR -n FRAMES -o OUT``: synthesize a gait from a fitted model."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

__all__ = ["add_parser"]

logger = logging.getLogger(__name__)


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"FRAMES must be a positive integer; got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"FRAMES must be a positive integer; got {n}")
    return n


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``synth``."""
    p = subparsers.add_parser(
        "synth",
        help="synthesize a gait from a fitted model",
        description="Simulate a fitted model (vid2gait fit) for FRAMES frames, starting from its own "
        "initial frames, and write OUT/angles.csv (degrees, the training fps and joints).",
    )
    p.add_argument("model_dir", metavar="MODEL_DIR", help="model directory written by vid2gait fit")
    p.add_argument("-n", "--frames", type=_positive, required=True, metavar="FRAMES", help="frames to write")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="random seed (default 0, as run: the same command gives the same files)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from ..models import load

    model = load(args.model_dir)
    series = model.simulate(args.frames, rng=args.seed)
    out = Path(args.out)
    series.to_csv(out / "angles.csv")
    print(f"wrote {out / 'angles.csv'} ({series.n_frames} frames from {args.model_dir})")
    return 0
