"""Placing a mocap body in the image: scaled orthographic camera, fit to the frame, root pose.

Convention
----------
Body frame as in :mod:`vid2gait.mocap._points` (x forward, y up, z right, thigh lengths, ground at
``y = 0``); camera frame as in :func:`vid2gait.synthetic._figure.camera_rotation` (X right, Y down,
Z away; facing right, the right side is near). Image ``(x, y) = scale * (X, Y) + (offset_x, ground_y)``,
so the ground line is the image row ``ground_y``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ...mocap import MOCAP_POINT_NAMES
from .._figure import camera_rotation
from .._place import SCALE_PER_HEIGHT

__all__ = ["Placement", "place_person", "GROUND_FRACTION"]

logger = logging.getLogger(__name__)

#: The ground line's image row as a fraction of the height: the feet stand on the lower eighth, as in
#: footage of a walk filmed from the side at hip height.
GROUND_FRACTION = 0.88
#: Room kept around the body for loose clothes and hair (thigh lengths beyond the joints).
CLOTH_ROOM = 0.5
#: Pixels kept free between the body and the frame's edges.
EDGE_PX = 4.0

_I = {n: k for k, n in enumerate(MOCAP_POINT_NAMES)}


@dataclass(frozen=True, eq=False)
class Placement:
    """Where a body lands in the image.

    ``px`` (n_frames, n_points, 2) image positions of the points, ``depth`` (n_frames, n_points) their
    camera Z (thigh lengths, larger is farther), ``scale`` pixels per thigh length, ``ground_y`` the
    ground row, ``rotation`` the body-to-camera rotation, ``root`` (n_frames, 4) the pelvis
    ``x_px, y_px``, image trunk lean (radians, positive toward the facing direction) and the scale.
    """

    px: np.ndarray
    depth: np.ndarray
    scale: float
    ground_y: float
    rotation: np.ndarray
    root: np.ndarray
    facing: str

    def point(self, name: str) -> np.ndarray:
        """``(n_frames, 2)`` image track of one point of :data:`~vid2gait.mocap.MOCAP_POINT_NAMES`."""
        return self.px[:, _I[name]]

    def near_side(self) -> str:
        """The side (``'left'``/``'right'``) nearer the camera over the clip."""
        left = float(self.depth[:, _I["left_hip"]].mean())
        right = float(self.depth[:, _I["right_hip"]].mean())
        return "left" if left < right else "right"


def remove_travel(points: np.ndarray, fps: float) -> np.ndarray:
    """The take on a treadmill: the pelvis's horizontal travel at constant speed (a straight-line fit
    over the clip) subtracted from every point; the sway within each stride stays."""
    out = np.array(points, dtype=float)
    t = np.arange(len(out)) / fps
    pelvis = out[:, _I["pelvis"]]
    for axis in (0, 2):  # forward and sideways; the vertical bob stays
        if len(out) >= 2:
            slope, offset = np.polyfit(t, pelvis[:, axis], 1)
            out[:, :, axis] -= (slope * t + offset)[:, None]
    return out


def place_person(
    points: np.ndarray,
    *,
    size: tuple[int, int],
    facing: str,
    yaw_deg: float,
    max_scale: float | None = None,
    ground_y: float | None = None,
) -> Placement:
    """Project body points and fit them to the frame.

    The scale is :data:`~vid2gait.synthetic.SCALE_PER_HEIGHT` × height (as ``render-stick``), or
    ``max_scale``, reduced when the path across the frame or the standing height does not fit; the
    path is centred horizontally and the feet stand on ``ground_y`` (default ``GROUND_FRACTION`` ×
    height).
    """
    w, h = size
    rot = camera_rotation(facing, yaw_deg)
    cam = points @ rot.T
    ground = GROUND_FRACTION * h if ground_y is None else float(ground_y)
    x_lo, x_hi = float(cam[:, :, 0].min()) - CLOTH_ROOM, float(cam[:, :, 0].max()) + CLOTH_ROOM
    top = float(-cam[:, :, 1].min()) + CLOTH_ROOM
    scale = SCALE_PER_HEIGHT * h if max_scale is None else float(max_scale)
    fit = min((w - 2 * EDGE_PX) / (x_hi - x_lo), (ground - EDGE_PX) / top)
    if fit < scale:
        logger.info(
            "scaled the person to %.1f px per thigh length (from %.1f) to keep the %.1f-thigh "
            "path in the %dx%d frame",
            fit,
            scale,
            x_hi - x_lo,
            w,
            h,
        )
        scale = fit
    offset_x = w / 2.0 - scale * (x_lo + x_hi) / 2.0
    px = np.empty(cam.shape[:2] + (2,))
    px[..., 0] = scale * cam[..., 0] + offset_x
    px[..., 1] = scale * cam[..., 1] + ground
    sign = 1.0 if facing == "right" else -1.0
    trunk = px[:, _I["neck"]] - px[:, _I["pelvis"]]
    lean = np.arctan2(sign * trunk[:, 0], -trunk[:, 1])
    root = np.column_stack([px[:, _I["pelvis"]], lean, np.full(len(px), scale)])
    return Placement(
        px=px, depth=cam[..., 2], scale=float(scale), ground_y=ground, rotation=rot, root=root, facing=facing
    )
