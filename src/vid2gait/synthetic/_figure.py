"""Forward kinematics of the stick figure in 3-D and its scaled orthographic projection.

Written independently of :mod:`vid2gait.body` on purpose: this is the ground truth the tracker (which
uses ``vid2gait.body``) is tested against, so the two must not share code.

Convention
----------
Body frame (``docs/conventions.md``): x forward, y up, z to the person's right; pelvis centre at the
origin; lengths in units of the thigh length. A sagittal direction at angle ``phi`` from straight down,
positive toward forward, is ``(sin phi, -cos phi, 0)``. The trunk's up axis leans forward by ``lean``.
Hip/shoulder: thigh/upper arm at ``-lean + angle``; knee: shank at ``thigh - knee`` (flexion puts the
shank behind the thigh's line); elbow: forearm at ``upper arm + elbow`` (flexion brings it forward);
foot: ankle to toe at 90° to the shank, pointing forward. Camera frame: X right, Y down, Z away.
Facing right maps body (x, y, z) to camera (X, -Y, -Z) (the right side is near), facing left to
(-X, -Y, Z); yaw turns the person about the vertical so that the front comes toward the camera.
"""

from __future__ import annotations

import numpy as np

from ..conventions import JOINT_NAMES, KEYPOINT_NAMES

__all__ = ["GEOMETRY", "RADII", "SEGMENTS", "SEGMENT_NAMES", "body_points", "camera_rotation", "POINT_NAMES"]

#: Segment lengths and offsets, in thigh lengths (shared numbers with the tracker's body model).
GEOMETRY: dict[str, float] = {
    "thigh": 1.0,
    "shank": 1.0,
    "foot": 0.35,
    "trunk": 1.35,  # pelvis centre to neck
    "neck_head": 0.35,  # neck to head centre
    "head_radius": 0.22,
    "upper_arm": 0.75,
    "forearm": 0.7,
    "hip_offset": 0.2,  # lateral, each side
    "shoulder_offset": 0.3,
}

#: Capsule radii (half thickness), in thigh lengths, before ``limb_thickness``.
RADII: dict[str, float] = {
    "trunk": 0.22,
    "head": 0.22,
    "thigh": 0.13,
    "shank": 0.10,
    "foot": 0.06,
    "upper_arm": 0.09,
    "forearm": 0.075,
}

#: Drawn segments: (name, kind, first point, second point, side or None), in the order of the
#: tracker's skeleton segments (``vid2gait.body.SEGMENT_NAMES``), so label indices agree.
SEGMENTS: tuple[tuple[str, str, str, str, str | None], ...] = (
    ("trunk", "trunk", "pelvis", "neck", None),
    ("head", "head", "head", "head", None),
    *(
        (f"{s}_{kind}", kind, a.format(s=s), b.format(s=s), s)
        for s in ("left", "right")
        for kind, a, b in (
            ("upper_arm", "{s}_shoulder", "{s}_elbow"),
            ("forearm", "{s}_elbow", "{s}_wrist"),
            ("thigh", "{s}_hip", "{s}_knee"),
            ("shank", "{s}_knee", "{s}_ankle"),
            ("foot", "{s}_ankle", "{s}_toe"),
        )
    ),
)

#: Segment names, the values of ``StickVideo.labels`` (index into this tuple; -1 is background).
SEGMENT_NAMES: tuple[str, ...] = tuple(seg[0] for seg in SEGMENTS)

#: All points computed by :func:`body_points`: the keypoints plus the toes.
POINT_NAMES: tuple[str, ...] = (*KEYPOINT_NAMES, "left_toe", "right_toe")


def _dir(phi: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(phi), -np.cos(phi), np.zeros_like(phi)], axis=-1)


def body_points(angles: np.ndarray, lean: np.ndarray) -> np.ndarray:
    """3-D body-frame positions of :data:`POINT_NAMES`.

    Parameters
    ----------
    angles : ndarray of shape (n_frames, 8)
        Joint angles in radians, :data:`~vid2gait.conventions.JOINT_NAMES` order.
    lean : ndarray of shape (n_frames,)
        Trunk lean in radians, positive forward.

    Returns
    -------
    ndarray of shape (n_frames, len(POINT_NAMES), 3)
        Points in the body frame (pelvis centre at the origin), thigh lengths.
    """
    angles = np.asarray(angles, dtype=float)
    lean = np.asarray(lean, dtype=float)
    g = GEOMETRY
    n = angles.shape[0]
    col = {name: angles[:, i] for i, name in enumerate(JOINT_NAMES)}
    up = -_dir(-lean)  # trunk up axis
    ez = np.array([0.0, 0.0, 1.0])
    pts: dict[str, np.ndarray] = {}
    pts["pelvis"] = np.zeros((n, 3))
    pts["neck"] = g["trunk"] * up
    pts["head"] = pts["neck"] + g["neck_head"] * up
    for side, sign in (("left", -1.0), ("right", 1.0)):
        hip = pts["pelvis"] + sign * g["hip_offset"] * ez
        thigh_phi = -lean + col[f"{side}_hip"]
        knee = hip + g["thigh"] * _dir(thigh_phi)
        shank_phi = thigh_phi - col[f"{side}_knee"]
        ankle = knee + g["shank"] * _dir(shank_phi)
        toe = ankle + g["foot"] * _dir(shank_phi + np.pi / 2)
        shoulder = pts["neck"] + sign * g["shoulder_offset"] * ez
        arm_phi = -lean + col[f"{side}_shoulder"]
        elbow = shoulder + g["upper_arm"] * _dir(arm_phi)
        wrist = elbow + g["forearm"] * _dir(arm_phi + col[f"{side}_elbow"])
        pts.update({f"{side}_hip": hip, f"{side}_knee": knee, f"{side}_ankle": ankle, f"{side}_toe": toe,
                    f"{side}_shoulder": shoulder, f"{side}_elbow": elbow, f"{side}_wrist": wrist})
    return np.stack([pts[name] for name in POINT_NAMES], axis=1)


def camera_rotation(facing: str, yaw_deg: float) -> np.ndarray:
    """Rotation (3, 3) from the body frame to the camera frame (X right, Y down, Z away).

    Positive ``yaw_deg`` turns the person's front toward the camera (negative camera Z).
    """
    psi = np.radians(float(yaw_deg))
    if facing == "right":
        flip = np.diag([1.0, -1.0, -1.0])
        alpha = -psi
    else:
        flip = np.diag([-1.0, -1.0, 1.0])
        alpha = psi
    c, s = np.cos(alpha), np.sin(alpha)
    yaw = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # rotation about body y
    return flip @ yaw
