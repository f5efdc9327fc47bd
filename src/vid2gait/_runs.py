"""Runs of consecutive frames: where a mask holds, and the longest fully finite stretch of a series."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .series import AngleSeries

__all__ = ["true_runs", "longest_finite_run"]


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` (stop exclusive) of each run of consecutive true entries of the 1-D ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask, dtype=np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def longest_finite_run(series: AngleSeries) -> AngleSeries:
    """The longest run of consecutive frames where every angle is finite (``start_frame`` kept right).

    Returns ``series`` itself when it has no NaN; the first of equally long runs otherwise.

    Raises
    ------
    SequenceTooShortError
        If no frame is fully finite: an empty series would only fail later, with a vaguer message.
    """
    from .errors import SequenceTooShortError

    ok = np.isfinite(series.values).all(axis=1)
    if ok.all():
        return series
    runs = true_runs(ok)
    if not runs:
        raise SequenceTooShortError(
            f"every one of the {series.n_frames} frames has a missing angle; nothing to model")
    start, stop = max(runs, key=lambda r: r[1] - r[0])
    return series.crop(start, stop)
