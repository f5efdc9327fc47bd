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

__all__ = ["axis_rotation", "euler_matrix", "sagittal_angles", "leading_tpose_frames"]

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


def leading_tpose_frames(
    start: dict[str, np.ndarray], end: dict[str, np.ndarray], *, neck: np.ndarray | None = None
) -> int:
    """1 when frame 0 is a T-pose unlike the rest of the take (as in cgspeed's CMU BVH files), else 0.

    Frame 0 counts as a T-pose when both upper arms are abducted more than 60 degrees from the trunk's
    downward axis (3-D angle), and an upper arm turns more than 20 degrees from frame 0 to frame 1 while
    no later frame-to-frame turn exceeds a quarter of that jump (motion capture at >= 24 Hz never
    jumps so much between neighbouring frames).
    """
    n = len(start["left_thigh"])
    if n < 3:
        return 0
    pelvis = 0.5 * (start["left_thigh"] + start["right_thigh"])
    if neck is None:
        neck = 0.5 * (start["left_upperarm"] + start["right_upperarm"])
    down = _unit(pelvis - neck)
    jumps = []
    for side in ("left", "right"):
        arm = _unit(end[f"{side}_upperarm"] - start[f"{side}_upperarm"])
        if np.degrees(np.arccos(np.clip(arm[0] @ down[0], -1, 1))) <= 60.0:
            return 0
        turn = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", arm[1:], arm[:-1]), -1, 1)))
        jumps.append(turn)
    turn = np.maximum(*jumps)
    first, rest = turn[0], turn[1:].max()
    return int(first > 20.0 and rest < 0.25 * first)
