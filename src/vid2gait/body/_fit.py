"""Fit the skeleton's lengths, scale, root pose, yaw and joint angles to 15 image keypoints."""

from __future__ import annotations

import math

import numpy as np

from ..conventions import KEYPOINT_NAMES
from ..errors import InputShapeError, NonFiniteError

__all__ = ["fit_keypoints"]

_K = {n: i for i, n in enumerate(KEYPOINT_NAMES)}


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


#: The image vectors the fit reads: segment name -> (start keypoint, end keypoint).
_SEGMENT_ENDS = {
    "trunk": ("pelvis", "neck"), "neck_head": ("neck", "head"),
    "l_thigh": ("left_hip", "left_knee"), "r_thigh": ("right_hip", "right_knee"),
    "l_shank": ("left_knee", "left_ankle"), "r_shank": ("right_knee", "right_ankle"),
    "l_upper_arm": ("left_shoulder", "left_elbow"), "r_upper_arm": ("right_shoulder", "right_elbow"),
    "l_forearm": ("left_elbow", "left_wrist"), "r_forearm": ("right_elbow", "right_wrist"),
}


def _points_of(keypoints) -> np.ndarray:
    """The (15, 2) pixel positions of ``keypoints``, checked to be a finite ``Keypoints``."""
    from vid2gait.keypoints import Keypoints

    if not isinstance(keypoints, Keypoints):
        raise TypeError(f"keypoints must be a vid2gait.Keypoints; got {type(keypoints).__name__}")
    P = np.asarray(keypoints.points, dtype=float)
    if not np.all(np.isfinite(P)):
        bad = KEYPOINT_NAMES[int(np.argwhere(~np.isfinite(P))[0, 0])]
        raise NonFiniteError(f"keypoints hold non-finite values (first: {bad!r}); give all 15 points")
    return P


def _vec(P: np.ndarray, a: str, b: str) -> np.ndarray:
    """The image vector from keypoint ``a`` to keypoint ``b``."""
    return P[_K[b]] - P[_K[a]]


def _segment_vectors(P: np.ndarray) -> dict[str, np.ndarray]:
    """The image vector of each of ``_SEGMENT_ENDS``; the trunk and legs must not have zero length."""
    V = {k: _vec(P, *ab) for k, ab in _SEGMENT_ENDS.items()}
    for k in ("trunk", "l_thigh", "r_thigh", "l_shank", "r_shank"):
        if np.linalg.norm(V[k]) < 1e-6:
            a, b = _SEGMENT_ENDS[k]
            raise InputShapeError(
                f"keypoints give a zero-length {k.replace('_', ' ')} ({a} == {b} at "
                f"{P[_K[a]].round(1).tolist()}); check the keypoints")
    return V


def _scale_and_yaw(P: np.ndarray, V: dict[str, np.ndarray], D: dict[str, float]) -> tuple[float, float]:
    """Pixels per default unit and the yaw (radians) from the hips' and shoulders' image widths."""
    sep_hip = _vec(P, "left_hip", "right_hip")[0]
    sep_sh = _vec(P, "left_shoulder", "right_shoulder")[0]
    yaw = 0.0
    scale = 1.0
    for _ in range(50):  # fixed point scale <-> yaw; contracts by ~sin^2(yaw) per step
        cy = max(math.cos(yaw), 0.2)

        def sl(v: np.ndarray, cy: float = cy) -> float:
            return math.hypot(v[0] / cy, v[1])

        scale = (sl(V["trunk"]) + sum(sl(V[k]) for k in ("l_thigh", "r_thigh", "l_shank", "r_shank"))) / (
            D["trunk"] + 2 * D["thigh"] + 2 * D["shank"])
        s_yaw = -(sep_hip / (2 * D["hip_half_width"]) + sep_sh / (2 * D["shoulder_half_width"])) / (2 * scale)
        yaw = math.asin(float(np.clip(s_yaw, -0.95, 0.95)))
    return scale, yaw


def _fitted_lengths(
    V: dict[str, np.ndarray], D: dict[str, float], scale: float, cy: float
) -> dict[str, float]:
    """``D`` with the segment lengths measured (left/right averaged, de-foreshortened by ``cy``)."""

    def length(*keys: str) -> float:
        return float(np.mean([math.hypot(V[k][0] / cy, V[k][1]) for k in keys])) / scale

    geometry = dict(D)
    geometry.update(trunk=length("trunk"), neck_head=length("neck_head"),
                    thigh=length("l_thigh", "r_thigh"), shank=length("l_shank", "r_shank"),
                    upper_arm=length("l_upper_arm", "r_upper_arm"),
                    forearm=length("l_forearm", "r_forearm"))
    return {k: (v if v > 1e-3 else D[k]) for k, v in geometry.items()}


def _lean_and_angles(
    V: dict[str, np.ndarray], *, sign: float, scale: float, cy: float
) -> tuple[float, dict[str, float]]:
    """Trunk lean and the eight joint angles (radians, by name) read off the image vectors."""

    def body_c(v: np.ndarray) -> np.ndarray:  # image vector -> sagittal vector before the lean
        return np.array([sign * v[0] / (scale * cy), -v[1] / scale])

    ct = body_c(V["trunk"])
    lean = math.atan2(ct[0], ct[1])

    def alpha(v: np.ndarray) -> float:  # absolute angle from the body's -y axis, positive forward
        c = body_c(v)
        cl, sl_ = math.cos(lean), math.sin(lean)
        bx, by = cl * c[0] - sl_ * c[1], sl_ * c[0] + cl * c[1]  # R_z(+lean) c
        return math.atan2(bx, -by)

    ang = {}
    for side, p in (("left", "l"), ("right", "r")):
        th, sh = alpha(V[f"{p}_thigh"]), alpha(V[f"{p}_shank"])
        ua, fa = alpha(V[f"{p}_upper_arm"]), alpha(V[f"{p}_forearm"])
        ang[f"{side}_hip"], ang[f"{side}_knee"] = _wrap(th), _wrap(th - sh)
        ang[f"{side}_shoulder"], ang[f"{side}_elbow"] = _wrap(ua), _wrap(fa - ua)
    return lean, ang


def fit_keypoints(cls, keypoints, *, fit_lengths: bool = True):
    """Closed-form fit, then a least-squares refinement of the pose on all 15 keypoints.

    Parameters
    ----------
    cls : type
        :class:`~vid2gait.body.Skeleton` (or a subclass).
    keypoints : vid2gait.Keypoints
        Pixel positions of the 15 keypoints and the facing.
    fit_lengths : bool, default True
        Fit trunk, neck-to-head, thigh, shank, upper-arm and forearm lengths (left/right averaged, in units
        of the default skeleton's lengths so that ``scale`` keeps meaning pixels per default thigh).

    Returns
    -------
    skeleton : Skeleton
    pose : Pose

    Raises
    ------
    NonFiniteError
        If a keypoint is NaN or infinite.
    InputShapeError
        If the keypoints give a degenerate (zero-length) trunk or leg.
    """
    from ._skeleton import DEFAULT_GEOMETRY, Pose, root_rotation

    P = _points_of(keypoints)
    facing = keypoints.facing
    sign = 1.0 if facing == "right" else -1.0
    D = DEFAULT_GEOMETRY
    V = _segment_vectors(P)
    scale, yaw = _scale_and_yaw(P, V, D)
    cy = math.cos(yaw)
    skel = cls(_fitted_lengths(V, D, scale, cy) if fit_lengths else dict(D))
    lean, ang = _lean_and_angles(V, sign=sign, scale=scale, cy=cy)
    angles = np.array([ang[n] for n in skel.joint_names])
    x0 = np.concatenate([P[_K["pelvis"]], [lean, yaw, math.log(scale)], angles])

    def make(x: np.ndarray) -> Pose:
        return Pose(position=x[:2], scale=math.exp(x[4]),
                    rotation=root_rotation(x[2], facing=facing, yaw=x[3]), angles=x[5:],
                    facing=facing, yaw=float(x[3]))

    def resid(x: np.ndarray) -> np.ndarray:
        return (skel.keypoints_at(make(x)) - P).ravel()

    from scipy.optimize import least_squares

    sol = least_squares(resid, x0, method="lm", xtol=1e-12, ftol=1e-12,
                        x_scale=np.r_[10.0, 10.0, 0.1, 0.1, 0.1, np.full(8, 0.1)])
    x = sol.x if np.sum(sol.fun ** 2) <= np.sum(resid(x0) ** 2) else x0
    x[5:] = [_wrap(a) for a in x[5:]]
    pose = make(x)
    rms = float(np.sqrt(np.mean(resid(x) ** 2)))
    object.__setattr__(pose, "meta", {"keypoint_rms_px": rms, "frame": keypoints.frame})
    return skel, pose
