"""What every stage of the tracker shares, one copy each: the four limbs it searches, freezes, bridges
and checks, their names, runs of a frame mask, JSON scalars, and the capsule drawing."""

from __future__ import annotations

import math
import warnings

import numpy as np

from .._jsonutil import to_jsonable
from .._runs import true_runs
from ..conventions import JOINT_NAMES
from ..errors import TrackingWarning

__all__ = ["LIMBS", "limb_names", "runs", "ranges", "json_scalar", "draw_capsules", "reported_yaw",
           "warn_lost"]

#: (proximal joint, distal joint, segment names of the limb) in JOINT_NAMES indices.
LIMBS: tuple[tuple[int, int, tuple[str, ...]], ...] = (
    (0, 1, ("left_upper_arm", "left_forearm")),
    (2, 3, ("left_thigh", "left_shank", "left_foot")),
    (4, 5, ("right_upper_arm", "right_forearm")),
    (6, 7, ("right_thigh", "right_shank", "right_foot")),
)

#: rounding of the floats that the tracker reports in its info (JSON)
_JSON_DIGITS = 4


def limb_names() -> list[str]:
    """``"left_shoulder+elbow"`` etc.: the limbs' names in ``info`` (:data:`LIMBS` order)."""
    return [f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}" for j1, j2, _ in LIMBS]


def reported_yaw(yaw: float) -> float:
    """``yaw`` (radians) as ``info["yaw_deg"]`` gives it back (through degrees): the calibration passes
    and the silhouette check were measured on this value, which can differ from ``yaw`` in its last
    bits (and the calibration's result with it)."""
    return math.radians(float(math.degrees(yaw)))


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` (half-open) of each run of consecutive true frames of ``mask``."""
    return true_runs(mask)


def ranges(mask: np.ndarray) -> list[list[int]]:
    """``[[first, last], ...]`` frame ranges (inclusive) where ``mask`` is true."""
    return [[a, b - 1] for a, b in true_runs(mask)]


def json_scalar(v):
    """A JSON-able value (:func:`vid2gait._jsonutil.to_jsonable`), floats rounded to
    ``_JSON_DIGITS`` digits (the silhouette check's statistics: their noise is not information)."""
    v = to_jsonable(v)
    return round(v, _JSON_DIGITS) if isinstance(v, float) else v


#: capsules are drawn with this many sub-pixel steps per pixel (OpenCV's ``shift`` of 4 bits)
_SUBPIXEL = 16


def draw_capsules(ends: np.ndarray, radii: np.ndarray, shape: tuple[int, int], *,
                  origin: np.ndarray | float = 0.0, step: float = 1.0) -> np.ndarray:
    """Boolean mask ``shape`` of capsules (pixel ends ``(k, 2, 2)``, radii ``(k,)``) rasterised on a grid
    with its first pixel at ``origin`` (x, y) and ``step`` pixels per cell (lines of width twice the
    radius, at least one cell)."""
    import cv2

    canvas = np.zeros(shape, np.uint8)
    pts = np.round((ends - origin) / step * _SUBPIXEL).astype(np.int64)
    for (a, b), r in zip(pts, radii):
        th = max(1, int(round(2 * float(r) / step)))
        cv2.line(canvas, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, th, cv2.LINE_8, 4)
    return canvas.astype(bool)


def warn_lost(lost: np.ndarray, start: int) -> None:
    """Warn once (``TrackingWarning``) where frames after the initialisation at ``start`` were lost."""
    n_lost = int(np.sum(lost[start:]))
    if n_lost:
        warnings.warn(TrackingWarning(
            f"track lost in {n_lost} of {len(lost) - start} frames after the initialisation at frame "
            f"{start}; those frames are NaN with confidence 0"), stacklevel=4)
