"""The working scale: how tall the frames are tracked, from the person's height in the input."""

from __future__ import annotations

import math

import numpy as np

from ...keypoints import Keypoints

__all__ = ["person_height", "working_height"]


def person_height(kp: Keypoints) -> float:
    """The vertical extent of the keypoints (their pixels; NaN when fewer than two are known)."""
    y = kp.points[:, 1]
    y = y[np.isfinite(y)]
    return float(y.max() - y.min()) if len(y) >= 2 else math.nan


def working_height(base: int, rows: int, person_px: float, min_person: float, max_height: int) -> int:
    """``base``, or the rows at which a person ``person_px`` tall (input pixels, ``rows`` high frames)
    is ``min_person`` tall, up to ``2 * rows`` and ``max_height`` (never below ``base``)."""
    if min_person <= 0 or not math.isfinite(person_px) or person_px <= 0:
        return base
    if person_px * base / rows >= min_person:
        return base
    need = math.ceil(rows * min_person / person_px)
    return int(max(base, min(need, 2 * rows, max_height)))
