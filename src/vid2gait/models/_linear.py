"""Linear-system helpers shared by the AR and subspace models: companion form, eigenvalues, validation."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import SequenceTooShortError
from ..series import AngleSeries
from ._base import as_series_list, check_series

__all__ = ["companion", "spectral_radius", "eigen_summary", "prepare_series", "clip_eigenvalues",
           "pca_basis"]


def companion(a: np.ndarray) -> np.ndarray:
    """Companion (stacked-state) matrix of AR coefficients.

    Parameters
    ----------
    a : ndarray of shape (dim, dim * order)
        ``[A_1, ..., A_p]``: ``y(t) = sum_i A_i y(t - i) + e(t)``.

    Returns
    -------
    ndarray of shape (dim * order, dim * order)
        ``[[A_1 ... A_p], [I 0 ...], ..., [0 ... I 0]]``; the state is ``[y(t); ...; y(t-p+1)]``.
    """
    dim, dp = a.shape
    c = np.zeros((dp, dp))
    c[:dim] = a
    c[dim:, : dp - dim] = np.eye(dp - dim)
    return c


def spectral_radius(m: np.ndarray) -> float:
    """Largest eigenvalue modulus of the square matrix ``m``."""
    return float(np.max(np.abs(np.linalg.eigvals(m)))) if m.size else 0.0


def clip_eigenvalues(a: np.ndarray, max_radius: float) -> np.ndarray:
    """``a`` with every eigenvalue of modulus above ``max_radius`` pulled radially onto that circle.

    Uses the eigendecomposition ``a = V diag(l) V^-1`` (conjugate pairs stay pairs, so the result is
    real). Suitable for a state matrix of a state-space model, whose basis is free.
    """
    lam, v = np.linalg.eig(a)
    mod = np.abs(lam)
    if mod.max() <= max_radius:
        return a
    lam = np.where(mod > max_radius, lam / np.maximum(mod, 1e-300) * max_radius, lam)
    return np.real(v @ np.diag(lam) @ np.linalg.inv(v))


def eigen_summary(m: np.ndarray, fps: float) -> list[dict[str, float]]:
    """Eigenvalues of ``m`` as dicts: real, imag, modulus, frequency in Hz (``angle * fps / 2 pi``).

    Sorted by decreasing modulus; of each conjugate pair only the one with positive imaginary part.
    """
    lam = np.linalg.eigvals(m)
    lam = lam[lam.imag >= -1e-12]
    lam = lam[np.argsort(-np.abs(lam))]
    return [
        {"real": float(x.real), "imag": float(x.imag), "modulus": float(abs(x)),
         "frequency_hz": float(abs(np.angle(x)) * fps / (2 * np.pi))}
        for x in lam
    ]


def prepare_series(
    series: AngleSeries | Sequence[AngleSeries], *, min_frames_each: int, min_total: int, who: str
) -> list[AngleSeries]:
    """Validate one series or several for fitting (NaN, constant joints, length) and return them.

    Each series needs ``min_frames_each`` frames; all together ``min_total`` frames (the message gives
    both numbers: ``"ARModel(order=4) on 8 joints needs at least 37 frames; got 15"``).
    """
    out = as_series_list(series)
    total = sum(s.n_frames for s in out)
    if total < min_total:
        raise SequenceTooShortError(
            f"{who} on {out[0].n_joints} joints needs at least {min_total} frames; got {total}"
        )
    for s in out:
        check_series(s, min_frames=min_frames_each, who=who)
    return out


def pca_basis(y0: np.ndarray, n_components: int | float | None, *, who: str) -> np.ndarray:
    """Orthonormal basis of the leading principal components of centred data ``y0`` (n, n_joints).

    ``None``: the identity (every joint). An int: that many components. A float in (0, 1): the fewest
    components that keep that fraction of the variance. Returns shape (n_joints, k).
    """
    n_j = y0.shape[1]
    if n_components is None:
        return np.eye(n_j)
    _, s, vt = np.linalg.svd(y0, full_matrices=False)
    if isinstance(n_components, float) and 0 < n_components < 1:
        frac = np.cumsum(s**2) / np.sum(s**2)
        k = int(np.searchsorted(frac, n_components) + 1)
    else:
        k = int(n_components)
        if not 1 <= k <= n_j:
            raise ValueError(f"{who} n_components must be in 1..{n_j} or a fraction in (0, 1); got {k}")
    return np.ascontiguousarray(vt[:k].T)
