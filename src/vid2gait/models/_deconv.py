"""Multichannel blind deconvolution by Amari's natural gradient, and measures of its success.

The model of :class:`vid2gait.models.DynamicICA` is a vector AR(p) driven by independent, white,
non-Gaussian input, ``z(t) = sum_{k=1..p} A_k z(t-k) + B v(t-1)``. Stacking ``T`` outputs, the map
from inputs to outputs is the block lower-triangular Toeplitz matrix of the paper's eq. 13 (blocks
``C A^(k-1) B``); its inverse is again block-Toeplitz, and for the AR model it is banded: the FIR
*demixing filter* ``W(z) = sum_{k=0..p} W_k z^-k`` with ``W_0 = B^-1`` and ``W_k = -B^-1 A_k``, so
``u(t) = sum_k W_k z(t-k)`` recovers ``v(t-1)``. The determinant of the block-triangular demixing
matrix is ``det(W_0)^T``, so the log-likelihood of the series (conditional on its first p frames) is

    L(W) = mean_t sum_i log q_i(u_i(t)) + log |det W_0|,

the contrast of blind deconvolution: its maximiser makes ``u`` independent across components and
white in time (Bell & Sejnowski 1995; Amari, Douglas, Cichocki & Yang 1997). It is maximised by
Amari's natural gradient on the manifold of FIR filters, ``dW(z) = grad L(z) W^T(1/z) W(z)``
truncated to the p + 1 taps (an ascent direction, since ``W^T(1/z) W(z)`` is positive on the unit
circle), with a backtracking step. The source densities are generalised Gaussians of unit variance,
``log q(u) = -(|u| / alpha)^beta + const``, whose shape ``beta`` is re-fitted per component by
profile likelihood: ``beta < 2`` for super-Gaussian (sparse) sources, ``beta > 2`` for sub-Gaussian
ones, so the nonlinearity adapts to both.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln

__all__ = ["DeconvResult", "natural_gradient_deconvolution", "impulse_response", "global_system",
           "amari_index_lags", "lagged_dependence", "demixing_from_ar", "ar_from_demixing"]

logger = logging.getLogger(__name__)

#: Shapes tried for each source's generalised-Gaussian density (1 = Laplace, 2 = Gaussian, large ~ uniform).
BETA_GRID = np.array([1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0])
_EPS = 0.1  # smoothing of |u| near 0: |u| ~ sqrt(u^2 + eps^2)


@dataclass(frozen=True)
class DeconvResult:
    """Output of :func:`natural_gradient_deconvolution`.

    Attributes
    ----------
    W : ndarray of shape (order + 1, dim, dim)
        Demixing filter taps ``W_0 .. W_p``.
    beta : ndarray of shape (dim,)
        Generalised-Gaussian shape of each source.
    objective : list of float
        Log-likelihood per row after each accepted step.
    n_iter : int
    converged : bool
    """

    W: np.ndarray
    beta: np.ndarray
    objective: list[float]
    n_iter: int
    converged: bool


def demixing_from_ar(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Demixing taps from ``A = [A_1 .. A_p]`` (dim, dim p) and ``B`` (dim, dim): (p + 1, dim, dim)."""
    dim = B.shape[0]
    p = A.shape[1] // dim
    Winv = np.linalg.inv(B)
    taps = [Winv] + [-Winv @ A[:, k * dim:(k + 1) * dim] for k in range(p)]
    return np.stack(taps)


def ar_from_demixing(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`demixing_from_ar`: ``(A (dim, dim p), B (dim, dim))``."""
    B = np.linalg.inv(W[0])
    A = np.hstack([-B @ W[k] for k in range(1, W.shape[0])]) if W.shape[0] > 1 else np.zeros((len(B), 0))
    return A, B


def _lag_matrix(zs: list[np.ndarray], p: int) -> np.ndarray:
    """Rows ``[z(t), z(t-1), ..., z(t-p)]`` for t = p .. n-1 of every series, stacked."""
    rows = []
    for z in zs:
        n = z.shape[0]
        rows.append(np.hstack([z[p - k:n - k] for k in range(p + 1)]))
    return np.vstack(rows)


def _gg_alpha(beta: np.ndarray) -> np.ndarray:
    """Scale giving unit variance: ``alpha = sqrt(Gamma(1/b) / Gamma(3/b))``."""
    return np.exp(0.5 * (gammaln(1.0 / beta) - gammaln(3.0 / beta)))


def _gg_logpdf_and_score(u: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Log-density (summed over rows, per component) and score ``phi = -d log q / du``."""
    alpha = _gg_alpha(beta)
    s = np.sqrt(u * u + _EPS**2)
    r = s / alpha
    rb = r**beta
    const = np.log(beta) - np.log(2.0 * alpha) - gammaln(1.0 / beta)
    logq = const - rb
    phi = beta * rb / s * (u / s)
    return logq, phi


def fit_beta(u: np.ndarray) -> np.ndarray:
    """Shape of each column's generalised Gaussian by profile likelihood over :data:`BETA_GRID`."""
    a = np.abs(u)[:, :, None] + 1e-12
    b = BETA_GRID[None, None, :]
    n = u.shape[0]
    # ML scale for each beta: alpha^beta = beta/n sum |u|^beta; profile log-likelihood per sample
    m = np.mean(a**b, axis=0)                                   # (dim, n_beta)
    alpha = (BETA_GRID[None] * m) ** (1.0 / BETA_GRID[None])
    ll = np.log(BETA_GRID[None]) - np.log(2 * alpha) - gammaln(1.0 / BETA_GRID[None]) - 1.0 / BETA_GRID[None]
    del n
    return BETA_GRID[np.argmax(ll, axis=1)]


def _natural_direction(G: np.ndarray, W: np.ndarray) -> np.ndarray:
    """The natural gradient ``D_j = sum_{a,b} G_a W_b^T W_{j-a+b}``, truncated to ``j = 0..p``, of the
    Euclidean gradient taps ``G`` at the filter taps ``W`` (both (p + 1, dim, dim))."""
    p1 = W.shape[0]
    D = np.zeros_like(W)
    for a in range(p1):
        for b in range(p1):
            GW = G[a] @ W[b].T
            for j in range(p1):
                c = j - a + b
                if 0 <= c < p1:
                    D[j] += GW @ W[c]
    return D


def natural_gradient_deconvolution(zs: list[np.ndarray], W0: np.ndarray, *, max_iter: int = 300,
                                   lr: float = 0.2, tol: float = 1e-7, beta_every: int = 10
                                   ) -> DeconvResult:
    """Maximise the blind-deconvolution likelihood over the FIR demixing filter (module docstring).

    Parameters
    ----------
    zs : list of ndarray of shape (n_frames_i, dim)
        Centred series (no lagged products across their boundaries).
    W0 : ndarray of shape (order + 1, dim, dim)
        Starting filter, e.g. :func:`demixing_from_ar` of the two-stage estimate.
    max_iter : int
        Natural-gradient steps.
    lr : float
        Initial step; halved on a step that lowers the likelihood, grown by 1.2 after an accepted one.
    tol : float
        Stop when an accepted step gains less than ``tol`` in log-likelihood per row.
    beta_every : int
        Re-fit the source shapes every this many steps.
    """
    W = np.array(W0, dtype=float)
    p1, dim, _ = W.shape
    Z = _lag_matrix(zs, p1 - 1)                              # (rows, dim (p+1))
    n = Z.shape[0]

    def flat(w: np.ndarray) -> np.ndarray:
        return np.concatenate(list(w), axis=1)               # (dim, dim (p+1))

    def objective(w: np.ndarray, beta: np.ndarray) -> tuple[float, np.ndarray]:
        u = Z @ flat(w).T
        logq, phi = _gg_logpdf_and_score(u, beta)
        sign, logdet = np.linalg.slogdet(w[0])
        if sign == 0:
            return -np.inf, phi
        return float(logq.sum() / n + logdet), phi

    beta = fit_beta(Z @ flat(W).T)
    obj, phi = objective(W, beta)
    history = [obj]
    step = float(lr)
    converged = False
    it = 0
    for it in range(1, int(max_iter) + 1):
        # Euclidean gradient: G_k = delta_k0 W_0^-T - mean phi(u) z(t-k)^T
        Gf = -(phi.T @ Z) / n
        G = Gf.reshape(dim, p1, dim).transpose(1, 0, 2).copy()
        G[0] += np.linalg.inv(W[0]).T
        D = _natural_direction(G, W)
        gain = None
        for _ in range(30):
            Wn = W + step * D
            obj_n, phi_n = objective(Wn, beta)
            if np.isfinite(obj_n) and obj_n >= obj:
                gain = obj_n - obj
                W, obj, phi = Wn, obj_n, phi_n
                step *= 1.2
                break
            step *= 0.5
        if gain is None:
            converged = True
            break
        history.append(obj)
        if it % beta_every == 0:
            new_beta = fit_beta(Z @ flat(W).T)
            if not np.array_equal(new_beta, beta):
                beta = new_beta
                obj, phi = objective(W, beta)
                continue
        if gain < tol:
            converged = True
            break
    logger.debug("natural-gradient deconvolution: %d steps, log-lik/row %.4f, beta %s", it, obj, beta)
    return DeconvResult(W, beta, history, it, converged)


# ---------------------------------------------------------------------- measures
def impulse_response(A: np.ndarray, B: np.ndarray, n_lags: int) -> np.ndarray:
    """Markov parameters of the AR mixing ``H(z) = (I - sum A_k z^-k)^-1 B``: (n_lags, dim, dim).

    ``H_j`` is the ``C A^j B`` block of eq. 13 for the AR model in companion form.
    """
    dim = B.shape[0]
    p = A.shape[1] // dim
    H = np.zeros((n_lags, dim, dim))
    for j in range(n_lags):
        H[j] = B if j == 0 else 0.0
        for k in range(1, min(p, j) + 1):
            H[j] += A[:, (k - 1) * dim:k * dim] @ H[j - k]
    return H


def global_system(W: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Taps of ``G(z) = W(z) H(z)``, truncated to ``len(H)`` lags: (n_lags, dim, dim)."""
    L = H.shape[0]
    G = np.zeros_like(H)
    for j in range(L):
        for k in range(min(W.shape[0], j + 1)):
            G[j] += W[k] @ H[j - k]
    return G


def amari_index_lags(G: np.ndarray) -> float:
    """Multichannel Amari index of a global system ``G`` (n_lags, n, n) (Amari et al. 1997).

    Zero exactly when ``G(z)`` is a scaled permutation at a single lag. Normalised as the static index
    (divided by ``2 n (n - 1)``), so for one lag it is the usual index in [0, 1]; energy that leaks
    to other lags adds to it.
    """
    a = np.abs(G)                                      # (L, n, n)
    n = a.shape[1]
    rows = a.transpose(1, 0, 2).reshape(n, -1)         # row i: all (lag, j)
    cols = a.transpose(2, 0, 1).reshape(n, -1)         # column j: all (lag, i)
    e = np.sum(rows.sum(1) / rows.max(1) - 1) + np.sum(cols.sum(1) / cols.max(1) - 1)
    return float(e / (2 * n * max(n - 1, 1)))


def lagged_dependence(u: np.ndarray, n_lags: int) -> float:
    """Mean absolute correlation of ``u(t)`` with ``u(t-k)`` and of ``u^2(t)`` with ``u^2(t-k)``.

    Over all pairs of components and lags ``k = 0 .. n_lags`` except a component with itself at lag 0:
    zero (up to sampling noise, about ``0.8 / sqrt(n_frames)``) for independent, white sources.
    Captures cross-dependence and temporal colour, in the signals and in their energies.
    """
    out = []
    for x in (u, u * u):
        x = (x - x.mean(0)) / (x.std(0) + 1e-12)
        n, d = x.shape
        for k in range(n_lags + 1):
            c = x[k:].T @ x[:n - k] / (n - k)
            if k == 0:
                c = c[~np.eye(d, dtype=bool)]
            out.append(np.abs(c).ravel())
    return float(np.mean(np.concatenate(out)))
