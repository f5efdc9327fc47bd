"""Batched kinematics of the template points and the fused photometric normal equations.

All the points of one set (one pyramid level's selection) are moved in one pass per segment (points are
stored grouped by segment) and the brightness rows ``grad I . d uv / d phi`` are built in one expression
from the scalar triple product ``g . (w x (P - q)) = w . (P x g) - g . (w x q)`` (``g = (I_x, I_y, 0)``),
so no per-point (2, 14) Jacobian is ever formed. The columns are those of
:meth:`vid2gait.body.KinematicChain.image_jacobian` (root twist, log-scale, joint angles).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PointSet", "photometric_design", "axes_terms", "design_rows", "normal_equations",
           "compose_normal_equations", "normal_from_moments_jit", "axes_cache",
           "TUKEY_C", "MAD_TO_SIGMA"]


#: Tukey biweight constant (95 % efficiency under Gaussian noise), in robust scales
TUKEY_C = 4.685
#: the median absolute deviation of Gaussian noise times this is its standard deviation
MAD_TO_SIGMA = 1.4826


class PointSet:
    """Template points (grouped by segment) with their chain masks, for fast forward kinematics.

    Parameters
    ----------
    chain : KinematicChain
    segments : ndarray of int, shape (n,)
        Non-decreasing segment indices.
    rest : ndarray of shape (n, 3)
        Rest-frame points.
    """

    def __init__(self, chain, segments: np.ndarray, rest: np.ndarray) -> None:
        seg = np.asarray(segments, dtype=np.int64)
        if len(seg) > 1 and np.any(np.diff(seg) < 0):
            raise ValueError("PointSet needs points grouped by segment (non-decreasing segment indices)")
        self.segments = seg
        self.n = len(seg)
        self.rest_h = np.ones((self.n, 4))
        self.rest_h[:, :3] = rest
        starts = np.searchsorted(seg, np.arange(chain.n_segments + 1))
        self.blocks = [(k, int(starts[k]), int(starts[k + 1])) for k in range(chain.n_segments)
                       if starts[k + 1] > starts[k]]
        self.mask = chain.chain_mask[seg].astype(float)  # (n, n_joints)
        self.maskT = np.ascontiguousarray(self.mask.T)  # (n_joints, n)
        self.rest_hT = np.ascontiguousarray(self.rest_h.T)  # (4, n)
        self.chain = chain
        self._P = np.empty((self.n, 3))
        self._PT = np.empty((3, self.n))
        # runs of consecutive points that the same joints move (segments rigid with their parent, such as
        # a foot on its shank, join the run): the normal equations sum each run's 6 x 6 root moments
        seg_mask = chain.chain_mask.astype(float)
        runs: list[list[int]] = []  # [first point, segment mask row]
        for k, a, _ in self.blocks:
            if runs and np.array_equal(seg_mask[runs[-1][1]], seg_mask[k]):
                continue
            runs.append([a, k])
        self.run_starts = np.array([a for a, _ in runs] + [self.n], dtype=np.int64)
        self.run_mask = np.array([seg_mask[k] for _, k in runs]).reshape(len(runs), chain.n_joints)
        self._active: dict[bytes, tuple] = {}  # per active-parameter set: fixed parts of the run maps
        self.run_of = (np.searchsorted(self.run_starts, np.arange(self.n), side="right") - 1).astype(np.int64)

    def camera_points(self, G: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Camera-frame points (n, 3) for segment poses ``G`` (n_segments, 4, 4)."""
        P = np.empty((self.n, 3)) if out is None else out
        for k, a, b in self.blocks:
            np.matmul(self.rest_h[a:b], G[k, :3, :].T, out=P[a:b])
        return P


    def camera_points_T(self, G: np.ndarray) -> np.ndarray:
        """Camera-frame points as rows (3, n) for segment poses ``G`` (in a buffer reused per call)."""
        PT = self._PT
        for k, a, b in self.blocks:
            np.matmul(G[k, :3, :], self.rest_hT[:, a:b], out=PT[:, a:b])
        return PT


def axes_terms(chain, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Current joint axes ``w'`` (n_joints, 3) and ``w' x q'`` (n_joints, 3) from segment poses ``G``."""
    segs, w0, q0 = axes_cache(chain)
    Gs = G[segs]
    R = Gs[:, :3, :3]
    axes = np.einsum("jab,jb->ja", R, w0)
    q = np.einsum("jab,jb->ja", R, q0) + Gs[:, :3, 3]
    wq = np.empty_like(axes)
    wq[:, 0] = axes[:, 1] * q[:, 2] - axes[:, 2] * q[:, 1]
    wq[:, 1] = axes[:, 2] * q[:, 0] - axes[:, 0] * q[:, 2]
    wq[:, 2] = axes[:, 0] * q[:, 1] - axes[:, 1] * q[:, 0]
    return axes, wq


_AXES: dict[int, tuple] = {}


def photometric_design(P: np.ndarray, mask: np.ndarray, Ix: np.ndarray, Iy: np.ndarray, s: float,
                       axes: np.ndarray, wq: np.ndarray) -> np.ndarray:
    """Rows ``grad I . d uv / d phi`` (n, 6 + n_joints) at camera-frame points ``P`` (n, 3).

    ``s`` is the image scale (pixels per unit at this pyramid level), ``mask`` (n, n_joints) whether each
    joint moves each point, ``axes`` and ``wq`` the output of :func:`axes_terms`.
    """
    n = len(P)
    nj = len(axes)
    A = np.empty((n, 6 + nj))
    X, Y, Z = P[:, 0], P[:, 1], P[:, 2]
    A[:, 0] = Ix
    A[:, 1] = Iy
    A[:, 2] = Ix * X + Iy * Y
    C = A[:, 3:6]
    np.multiply(Z, Iy, out=C[:, 0])
    np.negative(C[:, 0], out=C[:, 0])
    np.multiply(Z, Ix, out=C[:, 1])
    C[:, 2] = X * Iy - Y * Ix
    jt = C @ axes.T
    jt -= np.outer(Ix, wq[:, 0])
    jt -= np.outer(Iy, wq[:, 1])
    jt *= mask
    A[:, 6:] = jt
    A *= s
    return A


def design_rows(PT: np.ndarray, maskT: np.ndarray, Ix: np.ndarray, Iy: np.ndarray, s: float,
                axes: np.ndarray, wq: np.ndarray) -> np.ndarray:
    """:func:`photometric_design` transposed: rows (6 + n_joints, n) from points as rows ``PT`` (3, n)
    and ``maskT`` (n_joints, n) (contiguous rows: the fast layout for the normal equations)."""
    X, Y, Z = PT
    nj = len(axes)
    A = np.empty((6 + nj, len(X)))
    A[0] = Ix
    A[1] = Iy
    np.multiply(Ix, X, out=A[2])
    A[2] += Iy * Y
    np.multiply(Z, Iy, out=A[3])
    np.negative(A[3], out=A[3])
    np.multiply(Z, Ix, out=A[4])
    np.multiply(X, Iy, out=A[5])
    A[5] -= Y * Ix
    J = A[6:]
    np.matmul(axes, A[3:6], out=J)
    J -= wq[:, :1] * Ix
    J -= wq[:, 1:2] * Iy
    J *= maskT
    A *= s
    return A


def normal_equations(kin: PointSet, PT: np.ndarray, idx: np.ndarray, Ix: np.ndarray, Iy: np.ndarray, s: float,
                     axes: np.ndarray, wq: np.ndarray, w: np.ndarray, we: np.ndarray,
                     active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(H, g)`` on the active parameters: ``sum_i w_i a_i a_i^T`` and ``sum_i we_i a_i`` over the rows
    ``a_i`` of :func:`design_rows` at the points ``idx`` (sorted indices into ``kin``).

    A joint's column is a fixed combination of the six root columns, ``J_j = B_j . r`` with
    ``B_j = (-wq_j0, -wq_j1, 0, w_j)``, on the points it moves; the points that the same joints move
    are consecutive (:attr:`PointSet.run_starts`). So each run ``k`` needs only its 6 x 6 moment
    ``M_k = sum w r r^T`` of the root rows ``r``, and ``H = sum_k T_k M_k T_k^T`` with
    ``T_k = [I; mask_k B]`` (14 x 6): the same sums as the full (14, n) design, without forming it.
    """
    m = len(idx)
    if m < _RUNS_MIN_POINTS:  # few points: the full design costs less than the per-run bookkeeping
        A = design_rows(PT[:, idx], kin.maskT[:, idx], Ix, Iy, s, axes, wq)
        return ((A * w) @ A.T)[np.ix_(active, active)], (A @ we)[active]
    X, Y, Z = PT[0, idx], PT[1, idx], PT[2, idx]
    r = np.empty((6, m))
    np.multiply(Ix, s, out=r[0])
    np.multiply(Iy, s, out=r[1])
    np.multiply(r[0], X, out=r[2])
    r[2] += r[1] * Y
    np.multiply(Z, r[1], out=r[3])
    np.negative(r[3], out=r[3])
    np.multiply(Z, r[0], out=r[4])
    np.multiply(X, r[1], out=r[5])
    r[5] -= Y * r[0]
    rT = np.ascontiguousarray(r.T)  # (m, 6): each run's rows contiguous (fast small products)
    rwT = rT * w[:, None]
    bounds = np.searchsorted(idx, kin.run_starts).tolist()
    n_run = len(bounds) - 1
    M = np.empty((n_run, 6, 6))
    v = np.empty((n_run, 6))
    for k in range(n_run):
        a, b = bounds[k], bounds[k + 1]
        np.dot(rwT[a:b].T, rT[a:b], out=M[k])
        np.dot(we[a:b], rT[a:b], out=v[k])
    return compose_normal_equations(kin, M, v, axes, wq, active)


def compose_normal_equations(kin: PointSet, M: np.ndarray, v: np.ndarray, axes: np.ndarray, wq: np.ndarray,
                             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(H, g)`` on the active parameters from each run's root moments ``M`` (n_runs, 6, 6) and ``v``
    (n_runs, 6): ``H = sum_k T_k M_k T_k^T``, ``g = sum_k T_k v_k`` (:func:`normal_equations`)."""
    n_run = len(M)
    # T_k restricted to the active parameters: fixed rows for the root, mask_k B for the joints
    key = active.tobytes()
    hit = kin._active.get(key)
    if hit is None:
        na = len(active)
        root = active[active < 6]
        T0 = np.zeros((n_run, na, 6))
        T0[:, np.arange(len(root)), root] = 1.0
        hit = kin._active[key] = (T0, len(root), active[len(root):] - 6,
                                  np.ascontiguousarray(kin.run_mask[:, active[len(root):] - 6, None]))
    T0, n_root, joints, mask = hit
    B = np.empty((len(joints), 6))
    np.negative(wq[joints, :2], out=B[:, :2])
    B[:, 2] = 0.0
    B[:, 3:] = axes[joints]
    Ta = T0.copy()
    np.multiply(mask, B, out=Ta[:, n_root:, :])
    TM = Ta @ M  # (runs, n_active, 6)
    Tf = Ta.transpose(1, 0, 2).reshape(len(active), -1)
    H = TM.transpose(1, 0, 2).reshape(len(active), -1) @ Tf.T
    g = Tf @ v.reshape(-1)
    return H, g


def normal_from_moments_jit(G, joint_segs, w0, q0, run_mask, active, M, v, H, g):  # pragma: no cover
    """:func:`axes_terms` then :func:`compose_normal_equations` in one loop, compiled by Numba
    (vid2gait._jit): ``H`` (n_active, n_active) and ``g`` (n_active,) from the run moments ``M``, ``v``
    at segment poses ``G``; ``joint_segs``, ``w0``, ``q0`` as :func:`axes_terms` caches them."""
    nj = joint_segs.shape[0]
    B = np.zeros((nj, 6))
    for j in range(nj):
        k = joint_segs[j]
        ax = np.empty(3)
        qq = np.empty(3)
        for r in range(3):
            ax[r] = G[k, r, 0] * w0[j, 0] + G[k, r, 1] * w0[j, 1] + G[k, r, 2] * w0[j, 2]
            qq[r] = G[k, r, 0] * q0[j, 0] + G[k, r, 1] * q0[j, 1] + G[k, r, 2] * q0[j, 2] + G[k, r, 3]
        B[j, 0] = -(ax[1] * qq[2] - ax[2] * qq[1])
        B[j, 1] = -(ax[2] * qq[0] - ax[0] * qq[2])
        B[j, 3], B[j, 4], B[j, 5] = ax[0], ax[1], ax[2]
    na = active.shape[0]
    H[:] = 0.0
    g[:] = 0.0
    T = np.zeros((na, 6))
    TM = np.empty((na, 6))
    for k in range(M.shape[0]):
        for a in range(na):
            p = active[a]
            for c in range(6):
                T[a, c] = (1.0 if c == p else 0.0) if p < 6 else run_mask[k, p - 6] * B[p - 6, c]
        for a in range(na):
            for c in range(6):
                acc = 0.0
                for d in range(6):
                    acc += T[a, d] * M[k, d, c]
                TM[a, c] = acc
            acc = 0.0
            for d in range(6):
                acc += T[a, d] * v[k, d]
            g[a] += acc
        for a in range(na):
            for b in range(a, na):
                acc = 0.0
                for c in range(6):
                    acc += TM[a, c] * T[b, c]
                H[a, b] += acc
    for a in range(na):
        for b in range(a):
            H[a, b] = H[b, a]


def axes_cache(chain) -> tuple:
    """The chain's ``(joint segments, w0, q0)`` that :func:`axes_terms` uses (cached per chain)."""
    c = _AXES.get(id(chain))
    if c is None or c[0] is not chain:
        tw = chain.twists
        segs = np.array([chain._joint_segment[j] for j in range(chain.n_joints)], dtype=np.int64)
        c = _AXES[id(chain)] = (chain, segs, tw[:, 3:].copy(), np.cross(tw[:, 3:], tw[:, :3]))
    return c[1:]


#: below this many points :func:`normal_equations` forms the full design (measured faster)
_RUNS_MIN_POINTS = 450
