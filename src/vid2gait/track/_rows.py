"""Batched kinematics of the template points and the fused photometric normal equations.

All the points of one set (one pyramid level's selection) are moved in one pass per segment (points are
stored grouped by segment) and the brightness rows ``grad I . d uv / d phi`` are built in one expression
from the scalar triple product ``g . (w x (P - q)) = w . (P x g) - g . (w x q)`` (``g = (I_x, I_y, 0)``),
so no per-point (2, 14) Jacobian is ever formed. The columns are those of
:meth:`vid2gait.body.KinematicChain.image_jacobian` (root twist, log-scale, joint angles).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PointSet", "eroded_labels", "lookup_visible"]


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
        self.chain = chain
        self._P = np.empty((self.n, 3))

    def camera_points(self, G: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Camera-frame points (n, 3) for segment poses ``G`` (n_segments, 4, 4)."""
        P = np.empty((self.n, 3)) if out is None else out
        for k, a, b in self.blocks:
            np.matmul(self.rest_h[a:b], G[k, :3, :].T, out=P[a:b])
        return P


def axes_terms(chain, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Current joint axes ``w'`` (n_joints, 3) and ``w' x q'`` (n_joints, 3) from segment poses ``G``."""
    c = _AXES.get(id(chain))
    if c is None or c[0] is not chain:
        tw = chain.twists
        segs = np.array([chain._joint_segment[j] for j in range(chain.n_joints)])
        c = _AXES[id(chain)] = (chain, segs, tw[:, 3:].copy(), np.cross(tw[:, 3:], tw[:, :3]))
    _, segs, w0, q0 = c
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


def eroded_labels(labels: np.ndarray) -> np.ndarray:
    """Labels kept only where the four 4-neighbours carry the same label (else -3).

    ``lookup_visible`` on this map equals :func:`vid2gait.track._points.visible` with ``ring=1``.
    """
    H, W = labels.shape
    pad = np.full((H + 2, W + 2), -2, dtype=np.int16)
    pad[1:-1, 1:-1] = labels
    c = pad[1:-1, 1:-1]
    same = (pad[1:-1, 2:] == c) & (pad[1:-1, :-2] == c) & (pad[2:, 1:-1] == c) & (pad[:-2, 1:-1] == c)
    return np.where(same, labels, np.int16(-3)).astype(np.int16)


def lookup_visible(eroded: np.ndarray, uv: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Whether each point (uv (n, 2), pixels) lands on its own segment in the eroded label map."""
    H, W = eroded.shape
    x = np.rint(uv[:, 0])
    y = np.rint(uv[:, 1])
    inside = (x >= 0) & (x < W) & (y >= 0) & (y < H)
    xi = np.where(inside, x, 0).astype(np.intp)
    yi = np.where(inside, y, 0).astype(np.intp)
    return inside & (eroded[yi, xi] == segments)
