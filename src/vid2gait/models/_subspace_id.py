"""Stochastic (output-only) subspace identification, numpy/scipy only.

Van Overschee & De Moor (1993, 1996), "Algorithm 3" with canonical-variate (CVA) weights: block Hankel
matrices of past and future outputs, the orthogonal projection of the future on the past computed from
their covariances, an SVD whose singular values are the canonical correlations between past and future,
Kalman-filter states from two shifted projections, then (A, C) and the noise covariances (Q, R, S) by
least squares on those states. Taking the covariances from the least-squares residuals makes them
positive semidefinite by construction (the positive-real fix-up of the book's Algorithm 3), so the
Riccati equation of the innovation form always has a solution.

References
----------
P. Van Overschee and B. De Moor, "Subspace algorithms for the stochastic identification problem",
Automatica 29(3):649-660, 1993; "Subspace Identification for Linear Systems", Kluwer, 1996, ch. 3.
D. Bauer, "Order estimation for subspace methods", Automatica 37:1561-1573, 2001.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._linear import clip_eigenvalues

__all__ = ["SSIResult", "hankel_blocks", "ssi_stochastic", "choose_order", "kalman_gain"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SSIResult:
    """Identified innovation-form model ``x(t+1) = A x(t) + K e(t)``, ``y(t) = C x(t) + e(t)``."""

    A: np.ndarray
    C: np.ndarray
    K: np.ndarray
    innovation_cov: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    S: np.ndarray
    singular_values: np.ndarray
    order: int
    raw_spectral_radius: float


def hankel_blocks(ys: list[np.ndarray], rows: int) -> np.ndarray:
    """Transposed block Hankel matrix of ``rows`` block rows, columns of every series stacked.

    Parameters
    ----------
    ys : list of ndarray of shape (n_frames_k, m)
        Centred outputs; no column straddles two series.
    rows : int

    Returns
    -------
    ndarray of shape (sum_k (n_frames_k - rows + 1), rows * m)
        Row ``c`` is ``[y(c); y(c+1); ...; y(c+rows-1)]`` of its series.
    """
    blocks = []
    for y in ys:
        if y.shape[0] < rows:
            continue
        w = np.lib.stride_tricks.sliding_window_view(y, rows, axis=0)  # (j, m, rows)
        blocks.append(w.transpose(0, 2, 1).reshape(w.shape[0], -1))
    return blocks[0] if len(blocks) == 1 else np.vstack(blocks)


def _sqrtm_factor(s: np.ndarray) -> np.ndarray:
    """Cholesky factor ``L`` (``s = L L^T``) with a small ridge when ``s`` is near singular."""
    eps = 1e-10 * max(float(np.trace(s)) / s.shape[0], 1e-300)
    try:
        return np.linalg.cholesky(s + eps * np.eye(s.shape[0]))
    except np.linalg.LinAlgError:
        return np.linalg.cholesky(s + 1e-6 * float(np.trace(s)) / s.shape[0] * np.eye(s.shape[0]))


def choose_order(
    singular_values: np.ndarray, cov_ys: np.ndarray, cov_yy: np.ndarray, n_columns: int, max_order: int,
    *, tol: float = 0.0,
) -> int:
    """State dimension by BIC on the one-step prediction error of the CVA states.

    The CVA states are uncorrelated with variances ``s_k`` (the canonical correlations), so the
    covariance of the output ``y(t)`` left unexplained by the first ``n`` states of its past is
    ``R(n) = S_yy - sum_{k<=n} c_k c_k^T / s_k`` (``c_k`` the output-state covariance). The order
    minimises ``J log det R(n) + log(J) * 2 n m`` over ``n = 1 .. max_order`` (``J`` Hankel columns,
    ``2 n m`` free parameters of (C, K) up to a change of state basis). Unlike Bauer's singular-value
    criterion, whose penalty grows with the number of outputs, this keeps the few near-deterministic
    harmonic modes of a short gait. On smooth, nearly noise-free series (mocap, synthetic gaits) BIC
    keeps adding states that fit rounding-level detail and make ``A`` unstable, so the search also stops
    at the first ``n`` whose unexplained variance ``trace R(n) / trace S_yy`` is below ``tol``.

    Parameters
    ----------
    singular_values : ndarray of shape (n_sv,)
    cov_ys : ndarray of shape (m, n_sv)
        Covariance of the output with each state.
    cov_yy : ndarray of shape (m, m)
    n_columns : int
    max_order : int
    tol : float, default 0.0
        Stop at the first order leaving less than this fraction of the output variance unexplained.
    """
    m = cov_yy.shape[0]
    best = (np.inf, 1)
    r = cov_yy.copy()
    scale = float(np.trace(cov_yy)) / m
    for n in range(1, max_order + 1):
        sk = max(float(singular_values[n - 1]), 1e-12)
        r = r - np.outer(cov_ys[:, n - 1], cov_ys[:, n - 1]) / sk
        sign, logdet = np.linalg.slogdet((r + r.T) / 2 + 1e-12 * scale * np.eye(m))
        if sign <= 0:
            break
        crit = n_columns * logdet + np.log(n_columns) * 2 * n * m
        logger.debug("order %d: BIC %.1f, unexplained %.2e", n, crit, float(np.trace(r)) / (scale * m))
        if crit < best[0]:
            best = (crit, n)
        if float(np.trace(r)) / (scale * m) < tol:
            break
    return best[1]


def _dare_doubling(a: np.ndarray, c: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray,
                   *, max_iter: int = 60) -> np.ndarray | None:
    """Stabilizing solution of the filter DARE by the structure-preserving doubling algorithm.

    The cross term is removed first (``A_s = A - S R^-1 C``, ``Q_s = Q - S R^-1 S^T``, the Schur
    complement of the PSD ``[[Q, S], [S^T, R]]``), leaving ``P = A_s P A_s^T + Q_s - A_s P C^T
    (C P C^T + R)^-1 C P A_s^T``. Doubling (Chu, Fan, Lin & Wang, 2004) converges quadratically,
    in a few dozen small matrix products rather than scipy's QZ decomposition. Returns None when it
    does not converge (the caller then uses scipy).
    """
    n = a.shape[0]
    try:
        rinv_c = np.linalg.solve(r, c)
        rinv_st = np.linalg.solve(r, s.T)
    except np.linalg.LinAlgError:
        return None
    ak = (a - s @ rinv_c).T  # the control-form DARE in A_s^T, B = C^T
    gk = c.T @ rinv_c
    hk = q - s @ rinv_st
    hk = (hk + hk.T) / 2
    eye = np.eye(n)
    for _ in range(max_iter):
        w = eye + gk @ hk
        try:
            w_a = np.linalg.solve(w, ak)  # W^-1 A
            w_g = np.linalg.solve(w, gk)  # W^-1 G
        except np.linalg.LinAlgError:
            return None
        h_new = hk + ak.T @ hk @ w_a
        gk = gk + ak @ w_g @ ak.T
        ak = ak @ w_a
        h_new = (h_new + h_new.T) / 2
        gk = (gk + gk.T) / 2
        if not np.isfinite(h_new).all():
            return None
        done = np.max(np.abs(h_new - hk)) <= 1e-13 * max(1.0, float(np.max(np.abs(h_new))))
        hk = h_new
        if done:
            return hk
    return None


def kalman_gain(a: np.ndarray, c: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state gain ``K`` and innovation covariance of the forward innovation form.

    Solves ``P = A P A^T + Q - (A P C^T + S)(C P C^T + R)^-1 (A P C^T + S)^T`` by doubling
    (:func:`_dare_doubling`), else scipy's DARE, else a fixed-point iteration;
    ``K = (A P C^T + S)(C P C^T + R)^-1``.
    """
    p = _dare_doubling(a, c, q, r, s)
    if p is None:
        logger.debug("doubling did not converge; using scipy's DARE")
        try:
            p = sla.solve_discrete_are(a.T, c.T, q, r, s=s)
            if not np.isfinite(p).all():
                raise np.linalg.LinAlgError("non-finite DARE solution")
        except (np.linalg.LinAlgError, ValueError) as exc:
            logger.debug("DARE failed (%s); iterating the Riccati recursion", exc)
            p = q.copy()
            for _ in range(2000):
                g = a @ p @ c.T + s
                lam = c @ p @ c.T + r
                p_new = a @ p @ a.T + q - g @ np.linalg.solve(lam, g.T)
                p_new = (p_new + p_new.T) / 2
                if np.max(np.abs(p_new - p)) < 1e-12 * max(1.0, float(np.max(np.abs(p)))):
                    p = p_new
                    break
                p = p_new
    lam = c @ p @ c.T + r
    lam = (lam + lam.T) / 2
    k = np.linalg.solve(lam.T, (a @ p @ c.T + s).T).T
    return k, lam


def ssi_stochastic(
    ys: list[np.ndarray], *, horizon: int, order: int | None, max_radius: float | None,
    order_tol: float = 0.0, past: int | None = None,
) -> SSIResult:
    """Identify an innovation-form model from centred outputs.

    Parameters
    ----------
    ys : list of ndarray of shape (n_frames_k, m)
        Centred outputs of one or several series.
    horizon : int
        Block rows ``f`` of the future (max order ``(f - 1) m``).
    order : int, optional
        State dimension; chosen by :func:`choose_order` when None.
    order_tol : float, default 0.0
        See :func:`choose_order`.
    max_radius : float, optional
        If given, eigenvalues of ``A`` above it are pulled onto that circle (before the noise
        covariances are computed, so they stay consistent with the returned ``A``).
    past : int, optional
        Block rows ``p`` of the past (default ``horizon``). The Kalman states ``X_p`` are the
        projections of the future on ``p`` past outputs, ``X_(p+1)`` those of the shorter future on
        ``p + 1`` past outputs (the non-steady-state filter of Algorithm 3, exact for any ``p``).
    """
    f = horizon
    p = f if past is None else int(past)
    m = ys[0].shape[1]
    ht = hankel_blocks(ys, p + f)
    j = ht.shape[0]
    cov = ht.T @ ht / j
    im = p * m  # past rows; future rows are cov[im:]
    lp = _sqrtm_factor(cov[:im, :im])
    lf = _sqrtm_factor(cov[im:, im:])
    # CVA-weighted projection: M = Lf^-1 S_fp Lp^-T; its singular values are the canonical correlations
    mm = sla.solve_triangular(lf, sla.solve_triangular(lp, cov[im:, :im].T, lower=True).T, lower=True)
    u, sv, vt = np.linalg.svd(mm)
    n_max = (f - 1) * m
    if order is None:
        # all candidate states at once: X = S^1/2 V^T Lp^-1 Y_p; covariance with the output y(p)
        t_all = (vt[:n_max].T * np.sqrt(sv[:n_max])).T @ sla.solve_triangular(lp, np.eye(im), lower=True)
        cov_ys = cov[im : im + m, :im] @ t_all.T
        n = choose_order(sv, cov_ys, cov[im : im + m, im : im + m], j, n_max, tol=order_tol)
    else:
        n = int(order)
    u1, s1, v1 = u[:, :n], sv[:n], vt[:n].T
    sq = np.sqrt(s1)
    gamma = lf @ (u1 * sq)  # observability matrix Gamma_f
    # Every matrix below is a linear map of the Hankel rows, so only their covariance is needed:
    # X_p = T1 Y_p, with T1 = S1^1/2 V1^T Lp^-1 (Kalman states);
    # X_{p+1} = T2 Y_p^+, with T2 = pinv(Gamma_{f-1}) S_(f-,p+) S_(p+,p+)^-1 (shifted states);
    # Y_{p|p}: the first future block row.
    ipm = im + m
    t1 = (v1 * sq).T @ sla.solve_triangular(lp, np.eye(im), lower=True)
    lpp = _sqrtm_factor(cov[:ipm, :ipm])
    proj = sla.cho_solve((lpp, True), cov[:ipm, ipm:]).T  # S_(f-,p+) S_(p+,p+)^-1
    g1 = gamma[:-m]
    t2 = np.linalg.solve(g1.T @ g1, g1.T @ proj)
    rows = cov.shape[0]
    tz = np.zeros((2 * n + m, rows))
    tz[:n, :im] = t1
    tz[n : 2 * n, :ipm] = t2
    tz[2 * n :, im:ipm] = np.eye(m)
    zz = tz @ cov @ tz.T  # covariance of [X_p; X_{p+1}; Y_pp]
    gram = zz[:n, :n]
    theta = np.linalg.solve(gram, zz[:n, n:]).T
    a, c = theta[:n], theta[n:]
    raw = float(np.max(np.abs(np.linalg.eigvals(a))))
    if max_radius is not None and raw > max_radius:
        a = clip_eigenvalues(a, max_radius)
        logger.info("SubspaceLDS: spectral radius %.4f pulled to %.4f", raw, max_radius)
    # residual covariances [[Q, S], [S^T, R]] of [X_{p+1}; Y_pp] - [A; C] X_p
    proj_res = np.hstack([-np.vstack([a, c]), np.eye(n + m)])
    qrs = proj_res @ zz @ proj_res.T
    qrs = (qrs + qrs.T) / 2
    q, s, r = qrs[:n, :n], qrs[:n, n:], qrs[n:, n:]
    k, lam = kalman_gain(a, c, q, r, s)
    return SSIResult(A=a, C=c, K=k, innovation_cov=lam, Q=q, R=r, S=s, singular_values=sv, order=n,
                     raw_spectral_radius=raw)
