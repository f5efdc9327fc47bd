"""The distance matrix of a batch's tracked gaits for ``index.html`` (issue 16): every video that is
done (``ok`` or ``suspect``) compared with every other by :func:`vid2gait.recognize.batch_distances`.

A failure here never fails the batch: it is logged and noted in the index instead of the matrix.
"""

from __future__ import annotations

import html
import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["DONE_STATUSES", "DISTANCE_METRIC", "DISTANCE_MODEL", "DISTANCES_PNG", "DISTANCES_CSV",
           "batch_distance_section"]

logger = logging.getLogger(__name__)

#: Statuses whose angles are compared: a suspect video has every output, only its gait looks odd.
DONE_STATUSES = ("ok", "suspect")
#: The index's distance: the Martin distance of the dynamics, the one that needs no gallery scales and
#: ignores posture and amplitude (docs/recognize.md: 94 % with one gallery walk per Bandai style).
DISTANCE_METRIC = "martin"
#: Fitted as its Gaussian twin for the Martin distance (the same dynamics, a hundred times faster).
DISTANCE_MODEL = "ar-ica"
#: Where the matrix goes in the batch folder.
DISTANCES_PNG = "distances.png"
DISTANCES_CSV = "distances.csv"


def _done_angles(out: Path, videos: Sequence[Mapping[str, Any]]) -> dict[str, Path]:
    """Name to ``angles.csv`` of each done video whose angles are there."""
    found: dict[str, Path] = {}
    for v in videos:
        rel = v.get("output")
        if v.get("status") not in DONE_STATUSES or not rel:
            continue
        path = out / str(rel) / "angles.csv"
        if path.is_file():
            found[str(v.get("name", rel))] = path
        else:
            logger.warning("'%s' is done but has no angles at '%s'; left out of the distance matrix",
                           v.get("name"), path)
    return found


def batch_distance_section(out: str | Path, videos: Sequence[Mapping[str, Any]]) -> str:
    """Write ``out/distances.png`` and ``out/distances.csv`` for the done videos and return the HTML
    fragment for the index; ``""`` (and no files) with fewer than two done videos.

    Any error is logged and returned as a note in the fragment (the batch does not fail for it).
    """
    from ..recognize import batch_distances, write_matrix_csv

    root = Path(out)
    angles = _done_angles(root, videos)
    for stale in (DISTANCES_PNG, DISTANCES_CSV):  # an earlier batch's matrix no longer holds
        (root / stale).unlink(missing_ok=True)
    if len(angles) < 2:
        return ""
    try:
        res = batch_distances(angles, metric=DISTANCE_METRIC, model=DISTANCE_MODEL,
                              out_png=root / DISTANCES_PNG)
        write_matrix_csv(root / DISTANCES_CSV, res.names, res.matrix)
    except Exception as exc:  # noqa: BLE001 - any failure of this extra must leave the batch done
        logger.warning("the distance matrix of the batch's %d gaits could not be made: %s: %s",
                       len(angles), type(exc).__name__, exc)
        return (f'<section class="distances"><h2>Distances between the gaits</h2><p class="failed">'
                f"not computed: {html.escape(type(exc).__name__)}: {html.escape(str(exc))}</p></section>")
    csv_link = f'<p><a href="{DISTANCES_CSV}">{DISTANCES_CSV}</a></p>'
    return res.html.replace("</section>", csv_link + "</section>")
