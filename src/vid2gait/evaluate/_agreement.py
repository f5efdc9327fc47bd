"""Agreement of tracked keypoints with a reference: on the person or not, and image-plane angles.

Real footage has no ground truth; a reference (keypoints marked by hand, a learned detector) stands in for
it. These measures compare the tracker with any reference in the same way: the share of frames whose
pelvis is within a fraction of the person's height of the reference's, the share reported as tracked
while off the person ("confidently wrong"), and flexion angles read off both sets of keypoints in the
image plane (which equal the sagittal angles in a side view), so that a detector with 2-D keypoints
only can be compared angle for angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import JOINT_NAMES, KEYPOINT_NAMES

__all__ = ["image_angles", "KeypointAgreement", "keypoint_agreement"]

_K = {n: i for i, n in enumerate(KEYPOINT_NAMES)}
#: per joint: (proximal keypoint, joint keypoint, distal keypoint, sign toward flexion for facing right);
#: hip and shoulder are measured from the trunk's downward axis (neck to pelvis)
_JOINTS = {
    "shoulder": ("shoulder", "elbow", -1.0),
    "elbow": ("elbow", "wrist", -1.0),
    "hip": ("hip", "knee", -1.0),
    "knee": ("knee", "ankle", 1.0),
}
#: the pelvis within this share of the person's height of the reference's counts as on the person
#: (issue 13's measure)
ON_PERSON_SHARE = 0.2


def _signed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle from vector ``a`` to ``b`` (image axes, y down), radians in (-pi, pi]."""
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = (a * b).sum(axis=-1)
    return np.arctan2(cross, dot)


def image_angles(keypoints: np.ndarray, facing: str) -> np.ndarray:
    """The eight flexion angles (radians, ``JOINT_NAMES`` order) in the image plane of (n, 15, 2) keypoints.

    Hip and shoulder: from the trunk's downward axis (neck to pelvis) to the thigh / upper arm; knee and
    elbow: from the proximal segment's line to the distal one; signs as in ``docs/conventions.md``
    (positive toward the facing direction for hip, shoulder, elbow; knee positive when the shank is behind
    the thigh). NaN where a keypoint is NaN.
    """
    kp = np.asarray(keypoints, float)
    if kp.ndim != 3 or kp.shape[1:] != (len(KEYPOINT_NAMES), 2):
        raise ValueError(f"keypoints must have shape (n_frames, {len(KEYPOINT_NAMES)}, 2); got {kp.shape}")
    if facing not in ("left", "right"):
        raise ValueError(f"facing must be 'left' or 'right'; got {facing!r}")
    mirror = 1.0 if facing == "right" else -1.0
    down = kp[:, _K["pelvis"]] - kp[:, _K["neck"]]
    out = np.full((len(kp), len(JOINT_NAMES)), np.nan)
    for j, name in enumerate(JOINT_NAMES):
        side, kind = name.split("_")
        near, far, sign = _JOINTS[kind]
        seg = kp[:, _K[f"{side}_{far}"]] - kp[:, _K[f"{side}_{near}"]]
        if kind in ("hip", "shoulder"):
            ref = down
        else:
            parent = {"elbow": ("shoulder", "elbow"), "knee": ("hip", "knee")}[kind]
            ref = kp[:, _K[f"{side}_{parent[1]}"]] - kp[:, _K[f"{side}_{parent[0]}"]]
        out[:, j] = sign * mirror * _signed(ref, seg)
    return out


@dataclass(frozen=True)
class KeypointAgreement:
    """Agreement over the frames where the reference has the person (see :func:`keypoint_agreement`)."""

    frames: int  # frames with a reference
    on_person: float  # share of them whose pelvis is within ON_PERSON_SHARE of the height
    reported: float  # share reported tracked (finite pelvis, confidence > 0)
    confidently_wrong: float  # share reported tracked while off the person
    angle_rmse_deg: dict  # per joint, image-plane angles, over frames both report and are on the person

    def to_dict(self) -> dict:
        return {"frames": self.frames, "on_person": round(self.on_person, 4),
                "reported": round(self.reported, 4), "confidently_wrong": round(self.confidently_wrong, 4),
                "angle_rmse_deg": {k: (round(v, 2) if np.isfinite(v) else None)
                                   for k, v in self.angle_rmse_deg.items()}}


def keypoint_agreement(tracked: np.ndarray, confidence: np.ndarray, reference: np.ndarray,
                       facing: str) -> KeypointAgreement:
    """Compare tracked keypoints (n, 15, 2) and their confidence (n,) with reference keypoints (n, 15, 2)
    (NaN rows: no reference in that frame); the person's height is the reference's head-to-ankle extent."""
    tracked, reference = np.asarray(tracked, float), np.asarray(reference, float)
    conf = np.asarray(confidence, float)
    if tracked.shape != reference.shape or len(conf) != len(tracked):
        raise ValueError(f"tracked {tracked.shape}, reference {reference.shape} and confidence "
                         f"{conf.shape} must cover the same frames")
    has_ref = np.isfinite(reference[:, _K["pelvis"]]).all(axis=1)
    ys = reference[:, :, 1]
    height = np.nanmax(np.where(np.isfinite(ys), ys, -np.inf), axis=1) - np.nanmin(
        np.where(np.isfinite(ys), ys, np.inf), axis=1)
    err = np.linalg.norm(tracked[:, _K["pelvis"]] - reference[:, _K["pelvis"]], axis=1)
    reported = np.isfinite(err) & (conf > 0)
    on = reported & (err <= ON_PERSON_SHARE * height)
    n = int(has_ref.sum())
    both = has_ref & on
    a_t, a_r = image_angles(tracked, facing), image_angles(reference, facing)
    d = np.degrees(np.angle(np.exp(1j * (a_t - a_r))))
    rmse = {}
    for j, name in enumerate(JOINT_NAMES):
        col = d[both, j]
        col = col[np.isfinite(col)]
        rmse[name] = float(np.sqrt(np.mean(col ** 2))) if len(col) else float("nan")

    def share(m: np.ndarray) -> float:
        return float(m[has_ref].mean()) if n else float("nan")

    return KeypointAgreement(frames=n, on_person=share(on), reported=share(reported),
                             confidently_wrong=share(reported & ~on), angle_rmse_deg=rmse)
