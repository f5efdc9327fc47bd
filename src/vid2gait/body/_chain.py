"""Kinematic chain (product of exponentials), scaled orthographic camera, image Jacobians.

Convention
----------
Points of segment ``k`` are given in the root (body) frame at the zero pose. At pose
``(g_root, theta)`` a point ``p0`` of segment ``k`` is at
``g_root @ exp(xi_1 theta_1) @ ... @ exp(xi_k theta_k) @ p0`` (camera frame), the product over the
joints from the root to ``k`` (``docs/conventions.md``). The camera is scaled orthographic:
``u = s X + c_u``, ``v = s Y + c_v``.

Root perturbations are left (camera-frame) twists, ``g_root <- exp(hat(d)) g_root``; the image
Jacobian's root block has columns ``(v_x, v_y, sigma, w_x, w_y, w_z)``: ``v_z`` is invisible under
orthography and its slot holds ``sigma``, the log-scale rate (``s <- s exp(sigma)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._jit import compiled
from ..errors import InputShapeError
from ._twist import exp

__all__ = ["KinematicChain", "Camera", "revolute_twist", "ROOT_JACOBIAN_COLUMNS"]

#: Names of the six root columns of :meth:`KinematicChain.image_jacobian`.
ROOT_JACOBIAN_COLUMNS: tuple[str, ...] = ("v_x", "v_y", "sigma", "w_x", "w_y", "w_z")


def _cross_rows(a: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``cross(a, B[i])`` for every row of ``B`` (n, 3) (np.cross's axis handling is slow here)."""
    out = np.empty_like(B)
    out[:, 0] = a[1] * B[:, 2] - a[2] * B[:, 1]
    out[:, 1] = a[2] * B[:, 0] - a[0] * B[:, 2]
    out[:, 2] = a[0] * B[:, 1] - a[1] * B[:, 0]
    return out


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def revolute_twist(axis: ArrayLike, point: ArrayLike) -> np.ndarray:
    """Twist ``(-w x q, w)`` of a revolute joint with unit axis ``w`` through ``q``.

    Parameters
    ----------
    axis, point : sequence of 3 floats
        The axis is normalised.

    Returns
    -------
    ndarray of shape (6,)
    """
    w = np.asarray(axis, dtype=float)
    n = np.linalg.norm(w)
    if w.shape != (3,) or not n > 0:
        raise InputShapeError(f"joint axis must be a non-zero 3-vector; got {axis!r}")
    w = w / n
    q = np.asarray(point, dtype=float)
    if q.shape != (3,):
        raise InputShapeError(f"joint point must be a 3-vector; got {point!r}")
    return np.concatenate([-np.cross(w, q), w])


@dataclass(frozen=True)
class Camera:
    """Scaled orthographic camera.

    Parameters
    ----------
    scale : float
        Pixels per unit length, ``s``.
    offset : (c_u, c_v)
        Principal offset, pixels.
    """

    scale: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project camera-frame points.

        Parameters
        ----------
        points : ndarray of shape (..., 3)

        Returns
        -------
        ndarray of shape (..., 2)
            ``(s X + c_u, s Y + c_v)`` in pixels.
        """
        p = np.asarray(points, dtype=float)
        return self.scale * p[..., :2] + np.asarray(self.offset, dtype=float)


class KinematicChain:
    """A tree of rigid segments joined by revolute joints, posed by a product of exponentials.

    Parameters
    ----------
    segment_names : sequence of str, length n_segments
    parents : sequence of int, length n_segments
        Index of each segment's parent (``-1`` for segments rigid with the root). Parents come first.
    joints : sequence of int, length n_segments
        Index of the joint at each segment's proximal end (into ``twists``), or ``-1`` when the segment
        is rigid with its parent.
    twists : ndarray of shape (n_joints, 6)
        Joint twists in the root frame at the zero pose.
    joint_names : sequence of str, length n_joints, optional
    n_required : int, optional
        How many leading joints an ``angles`` vector must give (all by default); the joints after them
        (the skeleton's ankles) are posed at 0 where ``angles`` leaves them out.
    """

    def __init__(self, segment_names: Sequence[str], parents: Sequence[int], joints: Sequence[int],
                 twists: np.ndarray, *, joint_names: Sequence[str] | None = None,
                 n_required: int | None = None) -> None:
        self.segment_names = tuple(segment_names)
        self.parents = tuple(int(p) for p in parents)
        self.joints = tuple(int(j) for j in joints)
        self.twists = np.asarray(twists, dtype=float).reshape(-1, 6)
        n_seg, n_j = len(self.segment_names), len(self.twists)
        if len(self.parents) != n_seg or len(self.joints) != n_seg:
            raise InputShapeError(
                f"parents ({len(self.parents)}) and joints ({len(self.joints)}) must have one entry per "
                f"segment ({n_seg})")
        for k, p in enumerate(self.parents):
            if not -1 <= p < k:
                raise InputShapeError(f"segment {k} has parent {p}; parents must come first (or be -1)")
        self.joint_names = tuple(joint_names) if joint_names is not None else tuple(
            f"joint{j}" for j in range(n_j))
        self.n_required = n_j if n_required is None else int(n_required)
        if not 0 <= self.n_required <= n_j:
            raise InputShapeError(f"n_required must be within 0..{n_j} (the chain's joints); "
                                  f"got {n_required}")
        # chain[k, j]: joint j lies on the path root -> segment k
        chain = np.zeros((n_seg, n_j), dtype=bool)
        for k in range(n_seg):
            if self.parents[k] >= 0:
                chain[k] = chain[self.parents[k]]
            if self.joints[k] >= 0:
                chain[k, self.joints[k]] = True
        self.chain_mask = chain
        self._joint_segment = {self.joints[k]: k for k in range(n_seg) if self.joints[k] >= 0}
        self._cache: dict[bytes, np.ndarray] = {}  # a few recent poses (trackers ask for one pose often)
        # revolute joints (unit axis): Rodrigues' formula with precomputed skew matrices (fast path)
        w = self.twists[:, 3:]
        self._revolute = bool(np.allclose(np.linalg.norm(w, axis=1), 1.0, rtol=0.0, atol=1e-12))
        K = np.zeros((n_j, 3, 3))
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
        K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
        self._K, self._K2 = K, K @ K
        self._E0 = np.zeros((n_j, 4, 4))
        self._E0[:, 3, 3] = 1.0
        self._I3 = np.eye(3)
        self._q = np.cross(w, self.twists[:, :3])  # the point on each axis nearest the origin
        self._order = [(k, self.parents[k], self.joints[k]) for k in range(n_seg)]
        self._parents_arr = np.array(self.parents, dtype=np.int64)
        self._joints_arr = np.array(self.joints, dtype=np.int64)

    @property
    def n_segments(self) -> int:
        return len(self.segment_names)

    @property
    def n_joints(self) -> int:
        return len(self.twists)

    def _check_angles(self, angles: np.ndarray) -> np.ndarray:
        """``angles`` as a flat (n_joints,) vector: all the joints, or the ``n_required`` leading ones
        (the rest posed at 0)."""
        a = np.asarray(angles, dtype=float).reshape(-1)
        if a.shape == (self.n_joints,):
            return a
        if a.shape == (self.n_required,):
            return np.concatenate([a, np.zeros(self.n_joints - self.n_required)])
        sizes = f"({self.n_joints},)"
        if self.n_required < self.n_joints:
            sizes += f" or ({self.n_required},)"
        raise InputShapeError(f"angles must have shape {sizes}; got {np.shape(angles)}")

    def segment_poses(self, root: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Poses of every segment, ``g_root @ prod exp(xi_j theta_j)`` over the chain.

        Parameters
        ----------
        root : ndarray of shape (4, 4)
            Root pose (body frame to camera frame).
        angles : ndarray of shape (n_joints,)
            Joint angles, radians.

        Returns
        -------
        ndarray of shape (n_segments, 4, 4)
        """
        a = self._check_angles(angles)
        root = np.asarray(root, dtype=float)
        key = root.tobytes() + a.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit.copy()
        out = np.empty((self.n_segments, 4, 4))
        kernel = compiled(_revolute_poses_jit) if self._revolute else None
        if kernel is not None:
            kernel(root, a, self._K, self._K2, self._q, self._parents_arr, self._joints_arr, out)
            if len(self._cache) >= 8:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = out.copy()
            return out
        E = self._revolute_exp(a) if self._revolute else exp(self.twists, a)
        for k, p, j in self._order:
            base = root if p < 0 else out[p]
            if j >= 0:
                np.matmul(base, E[j], out=out[k])
            else:
                out[k] = base
        if len(self._cache) >= 8:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = out.copy()
        return out

    def _revolute_exp(self, a: np.ndarray) -> np.ndarray:
        """``exp(xi_j a_j)`` (n_joints, 4, 4) for unit-axis joints: ``[[R, (I - R) q], [0, 1]]``."""
        E = self._E0.copy()  # zeros, with the homogeneous 1
        R = E[:, :3, :3]
        np.multiply(self._K, np.sin(a)[:, None, None], out=R)
        R += self._K2 * (1.0 - np.cos(a))[:, None, None]
        # (I - R) q with R = I + sin K + (1 - cos) K^2
        E[:, :3, 3] = -np.einsum("jab,jb->ja", R, self._q)
        R += self._I3
        return E

    def points(self, root: np.ndarray, angles: np.ndarray, segments: np.ndarray,
               points0: np.ndarray) -> np.ndarray:
        """Forward kinematics of points on segments.

        Parameters
        ----------
        root : ndarray of shape (4, 4)
        angles : ndarray of shape (n_joints,)
        segments : ndarray of int, shape (n_points,)
            Segment of each point.
        points0 : ndarray of shape (n_points, 3)
            The points in the root frame at the zero pose.

        Returns
        -------
        ndarray of shape (n_points, 3)
            Camera-frame positions.
        """
        G = self.segment_poses(root, angles)[np.asarray(segments, dtype=int)]
        p0 = np.asarray(points0, dtype=float)
        return np.einsum("nij,nj->ni", G[:, :3, :3], p0) + G[:, :3, 3]

    def joint_centres(self, root: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Camera-frame position of every joint's point ``q_j`` (shape (n_joints, 3))."""
        G = self.segment_poses(root, angles)
        out = np.empty((self.n_joints, 3))
        for j in range(self.n_joints):
            w, v = self.twists[j, 3:], self.twists[j, :3]
            q = _cross3(w, v)  # the point on the axis nearest the origin
            g = G[self._joint_segment[j]]
            out[j] = g[:3, :3] @ q + g[:3, 3]
        return out

    def current_axes(self, root: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each joint's axis ``w'_j`` and a point ``q'_j`` on it, in the camera frame at this pose.

        Returns
        -------
        axes, points : ndarrays of shape (n_joints, 3)
        """
        G = self.segment_poses(root, angles)
        axes = np.empty((self.n_joints, 3))
        pts = np.empty((self.n_joints, 3))
        for j in range(self.n_joints):
            w, v = self.twists[j, 3:], self.twists[j, :3]
            q = _cross3(w, v)
            g = G[self._joint_segment[j]]  # exp(xi_j theta) fixes the axis, so the segment's pose maps it
            axes[j] = g[:3, :3] @ w
            pts[j] = g[:3, :3] @ q + g[:3, 3]
        return axes, pts

    def image_jacobian(self, root: np.ndarray, angles: np.ndarray, camera: Camera, segments: np.ndarray,
                       points0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image positions of points on segments and their analytic Jacobian.

        Convention
        ----------
        Columns: six root columns ``ROOT_JACOBIAN_COLUMNS`` = ``(v_x, v_y, sigma, w_x, w_y, w_z)`` for the
        left twist ``g_root <- exp(hat(d)) g_root`` (camera frame, ``v`` in scene units) with ``sigma``
        the log-scale rate in the ``v_z`` slot, then one column per joint angle (radians). Rows: pixels.

        Parameters
        ----------
        root : ndarray of shape (4, 4)
        angles : ndarray of shape (n_joints,)
        camera : Camera
        segments : ndarray of int, shape (n_points,)
        points0 : ndarray of shape (n_points, 3)

        Returns
        -------
        uv : ndarray of shape (n_points, 2)
            Projected image positions.
        jac : ndarray of shape (n_points, 2, 6 + n_joints)
            ``d uv / d (root twist, sigma, angles)``.
        """
        seg = np.asarray(segments, dtype=int)
        P = self.points(root, angles, seg, points0)
        s = camera.scale
        n = len(P)
        J = np.zeros((n, 3, 6 + self.n_joints))
        J[:, 0, 0] = 1.0
        J[:, 1, 1] = 1.0
        # w x p for unit w along x, y, z: columns of -skew(p)
        x, y, z = P[:, 0], P[:, 1], P[:, 2]
        J[:, 1, 3], J[:, 2, 3] = -z, y
        J[:, 0, 4], J[:, 2, 4] = z, -x
        J[:, 0, 5], J[:, 1, 5] = -y, x
        axes, qs = self.current_axes(root, angles)
        mask = self.chain_mask[seg]  # (n, n_joints)
        for j in range(self.n_joints):
            m = mask[:, j]
            if np.any(m):
                J[m, :, 6 + j] = _cross_rows(axes[j], P[m] - qs[j])
        jac = s * J[:, :2, :]
        jac[:, :, 2] = s * P[:, :2]  # d(s X)/d sigma = s X
        return camera.project(P), jac


def _revolute_poses_jit(root, a, K, K2, q, parents, joints, out):  # pragma: no cover - compiled
    """:meth:`KinematicChain.segment_poses` for unit-axis joints, compiled by Numba (vid2gait._jit):
    Rodrigues' formula per joint, then the product down the tree, into ``out`` (n_segments, 4, 4)."""
    E = np.zeros((4, 4))
    for k in range(parents.shape[0]):
        p, j = parents[k], joints[k]
        if j < 0:
            for r in range(4):
                for c in range(4):
                    out[k, r, c] = root[r, c] if p < 0 else out[p, r, c]
            continue
        sj, cj = np.sin(a[j]), 1.0 - np.cos(a[j])
        for r in range(3):
            for c in range(3):
                E[r, c] = K[j, r, c] * sj + K2[j, r, c] * cj
        for r in range(3):
            E[r, 3] = -(E[r, 0] * q[j, 0] + E[r, 1] * q[j, 1] + E[r, 2] * q[j, 2])
            E[r, r] += 1.0
        E[3, 3] = 1.0
        for r in range(4):
            for c in range(4):
                acc = 0.0
                for m in range(4):
                    acc += (root[r, m] if p < 0 else out[p, r, m]) * E[m, c]
                out[k, r, c] = acc
