"""Small helpers of the pipeline: the longest fully tracked run, flat score tables."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .series import AngleSeries

__all__ = ["longest_finite_run", "flatten_scores"]


def longest_finite_run(series: AngleSeries) -> AngleSeries:
    """The longest run of consecutive frames where every angle is finite (``start_frame`` kept right).

    Raises
    ------
    SequenceTooShortError
        If no frame is fully finite.
    """
    from .errors import SequenceTooShortError

    ok = np.isfinite(series.values).all(axis=1)
    if not ok.any():
        raise SequenceTooShortError(
            f"every one of the {series.n_frames} tracked frames has a lost angle; nothing to model")
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    k = int(np.argmax(stops - starts))
    if starts[k] == 0 and stops[k] == series.n_frames:
        return series
    return series.crop(int(starts[k]), int(stops[k]))


def flatten_scores(scores: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` to ``{"a b": 1}`` (for one-row-per-model tables); lists are left out."""
    out: dict[str, Any] = {}
    for k, v in scores.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_scores(v, prefix=f"{key} "))
        elif isinstance(v, list | tuple):
            continue
        else:
            out[key] = v
    return out
