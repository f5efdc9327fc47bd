"""The default gait skeleton: segments, joints, capsule shapes, keypoints, and its root pose.

Convention
----------
Body frame: x forward, y up, z to the person's right; the pelvis centre is the origin
(``docs/conventions.md``). Unit length = thigh length. Joints are the eight 1-DOF sagittal joints of
:data:`vid2gait.conventions.JOINT_NAMES`; hips, shoulders and elbows turn about ``+z`` (positive =
forward), knees about ``-z`` (positive = shank behind the thigh's line). The foot points forward, at
90 degrees to the shank: fixed, or (``ankles=True``) turned by an ankle hinge about ``+z`` through the
ankle, two further joints :data:`ANKLE_NAMES` after the eight (positive = toe up, dorsiflexion; 0 =
neutral), not among the output angles. The root rotation (body to camera frame) is
``R_facing @ R_y(+-yaw) @ R_z(-lean)``: lean tilts the trunk toward the facing direction, positive
yaw turns the person's front toward the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..conventions import FACINGS, JOINT_NAMES, KEYPOINT_NAMES
from ..errors import InputShapeError, listed
from ._chain import Camera, KinematicChain, revolute_twist

__all__ = ["Skeleton", "Pose", "root_rotation", "DEFAULT_GEOMETRY", "ANKLE_NAMES"]

#: Proportions of the default skeleton (unit = thigh length), shared with ``vid2gait.synthetic``.
DEFAULT_GEOMETRY: dict[str, float] = {
    "thigh": 1.0, "shank": 1.0, "foot": 0.35, "trunk": 1.35, "neck_head": 0.35, "head_radius": 0.22,
    "upper_arm": 0.75, "forearm": 0.7, "hip_half_width": 0.2, "shoulder_half_width": 0.3,
    "r_trunk": 0.22, "r_thigh": 0.13, "r_shank": 0.10, "r_foot": 0.06, "r_upper_arm": 0.09,
    "r_forearm": 0.075,
}

#: The radii of every segment but the head (:meth:`Skeleton.thickened`).
_BODY_RADII = ("r_trunk", "r_thigh", "r_shank", "r_foot", "r_upper_arm", "r_forearm")

SEGMENT_NAMES: tuple[str, ...] = (
    "trunk", "head",
    "left_upper_arm", "left_forearm", "left_thigh", "left_shank", "left_foot",
    "right_upper_arm", "right_forearm", "right_thigh", "right_shank", "right_foot",
)
_PARENTS = (-1, 0, 0, 2, 0, 4, 5, 0, 7, 0, 9, 10)
_JOINTS = (-1, -1, 0, 1, 2, 3, -1, 4, 5, 6, 7, -1)  # indices into JOINT_NAMES
#: The ankle hinges of a skeleton with ``ankles=True``: chain joints 8 and 9, after JOINT_NAMES.
ANKLE_NAMES: tuple[str, ...] = ("left_ankle", "right_ankle")
_ANKLE_JOINTS = (-1, -1, 0, 1, 2, 3, 8, 4, 5, 6, 7, 9)  # ... the feet on their ankles
_FACING_R = {"right": np.diag([1.0, -1.0, -1.0]), "left": np.diag([-1.0, -1.0, 1.0])}


def _check_facing(facing: str) -> str:
    if facing not in FACINGS:
        raise ValueError(f"facing must be one of {FACINGS}; got {facing!r}")
    return facing


def root_rotation(lean: float, *, facing: str, yaw: float = 0.0) -> np.ndarray:
    """Body-to-camera rotation for a trunk lean (3-D, sagittal), facing and yaw (radians).

    Returns
    -------
    ndarray of shape (3, 3)
    """
    sign = -1.0 if _check_facing(facing) == "right" else 1.0
    a = sign * yaw
    Ry = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    c, s = math.cos(-lean), math.sin(-lean)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return _FACING_R[facing] @ Ry @ Rz


@dataclass(frozen=True, eq=False)
class Pose:
    """One pose of a skeleton in an image.

    Parameters
    ----------
    position : ndarray of shape (2,)
        Pelvis centre, pixels.
    scale : float
        Pixels per unit length.
    rotation : ndarray of shape (3, 3)
        Body-to-camera rotation (see :func:`root_rotation`).
    angles : ndarray of shape (8,) or (10,)
        Joint angles in ``JOINT_NAMES`` order, radians, then the ankles (:data:`ANKLE_NAMES`) for a
        skeleton that has them (left out: neutral).
    facing : {'left', 'right'}
    yaw : float
        Yaw used to build ``rotation`` (radians); informative.
    """

    position: np.ndarray
    scale: float
    rotation: np.ndarray
    angles: np.ndarray
    facing: str = "right"
    yaw: float = 0.0
    meta: dict = field(default_factory=dict)

    @property
    def root(self) -> np.ndarray:
        """Root transform (4, 4) with the pelvis at the camera origin (the image offset is the camera's)."""
        g = np.eye(4)
        g[:3, :3] = self.rotation
        return g

    @property
    def camera(self) -> Camera:
        """The scaled orthographic camera that puts the pelvis at ``position``."""
        return Camera(scale=float(self.scale), offset=(float(self.position[0]), float(self.position[1])))

    @property
    def trunk_lean(self) -> float:
        """Image lean of the trunk from the vertical, positive toward the facing direction (radians)."""
        up = self.rotation @ np.array([0.0, 1.0, 0.0])
        sign = 1.0 if self.facing == "right" else -1.0
        return float(math.atan2(sign * up[0], -up[1]))

    def root_row(self) -> np.ndarray:
        """``[x_px, y_px, trunk, scale]`` (``ROOT_COLUMNS``)."""
        return np.array([self.position[0], self.position[1], self.trunk_lean, self.scale])

    @classmethod
    def from_root_row(cls, row: np.ndarray, angles: np.ndarray, *, facing: str, yaw: float = 0.0) -> Pose:
        """The pose with root ``row`` (``[x_px, y_px, trunk, scale]``, :meth:`root_row`) and ``angles``
        (radians; a NaN angle is posed at 0); ``trunk`` is the image lean, turned into the 3-D lean
        that shows it at this ``yaw``."""
        r = np.asarray(row, dtype=float)
        cy = math.cos(yaw)
        lean = math.atan2(math.tan(r[2]), cy) if abs(cy) > 1e-9 else float(r[2])
        a = np.asarray(angles, dtype=float)
        return cls(position=r[:2].copy(), scale=float(r[3]),
                   rotation=root_rotation(lean, facing=facing, yaw=yaw),
                   angles=np.where(np.isfinite(a), a, 0.0), facing=facing, yaw=yaw)


def _distal(joint: str) -> list[int]:
    side, part = joint.split("_")
    below = {"shoulder": ("elbow", "wrist"), "elbow": ("wrist",),
             "hip": ("knee", "ankle"), "knee": ("ankle",)}
    return [KEYPOINT_NAMES.index(f"{side}_{name}") for name in below[part]]


#: Keypoints placed by each joint's angle (those below it on its limb).
_DISTAL: dict[str, list[int]] = {j: _distal(j) for j in JOINT_NAMES}


class Skeleton:
    """The default gait skeleton (pelvis root; trunk, head, arms, legs with feet), capsule shapes.

    Parameters
    ----------
    geometry : dict, optional
        Lengths and radii (keys of :data:`DEFAULT_GEOMETRY`), units of thigh length; missing keys take
        the defaults.
    ankles : bool, default False
        Give each foot an ankle hinge (chain joints 8, 9: :data:`ANKLE_NAMES`); poses may still give the
        eight ``JOINT_NAMES`` angles alone (the ankles then neutral).
    """

    segment_names = SEGMENT_NAMES
    #: the output joints (the chain's first eight; ``chain.joint_names`` adds the ankles where present)
    joint_names = JOINT_NAMES

    def __init__(self, geometry: dict[str, float] | None = None, *, ankles: bool = False) -> None:
        geo = dict(DEFAULT_GEOMETRY)
        if geometry:
            unknown = set(geometry) - set(DEFAULT_GEOMETRY)
            if unknown:
                raise ValueError(f"unknown skeleton geometry keys {listed(sorted(unknown))}; "
                                 f"expected some of {listed(sorted(DEFAULT_GEOMETRY))}")
            geo.update({k: float(v) for k, v in geometry.items()})
        bad = {k: v for k, v in geo.items() if not (math.isfinite(v) and v > 0)}
        if bad:
            raise ValueError(f"skeleton geometry must be positive and finite; got {bad}")
        self.geometry = geo
        g = geo
        neck = np.array([0.0, g["trunk"], 0.0])
        head = neck + [0.0, g["neck_head"], 0.0]
        pts: dict[str, np.ndarray] = {"pelvis": np.zeros(3), "neck": neck, "head": head}
        for side, sz in (("left", -1.0), ("right", 1.0)):
            sh = np.array([0.0, g["trunk"], sz * g["shoulder_half_width"]])
            hip = np.array([0.0, 0.0, sz * g["hip_half_width"]])
            pts[f"{side}_shoulder"] = sh
            pts[f"{side}_elbow"] = sh - [0.0, g["upper_arm"], 0.0]
            pts[f"{side}_wrist"] = sh - [0.0, g["upper_arm"] + g["forearm"], 0.0]
            pts[f"{side}_hip"] = hip
            pts[f"{side}_knee"] = hip - [0.0, g["thigh"], 0.0]
            pts[f"{side}_ankle"] = hip - [0.0, g["thigh"] + g["shank"], 0.0]
            pts[f"{side}_toe"] = pts[f"{side}_ankle"] + [g["foot"], 0.0, 0.0]
        self.rest_points = pts
        z = np.array([0.0, 0.0, 1.0])
        self.ankles = bool(ankles)
        names = JOINT_NAMES + (ANKLE_NAMES if self.ankles else ())
        twists = []
        for name in names:
            side, kind = name.split("_")
            centre = pts[f"{side}_{kind}"]
            twists.append(revolute_twist(-z if kind == "knee" else z, centre))
        self.chain = KinematicChain(SEGMENT_NAMES, _PARENTS, _ANKLE_JOINTS if self.ankles else _JOINTS,
                                    np.array(twists), joint_names=names, n_required=len(JOINT_NAMES))
        caps = [(pts["pelvis"], neck, g["r_trunk"]), (head, head, g["head_radius"])]
        for side in ("left", "right"):
            caps += [
                (pts[f"{side}_shoulder"], pts[f"{side}_elbow"], g["r_upper_arm"]),
                (pts[f"{side}_elbow"], pts[f"{side}_wrist"], g["r_forearm"]),
                (pts[f"{side}_hip"], pts[f"{side}_knee"], g["r_thigh"]),
                (pts[f"{side}_knee"], pts[f"{side}_ankle"], g["r_shank"]),
                (pts[f"{side}_ankle"], pts[f"{side}_toe"], g["r_foot"]),
            ]
        #: capsule ends (n_segments, 2, 3) in the body frame at the zero pose, and radii (n_segments,)
        self.capsule_ends = np.array([[a, b] for a, b, _ in caps])
        self.capsule_radii = np.array([r for _, _, r in caps])
        kp_seg = {"head": "head", "neck": "trunk", "pelvis": "trunk"}
        for side in ("left", "right"):
            kp_seg |= {f"{side}_shoulder": "trunk", f"{side}_elbow": f"{side}_upper_arm",
                       f"{side}_wrist": f"{side}_forearm", f"{side}_hip": "trunk",
                       f"{side}_knee": f"{side}_thigh", f"{side}_ankle": f"{side}_shank"}
        #: segment index and rest position of each keypoint (KEYPOINT_NAMES order)
        self.keypoint_segments = np.array([SEGMENT_NAMES.index(kp_seg[n]) for n in KEYPOINT_NAMES])
        self.keypoint_rest = np.array([pts[n] for n in KEYPOINT_NAMES])

    # ------------------------------------------------------------------ serialisation
    def thickened(self, factor: float) -> Skeleton:
        """This skeleton with every capsule radius but the head's multiplied by ``factor`` (people are not
        built like the default skeleton: the automatic initialisation's calibration measures it)."""
        factor = float(factor)
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"thickness factor must be positive and finite; got {factor!r}")
        geo = dict(self.geometry)
        for k in _BODY_RADII:
            geo[k] *= factor
        return type(self)(geo, ankles=self.ankles)

    def with_ankles(self) -> Skeleton:
        """This skeleton with an ankle hinge on each foot (the same geometry; itself if it has them)."""
        return self if self.ankles else type(self)(self.geometry, ankles=True)

    def to_dict(self) -> dict:
        """JSON-able description (``{"kind": "gait-skeleton", "version": 1, "geometry": {...}}``, and
        ``"ankles": true`` for a skeleton with ankle hinges)."""
        doc = {"kind": "gait-skeleton", "version": 1, "geometry": dict(self.geometry)}
        return doc | {"ankles": True} if self.ankles else doc

    @classmethod
    def from_dict(cls, doc: dict) -> Skeleton:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(doc, dict) or doc.get("kind") != "gait-skeleton":
            raise ValueError(f"not a skeleton description (expected kind 'gait-skeleton'); got {doc!r:.80}")
        return cls(doc.get("geometry"), ankles=bool(doc.get("ankles", False)))

    # ------------------------------------------------------------------ posing
    def keypoints_at(self, pose: Pose) -> np.ndarray:
        """Pixel keypoints ``(15, 2)`` (``KEYPOINT_NAMES`` order) of the skeleton at ``pose``."""
        P = self.chain.points(pose.root, pose.angles, self.keypoint_segments, self.keypoint_rest)
        return pose.camera.project(P)

    def pose_keypoints(self, angles: np.ndarray, root: np.ndarray, *, facing: str,
                       yaw: float = 0.0) -> np.ndarray:
        """Pixel keypoints of a pose sequence.

        Parameters
        ----------
        angles : ndarray of shape (n_frames, 8)
            Joint angles, radians, ``JOINT_NAMES`` order.
        root : ndarray of shape (n_frames, 4)
            ``[x_px, y_px, trunk, scale]``; trunk is the image lean (radians, toward the facing side).
        facing : {'left', 'right'}
        yaw : float, default 0
            Radians; positive turns the front toward the camera.

        Returns
        -------
        ndarray of shape (n_frames, 15, 2)
            NaN rows where the root holds NaN; a NaN joint angle (a limb not observed) makes only the
            keypoints below that joint NaN (elbow and wrist for a shoulder, wrist for an elbow, ...).
        """
        _check_facing(facing)
        a = np.asarray(angles, dtype=float)
        r = np.asarray(root, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(JOINT_NAMES):
            raise InputShapeError(f"angles must have shape (n_frames, {len(JOINT_NAMES)}); got {a.shape}")
        if r.shape != (len(a), 4):
            raise InputShapeError(
                f"root must have shape ({len(a)}, 4) [x_px, y_px, trunk, scale]; got {r.shape}")
        out = np.full((len(a), len(KEYPOINT_NAMES), 2), np.nan)
        for t in range(len(a)):
            if not np.all(np.isfinite(r[t])):
                continue
            unknown = ~np.isfinite(a[t])
            out[t] = self.keypoints_at(Pose.from_root_row(r[t], a[t], facing=facing, yaw=yaw))
            for j in np.flatnonzero(unknown):
                out[t, _DISTAL[JOINT_NAMES[j]]] = np.nan
        return out

    def segment_poses(self, pose: Pose) -> np.ndarray:
        """Camera-frame pose of every segment, shape (n_segments, 4, 4)."""
        return self.chain.segment_poses(pose.root, pose.angles)

    @classmethod
    def from_keypoints(cls, keypoints, *, fit_lengths: bool = True) -> tuple[Skeleton, Pose]:
        """Fit a skeleton and its pose to 15 image keypoints.

        See :func:`vid2gait.body._fit.fit_keypoints`.
        """
        from ._fit import fit_keypoints

        return fit_keypoints(cls, keypoints, fit_lengths=fit_lengths)
