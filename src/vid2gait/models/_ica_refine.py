"""Maximum-likelihood refinement of an ICA solution with adaptive generalized-Gaussian sources.

Each source is modelled by a generalized Gaussian ``p(y) ∝ exp(-(a(y) / alpha)^beta)`` with a per-source
shape ``beta`` (1: Laplace, 2: Gaussian, large: close to uniform) and scale ``alpha``, both fitted by
maximum likelihood (``beta`` on a grid, ``alpha`` in closed form); ``a(y) = sqrt(y^2 + eps^2)`` smooths
the cusp at 0. The unmixing matrix then takes relative quasi-Newton steps on the negative
log-likelihood (the block-diagonal Hessian approximation of Picard, Ablin et al. 2018) with a
backtracking line search, refitting the shapes at every step. Every accepted step lowers the profile
negative log-likelihood, so the result is never worse in likelihood than the start.
"""

from __future__ import annotations

import numpy as np
from scipy.special import gammaln

__all__ = ["ml_refine", "ml_loss"]

# candidate shapes: from heavier than Laplace to nearly uniform
_BETAS = np.geomspace(0.7, 40.0, 48)
_EPS = 1e-2  # smoothing of |y| at 0, in units of the source's standard deviation
_REG = 1e-2  # smallest eigenvalue of each 2 x 2 Hessian block


def _fit_shapes(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-column ML (beta, alpha^beta) of the smoothed generalized Gaussian and its mean log-density.

    y : (n_samples, n_components). Returns beta (m,), scale = alpha^beta (m,), loglik (m,).
    """
    a = np.sqrt(y**2 + _EPS**2)  # (n, m)
    la = np.log(a)
    mom = np.exp(_BETAS[:, None, None] * la[None]).mean(axis=1)  # (k, m): E[a^beta]
    b = _BETAS[:, None]
    log_scale = np.log(b * mom)  # alpha^beta = beta E[a^beta] (ML scale)
    # mean log-density at the ML scale: log beta - log 2 - log alpha - lgamma(1/beta) - 1/beta
    ll = np.log(b) - np.log(2.0) - log_scale / b - gammaln(1.0 / b) - 1.0 / b
    k = np.argmax(ll, axis=0)
    cols = np.arange(y.shape[1])
    return _BETAS[k], np.exp(log_scale[k, cols]), ll[k, cols]


def _loss_fixed(w: np.ndarray, x0: np.ndarray, beta: np.ndarray, scale: np.ndarray) -> float:
    """Negative mean log-likelihood of ``x0`` under unmixing ``w`` and fixed source densities."""
    y = x0 @ w.T
    a = np.sqrt(y**2 + _EPS**2)
    ll = np.log(beta) - np.log(2.0) - np.log(scale) / beta - gammaln(1.0 / beta)
    sign, logdet = np.linalg.slogdet(w)
    if sign == 0 or not np.isfinite(logdet):
        return np.inf
    out = float(-logdet - ll.sum() + (a**beta / scale).mean(axis=0).sum())
    return out if np.isfinite(out) else np.inf


def ml_loss(w: np.ndarray, x0: np.ndarray) -> float:
    """Profile negative mean log-likelihood of centred ``x0`` (n, m) under unmixing ``w`` (m, m).

    The source shapes and scales are those that maximise the likelihood at ``w``.
    """
    sign, logdet = np.linalg.slogdet(w)
    if sign == 0 or not np.isfinite(logdet):
        return np.inf
    _, _, ll = _fit_shapes(x0 @ w.T)
    out = float(-logdet - ll.sum())
    return out if np.isfinite(out) else np.inf


def ml_refine(
    w: np.ndarray, x0: np.ndarray, *, max_iter: int = 20, tol: float = 1e-6,
) -> tuple[np.ndarray, float, float, np.ndarray]:
    """Quasi-Newton ML refinement of the unmixing ``w`` on centred samples ``x0``.

    Parameters
    ----------
    w : ndarray of shape (n_components, n_features)
        Starting unmixing matrix (square: ``n_components == n_features``).
    x0 : ndarray of shape (n_samples, n_features)
        Centred samples.
    max_iter : int, default 20
        Newton steps at most.
    tol : float, default 1e-6
        Stop when the largest entry of the relative gradient is below ``tol``.

    Returns
    -------
    w : ndarray of shape (n_components, n_features)
        Refined unmixing (``w`` itself when no step lowered the loss).
    loss_start, loss_end : float
        Profile negative mean log-likelihood before and after.
    beta : ndarray of shape (n_components,)
        Fitted shapes of the refined sources.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _refine(np.array(w, dtype=float), x0, max_iter, tol)


def _refine(w: np.ndarray, x0: np.ndarray, max_iter: int, tol: float
            ) -> tuple[np.ndarray, float, float, np.ndarray]:
    m = w.shape[0]
    eye = np.eye(m)
    loss_start = ml_loss(w, x0)
    loss = loss_start
    beta = _fit_shapes(x0 @ w.T)[0]
    for _ in range(max_iter):
        y = x0 @ w.T
        beta, scale, _ = _fit_shapes(y)
        a2 = y**2 + _EPS**2
        c = beta / scale
        psi = c * a2 ** (beta / 2 - 1) * y  # score -d log p / dy
        dpsi = c * (a2 ** (beta / 2 - 1) + (beta - 2) * a2 ** (beta / 2 - 2) * y**2)
        n = y.shape[0]
        g = psi.T @ y / n - eye  # relative gradient
        if np.max(np.abs(g)) < tol:
            break
        y2 = (y**2).mean(axis=0)
        h = dpsi.mean(axis=0)[:, None] * y2[None, :]  # h_ij = E[psi_i'] E[y_j^2]
        np.fill_diagonal(h, (dpsi * y**2).mean(axis=0) + 1.0)
        # regularise every 2 x 2 block [[h_ij, 1], [1, h_ji]] to eigenvalues >= _REG
        ht = h.T
        lam = 0.5 * (h + ht - np.sqrt((h - ht) ** 2 + 4.0))
        shift = np.where(lam < _REG, _REG - lam, 0.0)
        np.fill_diagonal(shift, 0.0)
        h = h + shift
        ht = h.T
        det = h * ht - 1.0
        np.fill_diagonal(det, 1.0)
        d = -(ht * g - g.T) / det
        np.fill_diagonal(d, -np.diag(g) / np.diag(h))
        f0 = _loss_fixed(w, x0, beta, scale)
        step, accepted = 1.0, False
        for _ls in range(12):
            w_new = (eye + step * d) @ w
            if np.isfinite(w_new).all() and _loss_fixed(w_new, x0, beta, scale) < f0:
                accepted = True
                break
            step *= 0.5
        if not accepted or not np.isfinite(d).all():
            break
        new_loss = ml_loss(w_new, x0)
        if not new_loss < loss:  # refitting the shapes can only help; guard against round-off
            break
        w, loss = w_new, new_loss
    return w, loss_start, loss, beta
