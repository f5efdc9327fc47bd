"""Rotations and the sagittal flexion angles of a skeleton given its global joint positions.

Convention
----------
Rotation matrices act on column vectors, batched as ``(n_frames, 3, 3)``. An Euler sequence is listed
in file order; for a BVH ``CHANNELS ... Zrotation Xrotation Yrotation`` the rotation is
``Rz @ Rx @ Ry`` (the first listed is the outermost), which is also the ASF/AMC reading of ``axis`` and
``dof`` orders once reversed (see ``_asf_amc``). Angles in radians.

The body frame per frame (``docs/conventions.md``): ``up`` is the skeleton's vertical (the coordinate
axis the trunk points along on average), ``right`` is the hips' lateral axis (left hip to right hip)
with its vertical part removed, and ``forward = up x right``. Segment vectors are projected onto the
sagittal plane (normal ``right``) and a flexion is a signed angle about ``+right``, the body's ``+z``.
"""

from __future__ import annotations

import numpy as np

from ..conventions import JOINT_NAMES

__all__ = ["axis_rotation", "euler_matrix", "sagittal_angles", "leading_dropout_frames"]

#: Fraction of a segment's length that must lie in the sagittal plane for its angle to be defined.
MIN_IN_PLANE = 0.2

_AXES = {"x": 0, "y": 1, "z": 2}


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a coordinate axis.

    Parameters
    ----------
    axis : {'x', 'y', 'z'}
        Coordinate axis (case-insensitive).
    angle : ndarray of shape (n,)
        Angles in radians (right-handed, counter-clockwise looking down the axis).

    Returns
    -------
    ndarray of shape (n, 3, 3)
    """
    angle = np.asarray(angle, dtype=float).reshape(-1)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((angle.size, 3, 3))
    i = _AXES[axis.lower()]
    j, k = (i + 1) % 3, (i + 2) % 3
    out[:, i, i] = 1.0
    out[:, j, j] = c
    out[:, k, k] = c
    out[:, j, k] = -s
    out[:, k, j] = s
    return out


def euler_matrix(axes: str, angles: np.ndarray) -> np.ndarray:
    """Compose rotations in listed order: ``axes="zxy"`` gives ``Rz(a0) @ Rx(a1) @ Ry(a2)``.

    Parameters
    ----------
    axes : str
        One letter per rotation, e.g. ``"zxy"``.
    angles : ndarray of shape (n, len(axes))
        Radians.

    Returns
    -------
    ndarray of shape (n, 3, 3)
    """
    angles = np.asarray(angles, dtype=float).reshape(-1, len(axes))
    out = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    for m, ax in enumerate(axes):
        out = out @ axis_rotation(ax, angles[:, m])
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def vertical_axis(trunk_up: np.ndarray) -> np.ndarray:
    """The skeleton's vertical: the coordinate axis nearest the mean trunk direction.

    Parameters
    ----------
    trunk_up : ndarray of shape (n_frames, 3)
        Pelvis-to-shoulders vectors.

    Returns
    -------
    ndarray of shape (3,)
        A signed unit coordinate axis, or the mean direction itself when no axis is within 30 degrees.
    """
    mean = _unit(np.nanmean(_unit(trunk_up), axis=0))
    k = int(np.argmax(np.abs(mean)))
    axis = np.zeros(3)
    axis[k] = np.sign(mean[k])
    if float(mean @ axis) >= np.cos(np.radians(30.0)):
        return axis
    return mean


def _signed_angle(a: np.ndarray, b: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Angle from ``a`` to ``b`` about ``n`` (all (n_frames, 3); a, b in the plane normal to n)."""
    cross = np.einsum("ij,ij->i", n, np.cross(a, b))
    dot = np.einsum("ij,ij->i", a, b)
    return np.arctan2(cross, dot)


def sagittal_angles(
    start: dict[str, np.ndarray],
    end: dict[str, np.ndarray],
    *,
    neck: np.ndarray | None = None,
    min_in_plane: float = MIN_IN_PLANE,
) -> np.ndarray:
    """The eight flexion angles of :data:`~vid2gait.conventions.JOINT_NAMES` from segment end points.

    Parameters
    ----------
    start, end : dict of str to ndarray of shape (n_frames, 3)
        Global positions where each segment starts and ends, keyed ``"left_thigh"``, ``"left_shank"``,
        ``"left_upperarm"``, ``"left_forearm"`` and the same for ``"right_"``.
    neck : ndarray of shape (n_frames, 3), optional
        Base of the neck (top of the trunk). Default: the midpoint of the shoulders (upper-arm starts).
    min_in_plane : float, default MIN_IN_PLANE
        An angle is NaN in frames where one of its segments keeps less than this fraction of its length
        in the sagittal plane (it points within ~12 degrees of the lateral axis, as an arm held out
        sideways): the flexion angle is not defined there.

    Returns
    -------
    ndarray of shape (n_frames, 8)
        Radians, columns in ``JOINT_NAMES`` order. The trunk's downward axis runs from the neck to the
        midpoint of the hips (thigh starts), the ``neck`` and ``pelvis`` keypoints of the project.
    """
    hip_l, hip_r = start["left_thigh"], start["right_thigh"]
    sh_l, sh_r = start["left_upperarm"], start["right_upperarm"]
    pelvis = 0.5 * (hip_l + hip_r)
    if neck is None:
        neck = 0.5 * (sh_l + sh_r)
    up = vertical_axis(neck - pelvis)
    lateral = hip_r - hip_l
    right = _unit(lateral - np.outer(lateral @ up, up))
    forward = np.cross(up, right)

    def proj(v: np.ndarray) -> np.ndarray:
        return np.column_stack([np.einsum("ij,ij->i", v, forward), v @ up, np.zeros(len(v))])

    z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), pelvis.shape)
    down = proj(pelvis - neck)
    seg, bad = {}, {}
    for k in start:
        v = end[k] - start[k]
        seg[k] = proj(v)
        bad[k] = np.linalg.norm(seg[k], axis=1) < min_in_plane * np.linalg.norm(v, axis=1)
    out = {}
    for side in ("left", "right"):
        th, sh, ua, fa = (f"{side}_{s}" for s in ("thigh", "shank", "upperarm", "forearm"))
        out[f"{side}_hip"] = np.where(bad[th], np.nan, _signed_angle(down, seg[th], z))
        out[f"{side}_knee"] = np.where(bad[th] | bad[sh], np.nan, -_signed_angle(seg[th], seg[sh], z))
        out[f"{side}_shoulder"] = np.where(bad[ua], np.nan, _signed_angle(down, seg[ua], z))
        out[f"{side}_elbow"] = np.where(bad[ua] | bad[fa], np.nan, _signed_angle(seg[ua], seg[fa], z))
    return np.column_stack([out[j] for j in JOINT_NAMES])


#: A segment turning faster than this (deg/s; 20 deg between frames at 30 Hz) is not moving as a limb ...
DROPOUT_RATE_DEG_S = 600.0
#: ... when none of its turns after the take's first moments comes within this share of that turn ...
DROPOUT_RATIO = 0.25
#: ... and it falls in the take's first this many seconds.
DROPOUT_MAX_SECONDS = 0.1


def leading_dropout_frames(start: dict[str, np.ndarray], end: dict[str, np.ndarray], fps: float) -> int:
    """Leading frames that are not the take's motion: how many to drop (0 for an ordinary take).

    Known kinds: a calibration T-pose in frame 0 (cgspeed's CMU BVH files: both upper arms jump 70-90
    deg into the walk) and bones zeroed in the first frames (CMU 16_15's AMC gives ``lhumerus 0 0 0``
    in frames 1-2, the left arm straight out sideways; its BVH swings the arm in over 4 frames at
    120 Hz, 17-27 deg each, then never more than 4). The rule, per segment (``start`` to ``end`` per
    key): every frame up to the last turn within the first :data:`DROPOUT_MAX_SECONDS` that is faster
    than :data:`DROPOUT_RATE_DEG_S` and that no later turn comes within :data:`DROPOUT_RATIO` of.
    """
    n = len(next(iter(start.values())))
    head = max(1, int(round(DROPOUT_MAX_SECONDS * fps)))
    if n < 2 * head + 2:
        return 0
    drop = 0
    for key in start:
        u = _unit(end[key] - start[key])
        turn = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", u[1:], u[:-1]), -1.0, 1.0)))
        floor = max(DROPOUT_RATE_DEG_S / fps, turn[head:].max() / DROPOUT_RATIO)
        fast = np.flatnonzero(turn[:head] > floor)
        if fast.size:
            drop = max(drop, int(fast[-1]) + 1)
    return drop
