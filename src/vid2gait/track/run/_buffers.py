"""The per-frame arrays the frame loop fills (one row per frame of the clip)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...body import Pose, Skeleton
from ...conventions import JOINT_NAMES, KEYPOINT_NAMES
from .._shared import LIMBS

__all__ = ["TrackBuffers"]


@dataclass(eq=False)
class TrackBuffers:
    """Angles (n, 8), root (n, 4; input pixels), keypoints (n, 15, 2; input pixels), residuals (n,),
    confidence (n,), lost flags (n,) and hidden limbs (n, 4) of a clip; a frame not tracked is lost.
    ``facing`` (n,): the facing each frame was fitted with ('' where not stored; the leg-swap stage's
    near side: a re-acquired run may face the other way)."""

    angles: np.ndarray
    root: np.ndarray
    keypoints: np.ndarray
    residuals: np.ndarray
    confidence: np.ndarray
    lost: np.ndarray
    hidden: np.ndarray
    facing: np.ndarray | None = None

    @classmethod
    def empty(cls, n: int) -> TrackBuffers:
        """Buffers for ``n`` frames, every frame lost."""
        return cls(angles=np.full((n, len(JOINT_NAMES)), np.nan), root=np.full((n, 4), np.nan),
                   keypoints=np.full((n, len(KEYPOINT_NAMES), 2), np.nan), residuals=np.full(n, np.nan),
                   confidence=np.zeros(n), lost=np.ones(n, dtype=bool),
                   hidden=np.zeros((n, len(LIMBS)), dtype=bool), facing=np.full(n, "", dtype="<U5"))

    def store(self, t: int, pose: Pose, skeleton: Skeleton, factor: float, confidence: float,
              rms: float) -> None:
        """Frame ``t`` tracked at ``pose`` (working pixels; reported in input pixels, ``/ factor``; the
        ``JOINT_NAMES`` angles: a skeleton's ankles are not reported)."""
        self.angles[t] = pose.angles[:len(JOINT_NAMES)]
        r = pose.root_row()
        self.root[t] = [r[0] / factor, r[1] / factor, r[2], r[3] / factor]
        self.keypoints[t] = skeleton.keypoints_at(pose) / factor
        self.residuals[t] = rms
        self.confidence[t] = confidence
        self.lost[t] = False
        if self.facing is not None:
            self.facing[t] = pose.facing

    def forget(self, first: int, last: int) -> None:
        """Frames ``first .. last`` (inclusive) lost: NaN, confidence 0."""
        s = slice(first, last + 1)
        self.angles[s] = np.nan
        self.root[s] = np.nan
        self.keypoints[s] = np.nan
        self.confidence[s] = 0.0
        self.lost[s] = True
