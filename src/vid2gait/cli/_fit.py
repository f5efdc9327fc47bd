"""``vid2gait fit ANGLES.csv... -o MODEL_DIR --model KIND``: fit a gait model, write it and ``fit.json``."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

__all__ = ["add_parser"]

logger = logging.getLogger(__name__)


def _order(text: str) -> int | str:
    if text == "auto":
        return text
    try:
        k = int(text)
    except ValueError:
        msg = f"order must be a positive integer or 'auto'; got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"order must be a positive integer or 'auto'; got {k}")
    return k


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``fit``."""
    from ..models import MODEL_KINDS

    p = subparsers.add_parser(
        "fit",
        help="fit a gait model to angles.csv files",
        description="Fit a gait model on one or more angles.csv files (same joints and fps) and write "
        "MODEL_DIR (model.json + arrays.npz) and MODEL_DIR/fit.json (scores on each input, order, "
        "spectral radius, eigenvalues). Frames with empty cells are handled by fitting on the longest "
        "run of complete frames of each file.",
    )
    p.add_argument("angles", nargs="+", metavar="ANGLES.csv", help="angles files (degrees)")
    p.add_argument("-o", "--out", required=True, metavar="MODEL_DIR", help="model directory to write")
    p.add_argument("--model", choices=sorted(MODEL_KINDS), default="ar-ica",
                   help="model kind (default ar-ica)")
    p.add_argument("--order", type=_order, default=None, metavar="K",
                   help="model order (AR lag or LDS state dimension; 'auto' for AR); default: from the data")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the ICA restarts (default 0)")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from .. import __version__
    from .._files import atomic_write_text
    from .._jsonutil import to_jsonable
    from ..errors import SequenceTooShortError, Vid2GaitError
    from ..models import longest_finite_run, make_model
    from ..series import AngleSeries

    series, inputs = [], []
    for path in args.angles:
        s = AngleSeries.from_csv(path)
        try:
            run = longest_finite_run(s)
        except SequenceTooShortError:
            logger.error("%s: every frame has an empty cell; nothing to fit", path)
            return 1
        if run.n_frames < s.n_frames:
            n_bad = s.n_frames - int(np.isfinite(s.values).all(axis=1).sum())
            logger.warning("%s: %d of %d frames have empty cells; fitting on the longest complete run, "
                           "frames %d..%d (%d frames)", path, n_bad, s.n_frames, run.start_frame,
                           run.start_frame + run.n_frames - 1, run.n_frames)
        series.append(run)
        inputs.append({"path": str(path), "n_frames": s.n_frames, "first_frame": run.start_frame,
                       "frames_used": run.n_frames})
    kwargs = {} if args.order is None else {"order": args.order}
    model = make_model(args.model, **kwargs)
    try:
        model.fit(series if len(series) > 1 else series[0], rng=args.seed)
    except (Vid2GaitError, ValueError) as exc:
        logger.error("could not fit %s on %s: %s", args.model, ", ".join(map(str, args.angles)), exc)
        return 1
    out = Path(args.out)
    model.save(out)
    doc = {
        "vid2gait_version": __version__,
        "model_kind": args.model,
        "seed": args.seed,
        "model": model.summary() if hasattr(model, "summary") else {"kind": model.kind},
        "hyperparameters": model.get_params(),
        "inputs": inputs,
        "scores": [model.score(s) for s in series],
    }
    atomic_write_text(out / "fit.json", json.dumps(to_jsonable(doc), indent=1) + "\n")
    logger.info("wrote %s (%s)", out, args.model)
    return 0
