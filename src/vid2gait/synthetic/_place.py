"""Placing the posed figure in the frame: root motion, travel that stays in view, root pose truth."""

from __future__ import annotations

import logging

import numpy as np

from ..series import AngleSeries
from ._figure import GEOMETRY, POINT_NAMES, RADII, body_points, camera_rotation
from ._gait import GAIT_DEFAULTS

__all__ = ["SCALE_PER_HEIGHT", "root_motion_of", "place_figure"]

logger = logging.getLogger(__name__)

#: Pixels per unit of body length, as a fraction of the frame height (the figure fills ~75 %).
SCALE_PER_HEIGHT = 0.19

# Walking speed used when the series carries no root motion of its own (units per second).
_DEFAULT_SPEED = GAIT_DEFAULTS["walk"]["stride_length"] * GAIT_DEFAULTS["walk"]["stride_hz"]
_PAD_PX = 2.0


def root_motion_of(series: AngleSeries) -> np.ndarray:
    """Root motion of a series, shape (n_frames, 3): forward (units), bob (units, up), trunk lean (rad).

    From ``series.meta['root_motion']`` (:func:`~vid2gait.synthetic.gait_angles` writes it); otherwise
    a steady walk at 1.26 units/s with no bob and the trunk lean of ``series.root`` (or none).
    """
    n = series.n_frames
    rm = series.meta.get("root_motion") if isinstance(series.meta, dict) else None
    if rm is not None:
        rm = np.asarray(rm, dtype=float)
        if rm.shape == (n, 3) and np.isfinite(rm).all():
            return rm.copy()
        logger.warning("series meta 'root_motion' has shape %s, not (%d, 3); ignoring it", rm.shape, n)
    out = np.zeros((n, 3))
    out[:, 0] = _DEFAULT_SPEED * np.arange(n) / series.fps
    if series.root is not None and np.isfinite(series.root[:, 2]).all():
        out[:, 2] = series.root[:, 2]
    return out


def _fit_travel(travel: np.ndarray, lo_off: np.ndarray, hi_off: np.ndarray, room: float) -> float:
    """Largest factor f in [0, 1] with max(f*travel + hi_off) - min(f*travel + lo_off) <= room."""

    def width(f: float) -> float:
        return float(np.max(f * travel + hi_off) - np.min(f * travel + lo_off))

    if width(1.0) <= room:
        return 1.0
    if width(0.0) > room:
        return 0.0
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if width(mid) <= room else (lo, mid)
    return lo


def place_figure(
    angles: np.ndarray,
    motion: np.ndarray,
    *,
    size: tuple[int, int],
    facing: str,
    yaw_deg: float,
    in_place: bool,
    limb_thickness: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Image positions of the figure's points over a clip, centred so that it stays in view.

    The walk is slowed down (by the returned factor) when the whole path does not fit the frame.

    Parameters
    ----------
    angles : ndarray of shape (n_frames, 8)
        Joint angles, radians, ``JOINT_NAMES`` order.
    motion : ndarray of shape (n_frames, 3)
        Root motion (:func:`root_motion_of`).
    size : (width, height)
    facing : {'left', 'right'}
    yaw_deg : float
    in_place : bool
        Ignore the forward motion.
    limb_thickness : float

    Returns
    -------
    points_px : ndarray of shape (n_frames, len(POINT_NAMES), 2)
        Pixel positions of the figure's points.
    depth : ndarray of shape (n_frames, len(POINT_NAMES))
        Their camera-frame Z (units, pelvis at 0; larger is farther).
    root : ndarray of shape (n_frames, 4)
        ``x_px, y_px`` of the pelvis, the image trunk lean (radians, positive toward the facing
        direction), the scale (pixels per unit).
    speed_factor : float
        1 when the walk was not slowed down.
    """
    w, h = size
    n = angles.shape[0]
    scale = SCALE_PER_HEIGHT * h
    rot = camera_rotation(facing, yaw_deg)
    motion = np.array(motion, dtype=float)
    if in_place:
        motion[:, 0] = 0.0

    cam = body_points(angles, motion[:, 2]) @ rot.T  # (n, n_points, 3), units, pelvis at origin
    offsets = scale * cam[:, :, :2]
    r_max = scale * max(RADII["trunk"] * limb_thickness, GEOMETRY["head_radius"])
    fwd_cam = rot @ np.array([1.0, 0.0, 0.0])
    up_cam = rot @ np.array([0.0, 1.0, 0.0])
    travel_x = scale * motion[:, 0] * fwd_cam[0]
    factor = _fit_travel(travel_x, offsets[:, :, 0].min(1) - r_max, offsets[:, :, 0].max(1) + r_max,
                         w - 2 * _PAD_PX)
    if factor < 1.0:
        logger.info("slowed the walk to %.0f %% of its speed to keep the figure in the %dx%d frame",
                    100 * factor, w, h)
    root_cam = (factor * motion[:, :1]) * fwd_cam + motion[:, 1:2] * up_cam  # (n, 3), units
    rel = offsets + scale * root_cam[:, None, :2]
    x_lo, x_hi = rel[:, :, 0].min() - r_max, rel[:, :, 0].max() + r_max
    y_lo, y_hi = rel[:, :, 1].min() - r_max, rel[:, :, 1].max() + r_max
    if x_hi - x_lo > w or y_hi - y_lo > h:
        logger.warning(
            "the figure (%.0fx%.0f px) does not fit the %dx%d frame", x_hi - x_lo, y_hi - y_lo, w, h
        )
    origin = np.array([(w - (x_hi + x_lo)) / 2.0, (h - (y_hi + y_lo)) / 2.0])
    pelvis_px = origin + scale * root_cam[:, :2]
    points_px = pelvis_px[:, None, :] + offsets

    sign = 1.0 if facing == "right" else -1.0
    trunk_img = points_px[:, POINT_NAMES.index("neck")] - points_px[:, POINT_NAMES.index("pelvis")]
    trunk_lean = np.arctan2(sign * trunk_img[:, 0], -trunk_img[:, 1])
    root = np.column_stack([pelvis_px, trunk_lean, np.full(n, scale)])
    return points_px, cam[:, :, 2], root, factor
