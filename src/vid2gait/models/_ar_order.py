"""Least squares (eq. 15) and order selection for the AR gait model."""

from __future__ import annotations

import logging

import numpy as np

from ._linear import companion, spectral_radius

__all__ = ["lagged", "ar_least_squares", "bic_order", "holdout_order"]

logger = logging.getLogger(__name__)


def lagged(z: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Regressors ``[z(t-1), ..., z(t-p)]`` (n - p, dim p) and targets ``z(t)`` (n - p, dim), t = p .. n-1."""
    n = z.shape[0]
    phi = np.hstack([z[p - i : n - i] for i in range(1, p + 1)])
    return phi, z[p:]


def ar_least_squares(zs: list[np.ndarray], p: int, *, ridge: float = 0.0) -> np.ndarray:
    """``[A_1 ... A_p]`` (dim, dim p) by least squares over every series (eq. 15 of the paper).

    ``A = (sum y(t+1) x(t)^T)(sum x(t) x(t)^T + lambda I)^-1`` with the stacked state ``x`` and
    ``lambda = ridge * trace(G) / dim(G)``; solved without forming the inverse.
    """
    dim = zs[0].shape[1]
    g = np.zeros((dim * p, dim * p))
    h = np.zeros((dim, dim * p))
    for z in zs:
        phi, tgt = lagged(z, p)
        g += phi.T @ phi
        h += tgt.T @ phi
    if ridge:
        g = g + ridge * np.trace(g) / g.shape[0] * np.eye(g.shape[0])
    return np.ascontiguousarray(np.linalg.lstsq(g, h.T, rcond=None)[0].T)


def bic_order(zs: list[np.ndarray], *, max_order: int, ridge: float = 0.0) -> int:
    """Order minimising ``N log det(Sigma_p) + log(N) dim^2 p`` over the orders with at least 3
    regression rows per coefficient of an equation (order 1 always qualifies)."""
    dim = zs[0].shape[1]
    best = (np.inf, 1)
    for p in range(1, max_order + 1):
        rows = sum(max(z.shape[0] - p, 0) for z in zs)
        if p > 1 and rows < 3 * dim * p:
            break
        a = ar_least_squares(zs, p, ridge=ridge)
        e = np.vstack([tgt - phi @ a.T for phi, tgt in (lagged(z, p) for z in zs)])
        sign, logdet = np.linalg.slogdet(e.T @ e / rows)
        bic = rows * logdet + np.log(rows) * dim * dim * p
        logger.debug("ARModel order %d: BIC %.1f", p, bic)
        if sign > 0 and bic < best[0]:
            best = (bic, p)
    return best[1]


def holdout_order(
    zs: list[np.ndarray],
    *,
    max_order: int,
    ridge: float = 0.0,
    max_radius: float | None = None,
    ks: tuple[int, ...] = (1, 5, 15),
) -> int:
    """Order with the smallest mean RMS k-step prediction error (k in ``ks``) on held-out tails.

    Each order is fitted on the first 75 % of every series (stabilised as in ``ARModel`` when
    ``max_radius`` is given); the last 25 % is predicted from the true frames k steps earlier. Orders
    are tried while the heads have more regression rows than coefficients per equation.
    """
    dim = zs[0].shape[1]
    cuts = [int(round(0.75 * z.shape[0])) for z in zs]
    heads = [z[:c] for z, c in zip(zs, cuts)]
    best = (np.inf, 1)
    for p in range(1, max_order + 1):
        rows = sum(max(h.shape[0] - p, 0) for h in heads)
        if p > 1 and (rows < dim * p + 1 or min(h.shape[0] for h in heads) < p + 2):
            break
        a = ar_least_squares(heads, p, ridge=ridge)
        if max_radius is not None:
            rad = spectral_radius(companion(a))
            if rad > max_radius:
                c = max_radius / rad
                for i in range(p):
                    a[:, i * dim : (i + 1) * dim] *= c ** (i + 1)
        comp = companion(a)
        errs = []
        for k in ks:
            ck = np.linalg.matrix_power(comp, k)[:dim]
            sq, cnt = 0.0, 0
            for z, c in zip(zs, cuts):
                n = z.shape[0]
                first = max(c, p - 1 + k)  # tail frames t, predicted from the state at t - k
                if first >= n:
                    continue
                states = np.hstack([z[first - k - i : n - k - i] for i in range(p)])
                d = z[first:] - states @ ck.T
                sq += float(np.sum(d * d))
                cnt += d.size
            if cnt:
                errs.append(np.sqrt(sq / cnt))
        score = float(np.mean(errs)) if errs else np.inf
        logger.debug("ARModel order %d: held-out prediction RMS %.4g", p, score)
        if score < best[0]:
            best = (score, p)
    return best[1]
