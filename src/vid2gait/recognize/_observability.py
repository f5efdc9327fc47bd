"""Principal angles between the extended observability subspaces of linear models (De Cock & De Moor).

The extended observability matrix of ``(A, C)`` is ``O = [C; C A; C A^2; ...]``, discounted by
``exp(-decay t / 2)`` per row block and cut at ``horizon`` blocks (``None``: infinite). Its range, the
space of the model's noise-free output trajectories, does not depend on the state basis
(``A -> T A T^-1``, ``C -> C T^-1`` gives ``O T^-1``) nor on the initial state (time offset).

For a finite horizon (the default) ``O`` is stacked and orthonormalised by its SVD, so every
computation is real and holds for any ``A``. For an infinite horizon the Grams are computed in
closed form in the eigenbasis of ``A``: with ``A = V diag(l) V^-1`` and ``W = C V``,
``(O_1 V_1)^H (O_2 V_2) = (W_1^H W_2) * 1 / (1 - conj(l_1) l_2^T)`` (elementwise), which needs a stable,
diagonalisable ``A``. The cosines of the principal angles are the singular values of ``Q_1^H Q_2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputShapeError
from ._views import LinearView

__all__ = ["ObservabilityBasis", "observability_basis", "cosines", "cross_blocks"]

#: Relative eigenvalue of the observability Gram below which a direction counts as unobservable (modes
#: that the joints compared do not see, e.g. after dropping unobserved joints): 1e-10 of the largest.
_RANK_RTOL = 1e-10
#: Largest discounted eigenvalue modulus accepted for an infinite horizon: closer to 1 the Gram's
#: entries exceed 1e9 times their finite-horizon size and lose every digit of the angles.
_MAX_INFINITE_RADIUS = 1.0 - 1e-9


@dataclass(frozen=True)
class ObservabilityBasis:
    """Per-model precomputation of one observability subspace.

    Finite horizon: ``Q``, a real orthonormal basis (``horizon * n_joints`` x rank). Infinite horizon:
    eigenvalues ``lam`` (discounted), ``W = C V`` and the whitening ``T`` (``O V T`` is orthonormal).
    """

    Q: np.ndarray | None
    lam: np.ndarray
    W: np.ndarray
    T: np.ndarray

    @property
    def rank(self) -> int:
        return int(self.T.shape[1] if self.Q is None else self.Q.shape[1])


def _geometric(z: np.ndarray) -> np.ndarray:
    """``sum_t z^t = 1 / (1 - z)`` elementwise."""
    return 1.0 / (1.0 - z)


def _whitening(gram: np.ndarray) -> np.ndarray:
    """``T`` with ``T^H gram T = I`` on the directions above the rank tolerance."""
    s, u = np.linalg.eigh(0.5 * (gram + gram.conj().T))
    keep = s > _RANK_RTOL * max(float(s[-1]), 1e-300)
    return u[:, keep] / np.sqrt(s[keep])


def observability_basis(view: LinearView, *, horizon: int | None = 60, decay: float = 0.0
                        ) -> ObservabilityBasis:
    """The (discounted, truncated) observability subspace of ``view``, ready for :func:`cosines`.

    Raises
    ------
    ValueError
        For an infinite horizon on a model whose discounted spectral radius is not below 1; a finite
        horizon so short that the subspace is the whole trajectory space (every model alike); a
        negative ``decay`` or non-positive ``horizon``.
    """
    if decay < 0 or not math.isfinite(decay):
        raise ValueError(f"decay must be a finite number >= 0; got {decay!r}")
    a = view.A * math.exp(-decay / 2)
    if horizon is not None:
        if int(horizon) < 1:
            raise ValueError(f"horizon must be a positive number of frames or None; got {horizon!r}")
        blocks, ca = [], view.C.astype(float)
        for _ in range(int(horizon)):
            blocks.append(ca)
            ca = ca @ a
        u, s, _ = np.linalg.svd(np.vstack(blocks), full_matrices=False)
        keep = s > math.sqrt(_RANK_RTOL) * max(float(s[0]), 1e-300) if s.size else s > 0
        if int(keep.sum()) >= u.shape[0]:
            raise ValueError(
                f"a {int(horizon)}-frame horizon on {view.C.shape[0]} joints spans {u.shape[0]} dimensions, "
                f"all of which this {view.n_states}-state model reaches: every model would have the same "
                f"subspace; use a horizon above {view.n_states // max(view.C.shape[0], 1) + 1} frames")
        empty = np.zeros((0, 0))
        return ObservabilityBasis(Q=np.ascontiguousarray(u[:, keep]), lam=empty, W=empty, T=empty)
    lam, vec = np.linalg.eig(a)
    radius = float(np.max(np.abs(lam))) if lam.size else 0.0
    if radius > _MAX_INFINITE_RADIUS:
        raise ValueError(
            f"the infinite-horizon observability subspace needs a stable model; this {view.kind} model "
            f"has spectral radius {radius:.6f} (discounted); give a finite horizon or decay > 0")
    vec = vec / np.linalg.norm(vec, axis=0, keepdims=True)
    w = view.C.astype(complex) @ vec
    gram = (w.conj().T @ w) * _geometric(np.conj(lam)[:, None] * lam[None, :])
    return ObservabilityBasis(Q=None, lam=lam, W=w, T=_whitening(gram))


def _check_pair(a: LinearView, b: LinearView) -> None:
    if a.joint_names != b.joint_names:
        raise InputShapeError(
            f"the models observe different joints ({list(a.joint_names)} and {list(b.joint_names)}); "
            "select their common joints first (vid2gait.recognize.common_joints)")
    if abs(a.fps - b.fps) > 1e-6 * max(a.fps, b.fps):
        raise ValueError(
            f"the models run at different frame rates ({a.fps:g} and {b.fps:g} fps); fit them on series "
            "resampled to one rate (AngleSeries.resample)")


def cosines(a: ObservabilityBasis, b: ObservabilityBasis) -> np.ndarray:
    """Cosines of the principal angles between two subspaces, descending, ``min(rank_a, rank_b)`` of them."""
    return np.clip(np.linalg.svd(_cross(a, [b])[0], compute_uv=False), 0.0, 1.0)


def _cross(r: ObservabilityBasis, cols: list[ObservabilityBasis]) -> list[np.ndarray]:
    """``Q_r^H Q_c`` (orthonormal coordinates) for every column basis ``c``."""
    if r.Q is not None:
        if any(c.Q is None or c.Q.shape[0] != r.Q.shape[0] for c in cols):
            raise ValueError("observability bases of different horizons cannot be compared")
        left = r.Q.T @ np.hstack([c.Q for c in cols])  # type: ignore[misc]
        offsets = np.cumsum([0] + [c.rank for c in cols])
        return [left[:, offsets[j]:offsets[j + 1]] for j in range(len(cols))]
    if any(c.Q is not None for c in cols):
        raise ValueError("observability bases of different horizons cannot be compared")
    w_all = np.hstack([c.W for c in cols])
    lam_all = np.concatenate([c.lam for c in cols])
    cross = (r.W.conj().T @ w_all) * _geometric(np.conj(r.lam)[:, None] * lam_all[None, :])
    left = r.T.conj().T @ cross
    offsets = np.cumsum([0] + [c.lam.size for c in cols])
    return [left[:, offsets[j]:offsets[j + 1]] @ cols[j].T for j in range(len(cols))]


def cross_blocks(rows: list[ObservabilityBasis], cols: list[ObservabilityBasis]) -> list[list[np.ndarray]]:
    """The matrices ``Q_r^H Q_c`` whose singular values are the cosines, for every row against every
    column basis (rows processed one at a time, columns batched)."""
    return [_cross(r, cols) for r in rows]
