"""The tracked poses of a calibration, as a function of the correction: capsule ends and radii in the
image, their velocities per joint angle, and the signed distance of points to the capsules' outline
(private helpers of :mod:`._calibrate`); :func:`frame_terms_jit`, the per-point residuals and Jacobian
rows that :func:`._calibrate._frame_terms` computes in NumPy, fused into one loop for Numba
(:mod:`vid2gait._jit`; the same operations in the same order, so the same values to the last bit)."""

from __future__ import annotations

import math

import numpy as np

from ..._jit import compiled
from ...body import Pose, Skeleton
from ...body._skeleton import root_rotation

__all__ = ["CorrectedPoses", "nearest_capsule", "frame_terms_jit", "compiled_frame_terms", "signed_distances"]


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
        """Capsule axis ends ``(n_seg, 2, 2)`` and radii ``(n_seg,)`` in pixels (radii with the pad): the
        first two of :meth:`capsules_3d`, without the velocities."""
        pose = self.pose(k, q)
        sk = self.skeleton
        G = sk.segment_poses(pose)
        ends = np.einsum("kij,kej->kei", G[:, :3, :3], sk.capsule_ends) + G[:, None, :3, 3]
        s = float(pose.scale)
        radii = sk.capsule_radii * s * np.where(self.body, math.exp(q[22]), 1.0) + q[12]
        return ends[:, :, :2] * s + np.asarray(pose.position, float), radii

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


def compiled_frame_terms(kernel, model: CorrectedPoses, k: int, pts: np.ndarray, weights: tuple,
                         q: np.ndarray, with_jac: bool, fd_cols: np.ndarray, fd_step: float
                         ) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`._calibrate._frame_terms` by the compiled ``kernel`` (:func:`frame_terms_jit`): ``weights``
    are its ``(dth, vis, off)``, ``fd_cols`` the parameters differentiated numerically by ``fd_step``."""
    dth, vis, off = weights
    if with_jac:
        ends, radii, vel = model.capsules_3d(k, q)
        fd = [model.capsules(k, _stepped(q, int(j), fd_step)) for j in fd_cols]
        fd_ends, fd_radii = np.stack([e for e, _ in fd]), np.stack([r for _, r in fd])
    else:
        ends, radii = model.capsules(k, q)
        vel, fd_ends = np.zeros((8,) + ends.shape), np.zeros((len(fd_cols),) + ends.shape)
        fd_radii = np.zeros((len(fd_cols),) + radii.shape)
    J = np.empty((len(pts) if with_jac else 0, len(q)))
    pos = model.root[k, :2] + q[:2]  # the pose's position
    sd = np.empty(len(pts))
    kernel(ends, radii, vel, fd_ends, fd_radii, fd_step, fd_cols, pts, pos, model.body.astype(float), off,
           vis, dth, float(q[12]), with_jac, sd, J)
    return sd, (J if with_jac else None)


def _stepped(q: np.ndarray, j: int, step: float) -> np.ndarray:
    qj = q.copy()
    qj[j] += step
    return qj


def signed_distances(ends: np.ndarray, radii: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """:func:`nearest_capsule`'s signed distances alone (by :func:`frame_terms_jit` where it is compiled)."""
    kernel = compiled(frame_terms_jit)
    if kernel is None:
        return nearest_capsule(ends, radii, pts)[0]
    none, n_seg = np.zeros(len(ends), dtype=bool), len(ends)
    sd = np.empty(len(pts))
    kernel(ends, radii, np.zeros((8,) + ends.shape), np.zeros((1,) + ends.shape), np.zeros((1, n_seg)), 1.0,
           np.zeros(0, dtype=np.int64), pts, np.zeros(2), none.astype(float), none, np.zeros(8), np.zeros(8),
           0.0, False, sd, np.empty((0, 23)))
    return sd


def frame_terms_jit(ends, radii, vel, fd_ends, fd_radii, fd_step, fd_cols, pts, pos, body, off, vis, dth,
                    pad, with_jac, sd, J):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`nearest_capsule` and the rows of :func:`._calibrate._frame_terms`, point by point, into
    ``sd`` (n,) and, ``with_jac``, ``J`` (n, 23): ``ends``/``radii``/``vel`` of
    :meth:`CorrectedPoses.capsules_3d`, ``fd_ends``/``fd_radii`` (2, ...) the capsules at the correction
    plus ``fd_step`` in the parameters ``fd_cols``, ``pos`` the pelvis, ``body`` (float 0/1) the segments
    the thickness scales, ``off`` the guessed segments, ``vis`` and ``dth`` (8,) the joints' weights and
    tracked changes, ``pad`` the edge pad. The first nearest capsule wins a tie and a NaN distance wins
    (``np.argmin``)."""
    n_seg = ends.shape[0]
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        kb, best, nan_seen = 0, np.inf, False
        tb, exb, eyb, distb = 0.0, 0.0, 0.0, 0.0
        for s in range(n_seg):
            ax, ay = ends[s, 0, 0], ends[s, 0, 1]
            dx, dy = ends[s, 1, 0] - ax, ends[s, 1, 1] - ay
            dd = dx * dx + dy * dy
            if dd < 1e-12:
                dd = 1e-12
            t = ((px - ax) * dx + (py - ay) * dy) / dd
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            ex, ey = px - (ax + t * dx), py - (ay + t * dy)
            dist = np.sqrt(ex * ex + ey * ey)
            v = dist - radii[s]
            if nan_seen:
                continue
            if v != v or v < best:
                kb, best, tb, exb, eyb, distb, nan_seen = s, v, t, ex, ey, dist, v != v
        sd[i] = 0.0 if off[kb] else best
        if not with_jac:
            continue
        den = distb if distb >= 1e-9 else 1e-9
        nx, ny = exb / den, eyb / den
        u = 1.0 - tb
        J[i, 0], J[i, 1] = -nx, -ny
        dcx = u * (ends[kb, 0, 0] - pos[0]) + tb * (ends[kb, 1, 0] - pos[0])
        dcy = u * (ends[kb, 0, 1] - pos[1]) + tb * (ends[kb, 1, 1] - pos[1])
        rp = radii[kb] - pad
        J[i, 3] = -(nx * dcx + ny * dcy) - rp
        J[i, 22] = -rp * body[kb]
        for j in range(8):
            dcx = u * vel[j, kb, 0, 0] + tb * vel[j, kb, 1, 0]
            dcy = u * vel[j, kb, 0, 1] + tb * vel[j, kb, 1, 1]
            J[i, 4 + j] = -(nx * dcx + ny * dcy)
        for f in range(fd_cols.shape[0]):
            d0x = (fd_ends[f, kb, 0, 0] - ends[kb, 0, 0]) / fd_step
            d0y = (fd_ends[f, kb, 0, 1] - ends[kb, 0, 1]) / fd_step
            d1x = (fd_ends[f, kb, 1, 0] - ends[kb, 1, 0]) / fd_step
            d1y = (fd_ends[f, kb, 1, 1] - ends[kb, 1, 1]) / fd_step
            dr = (fd_radii[f, kb] - radii[kb]) / fd_step
            J[i, fd_cols[f]] = -(nx * (u * d0x + tb * d1x) + ny * (u * d0y + tb * d1y)) - dr
        J[i, 12] = -1.0
        for j in range(8):
            J[i, 4 + j] *= vis[j]
        if off[kb]:
            for c in range(J.shape[1]):
                J[i, c] = 0.0
        for j in range(8):
            J[i, 13 + j] = J[i, 4 + j] * dth[j]
