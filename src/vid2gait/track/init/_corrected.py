"""The tracked poses of a calibration, as a function of the correction: capsule ends and radii in the
image, their velocities per joint angle, and the signed distance of points to the capsules' outline
(private helpers of :mod:`._calibrate`)."""

from __future__ import annotations

import math

import numpy as np

from ...body import Pose, Skeleton
from ...body._skeleton import root_rotation

__all__ = ["CorrectedPoses", "nearest_capsule"]


class CorrectedPoses:
    """The skeleton posed at tracked poses plus one shared correction; capsule outlines in pixels."""

    def __init__(self, skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, facing: str, yaw: float,
                 ref: int):
        self.skeleton = skeleton
        self.angles = angles
        self.ref = angles[ref].copy()
        self.root = root
        self.facing = facing
        self.yaw = yaw
        self.cy = math.cos(yaw)
        #: (n_seg,): the segments whose radii the thickness factor scales (all but the head)
        self.body = np.array([name != "head" for name in skeleton.segment_names])
        #: (n_seg, 8): whether each joint moves each segment
        self.moved = skeleton.chain.chain_mask

    def pose(self, k: int, q: np.ndarray) -> Pose:
        r = self.root[k]
        lean0 = math.atan2(math.tan(r[2]), self.cy) if abs(self.cy) > 1e-9 else float(r[2])
        return Pose(position=r[:2] + q[:2], scale=float(r[3] * math.exp(q[3])),
                    rotation=root_rotation(lean0 + q[2], facing=self.facing, yaw=self.yaw + q[21]),
                    angles=self.angles[k] + q[4:12] + q[13:21] * (self.angles[k] - self.ref),
                    facing=self.facing, yaw=self.yaw + q[21])

    def capsules(self, k: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Capsule axis ends ``(n_seg, 2, 2)`` and radii ``(n_seg,)`` in pixels (radii with the pad)."""
        ends, radii, _ = self.capsules_3d(k, q)
        return ends, radii

    def capsules_3d(self, k: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`capsules` and the image velocity ``(8, n_seg, 2, 2)`` of the ends per joint angle."""
        pose = self.pose(k, q)
        sk = self.skeleton
        G = sk.segment_poses(pose)
        ends = np.einsum("kij,kej->kei", G[:, :3, :3], sk.capsule_ends) + G[:, None, :3, 3]
        s = float(pose.scale)
        axes, centres = sk.chain.current_axes(pose.root, pose.angles)
        rel = ends[None] - centres[:, None, None, :]  # (8, n_seg, 2, 3)
        w = axes[:, None, None, :]
        vel = np.stack([w[..., 1] * rel[..., 2] - w[..., 2] * rel[..., 1],
                        w[..., 2] * rel[..., 0] - w[..., 0] * rel[..., 2]], axis=-1)  # (w x rel)[:2]
        vel *= s * self.moved.T[:, :, None, None]
        radii = sk.capsule_radii * s * np.where(self.body, math.exp(q[22]), 1.0) + q[12]
        return ends[:, :, :2] * s + np.asarray(pose.position, float), radii, vel


def nearest_capsule(ends: np.ndarray, radii: np.ndarray, pts: np.ndarray):
    """Signed distance of ``pts`` to the union of capsules, the nearest capsule, its axis parameter
    and the unit normal (point minus closest axis point)."""
    a = ends[:, 0, None, :]
    d = ends[:, 1, None, :] - a
    dd = np.maximum((d * d).sum(-1), 1e-12)
    t = np.clip(((pts[None] - a) * d).sum(-1) / dd, 0.0, 1.0)
    diff = pts[None] - (a + t[..., None] * d)
    dist = np.sqrt((diff * diff).sum(-1))
    sd = dist - radii[:, None]
    k = np.argmin(sd, axis=0)
    cols = np.arange(pts.shape[0])
    nrm = diff[k, cols] / np.maximum(dist[k, cols], 1e-9)[:, None]
    return sd[k, cols], k, t[k, cols], nrm
