"""``vid2gait identify GALLERY_DIR PROBE...``: label probe gaits by their nearest gallery gaits."""

from __future__ import annotations

import argparse
import csv
import logging
from pathlib import Path

from ._compare import GAIT_SUFFIXES, gait_names, read_gaits

__all__ = ["add_parser", "gallery_files"]

logger = logging.getLogger(__name__)


def gallery_files(gallery: Path, labels_csv: Path | None) -> tuple[list[Path], list[str]]:
    """Gallery files and their labels: from a CSV with columns ``file,label`` (paths relative to the
    gallery folder), else every gait file under each subfolder, labelled by that subfolder's name."""
    from ..errors import FileFormatError

    if not gallery.is_dir():
        raise NotADirectoryError(f"gallery '{gallery}' is not a folder")
    files, labels = [], []
    if labels_csv is not None:
        with open(labels_csv, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is None or not {"file", "label"} <= set(reader.fieldnames):
                raise FileFormatError(f"labels file '{labels_csv}' needs the columns file,label; "
                                      f"found {reader.fieldnames}")
            for row in reader:
                files.append(gallery / row["file"])
                labels.append(row["label"])
        return files, labels
    for sub in sorted(p for p in gallery.iterdir() if p.is_dir()):
        for f in sorted(sub.rglob("*")):
            if f.suffix.lower() in GAIT_SUFFIXES and f.is_file():
                files.append(f)
                labels.append(sub.name)
    if not files:
        raise FileFormatError(f"gallery '{gallery}' has no label subfolders with gait files "
                              f"({', '.join(GAIT_SUFFIXES)}); or give --labels LABELS.csv")
    return files, labels


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``identify``."""
    from ..recognize import METRICS, RECOGNITION_PARAMS

    p = subparsers.add_parser(
        "identify",
        help="label probe gaits by the nearest gallery gaits",
        description="Fit a recognition model to each gallery gait (GALLERY_DIR/<label>/*.csv|.bvh|.amc, "
        "or the files of --labels) and to each probe, and print each probe's label by its k nearest "
        "gallery gaits, with the distance and the nearest gallery file.",
    )
    p.add_argument("gallery", metavar="GALLERY_DIR", help="folder of labelled gaits")
    p.add_argument("probes", nargs="+", metavar="PROBE", help="gait files to label")
    p.add_argument("--labels", metavar="LABELS.csv", default=None,
                   help="CSV with columns file,label (files relative to GALLERY_DIR)")
    p.add_argument("--distance", choices=METRICS, default="martin", help="distance (default martin)")
    p.add_argument("--model", choices=sorted(RECOGNITION_PARAMS), default="ar-ica",
                   help="model kind (default ar-ica)")
    p.add_argument("-k", type=int, default=1, metavar="K", help="neighbours that vote (default 1)")
    p.add_argument("-o", "--out", default=None, metavar="OUT.csv", help="also write the labels as CSV")
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from ..errors import Vid2GaitError
    from ..recognize import GaitClassifier
    from ..series import atomic_write_text

    files, labels = gallery_files(Path(args.gallery), None if args.labels is None else Path(args.labels))
    series, ok, failed = read_gaits(files)
    kept = [labels[files.index(p)] for p in ok]
    probes, probe_paths, failed_p = read_gaits([Path(p) for p in args.probes])
    if not probes:
        logger.error("no readable probe")
        return 1
    try:
        clf = GaitClassifier(args.model, args.distance, k=args.k).fit(series, kept)
        dist, idx = clf.kneighbors(probes)
        predicted = clf.predict(probes)
    except (Vid2GaitError, ValueError) as exc:
        logger.error("could not identify: %s", exc)
        return 1
    rows = ["probe,label,distance,nearest"]
    for name, lab, d, i in zip(gait_names(probe_paths), predicted, dist[:, 0], idx[:, 0], strict=True):
        print(f"{name}\t{lab}\t{d:.4g}\t{ok[i]}")
        rows.append(f"{name},{lab},{d:.6g},{ok[i]}")
    if args.out:
        atomic_write_text(args.out, "\n".join(rows) + "\n")
    return 1 if failed or failed_p else 0
