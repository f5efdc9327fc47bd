"""``vid2gait compare ANGLES.csv... [-o OUT] [--distance D]``: the distance matrix between gaits' models."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

__all__ = ["add_parser", "gait_names", "read_gaits"]

logger = logging.getLogger(__name__)

#: Gait files the commands read: vid2gait angle CSVs and mocap takes.
GAIT_SUFFIXES = (".csv", ".bvh", ".amc")


def gait_names(paths: list[Path]) -> list[str]:
    """Short unique names: the file stem, or its folder for ``angles.csv`` (``OUT/<video>/angles.csv``);
    clashes get their parent folders prefixed."""
    def name(p: Path, depth: int) -> str:
        parts = p.with_suffix("").parts if p.stem != "angles" else p.parent.parts
        return "/".join(parts[-depth:]) if parts else p.stem

    depth = 1
    names = [name(p, depth) for p in paths]
    while len(set(names)) < len(names) and depth < 8:
        depth += 1
        names = [name(p, depth) for p in paths]
    return names


def read_gaits(paths: list[Path]) -> tuple[list, list[Path], int]:
    """Read every gait file; a file that fails is logged and skipped. Returns (series, paths, n_failed)."""
    from ..errors import Vid2GaitError
    from ..recognize import read_gait

    series, ok, failed = [], [], 0
    for p in paths:
        try:
            series.append(read_gait(p))
            ok.append(p)
        except (Vid2GaitError, OSError, ValueError) as exc:
            logger.error("%s: %s; skipped", p, exc)
            failed += 1
    return series, ok, failed


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``compare``."""
    from ..recognize import METRICS, RECOGNITION_PARAMS

    p = subparsers.add_parser(
        "compare",
        help="distance matrix between the gaits' models",
        description="Fit a recognition model (fixed small order) to each gait (angles.csv, .bvh or .amc; "
        "resampled to 30 fps, unobserved joints dropped, longest gap-free run), print the distance "
        "matrix and write OUT/distances.csv and OUT/distances.png (a heat map).",
    )
    p.add_argument("gaits", nargs="+", metavar="ANGLES.csv", help="gait files (two or more)")
    p.add_argument("-o", "--out", default=".", metavar="OUT", help="folder for the files (default: here)")
    p.add_argument("--distance", choices=METRICS, default="martin", help="distance (default martin)")
    p.add_argument("--model", choices=sorted(RECOGNITION_PARAMS), default="ar-ica",
                   help="model kind (default ar-ica)")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from ..errors import Vid2GaitError
    from ..recognize import batch_distances, write_matrix_csv

    series, paths, failed = read_gaits([Path(g) for g in args.gaits])
    if len(series) < 2:
        logger.error("compare needs at least two readable gait files; got %d", len(series))
        return 1
    names = gait_names(paths)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        res = batch_distances(dict(zip(names, series, strict=True)), metric=args.distance, model=args.model,
                              out_png=out / "distances.png")
    except (Vid2GaitError, ValueError) as exc:
        logger.error("could not compare the gaits: %s", exc)
        return 1
    write_matrix_csv(out / "distances.csv", res.names, res.matrix)
    width = max(len(n) for n in res.names)
    print(" " * width + "  " + "  ".join(f"{n[:10]:>10s}" for n in res.names))
    for n, row in zip(res.names, res.matrix, strict=True):
        print(f"{n:<{width}s}  " + "  ".join(f"{v:10.4g}" for v in row))
    logger.info("wrote %s and %s", out / "distances.csv", out / "distances.png")
    return 1 if failed else 0
