"""Exact Kalman filter, RTS smoother and Gaussian (Shumway-Stoffer) EM for a linear-Gaussian LDS.

The reference against which :class:`vid2gait.models.ParticleLDS` is checked, and the Gaussian
baseline of its parameter recovery. Private: arrays in, arrays out, inputs assumed valid.

Model (time is the first axis)::

    x(0) ~ N(m0, P0),  x(t+1) = A x(t) + B v(t),  v(t) ~ N(0, I),  y(t) = C x(t) + w(t),  w ~ N(0, R)

so the state noise covariance is ``Q = B B^T``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["KalmanResult", "kalman_filter", "rts_smoother", "kalman_em"]

_LOG2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class KalmanResult:
    """Output of :func:`kalman_filter`.

    Attributes
    ----------
    log_likelihood : float
        ``log p(y(0), ..., y(T-1))``.
    means, covs : ndarray of shape (n_frames, n_states) and (n_frames, n_states, n_states)
        Filtered moments of ``x(t) | y(0..t)``.
    pred_means, pred_covs : same shapes
        Predicted moments of ``x(t) | y(0..t-1)`` (``pred_means[0] = m0``).
    """

    log_likelihood: float
    means: np.ndarray
    covs: np.ndarray
    pred_means: np.ndarray
    pred_covs: np.ndarray


def _sym(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def kalman_filter(y: np.ndarray, A: np.ndarray, Q: np.ndarray, C: np.ndarray, R: np.ndarray,
                  m0: np.ndarray, P0: np.ndarray) -> KalmanResult:
    """Exact filter for ``y`` of shape (n_frames, n_outputs); see the module docstring for the model."""
    n, d = y.shape[0], A.shape[0]
    means = np.empty((n, d))
    covs = np.empty((n, d, d))
    pmeans = np.empty((n, d))
    pcovs = np.empty((n, d, d))
    m, P = np.asarray(m0, float), np.asarray(P0, float)
    ll = 0.0
    for t in range(n):
        pmeans[t], pcovs[t] = m, P
        S = _sym(C @ P @ C.T + R)
        L = np.linalg.cholesky(S)
        r = y[t] - C @ m
        z = np.linalg.solve(L, r)
        ll -= 0.5 * (z @ z + 2.0 * np.log(np.diag(L)).sum() + len(r) * _LOG2PI)
        K = np.linalg.solve(S, C @ P).T  # P C^T S^-1
        m = m + K @ r
        P = _sym(P - K @ S @ K.T)
        means[t], covs[t] = m, P
        m = A @ m
        P = _sym(A @ P @ A.T + Q)
    return KalmanResult(float(ll), means, covs, pmeans, pcovs)


def rts_smoother(res: KalmanResult, A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rauch-Tung-Striebel smoother.

    Returns
    -------
    ms : ndarray of shape (n_frames, n_states)
        Smoothed means.
    Ps : ndarray of shape (n_frames, n_states, n_states)
        Smoothed covariances.
    Pcross : ndarray of shape (n_frames - 1, n_states, n_states)
        ``Cov(x(t+1), x(t) | all y)``.
    """
    n = res.means.shape[0]
    ms = res.means.copy()
    Ps = res.covs.copy()
    Pc = np.empty((max(n - 1, 0),) + A.shape)
    for t in range(n - 2, -1, -1):
        Pp = res.pred_covs[t + 1]
        J = np.linalg.solve(Pp, A @ res.covs[t]).T  # P_t A^T Pp^-1
        ms[t] = res.means[t] + J @ (ms[t + 1] - res.pred_means[t + 1])
        Ps[t] = _sym(res.covs[t] + J @ (Ps[t + 1] - Pp) @ J.T)
        Pc[t] = Ps[t + 1] @ J.T
    return ms, Ps, Pc


def kalman_em(y: np.ndarray, A: np.ndarray, Q: np.ndarray, C: np.ndarray, R: np.ndarray,
              m0: np.ndarray, P0: np.ndarray, *, n_iter: int = 50, tol: float = 1e-6,
              min_var: float = 1e-8, diagonal_R: bool = False, max_radius: float | None = None
              ) -> tuple[dict[str, np.ndarray], list[float]]:
    """Maximum-likelihood A, Q, C, R, m0, P0 by EM (Shumway & Stoffer 1982) from a starting point.

    Returns the parameters (a dict with keys ``A, Q, C, R, m0, P0``) and the log-likelihood before each
    M-step. Stops when the log-likelihood gains less than ``tol`` per frame. ``diagonal_R`` keeps the
    output noise independent per output (the exact M-step of that constrained model); ``max_radius``
    pulls eigenvalues of A above it onto that circle after each M-step (then Q is re-estimated).
    """
    from ._linear import clip_eigenvalues

    n, p = y.shape
    lls: list[float] = []
    for _ in range(n_iter):
        res = kalman_filter(y, A, Q, C, R, m0, P0)
        lls.append(res.log_likelihood)
        if len(lls) > 1 and lls[-1] - lls[-2] < tol * n:
            break
        ms, Ps, Pc = rts_smoother(res, A)
        Exx = Ps + ms[:, :, None] * ms[:, None, :]                     # E[x_t x_t^T]
        Ex1x = Pc + ms[1:, :, None] * ms[:-1, None, :]                 # E[x_{t+1} x_t^T]
        S00 = Exx[:-1].sum(0)
        S11 = Exx[1:].sum(0)
        S10 = Ex1x.sum(0)
        A = np.linalg.solve(S00.T, S10.T).T
        if max_radius is not None:
            A = clip_eigenvalues(A, max_radius)
        Q = _sym((S11 - A @ S10.T - S10 @ A.T + A @ S00 @ A.T) / (n - 1))
        Q = Q + min_var * np.eye(len(Q))
        Syx = y.T @ ms
        Sxx = Exx.sum(0)
        C = np.linalg.solve(Sxx.T, Syx.T).T
        R = _sym((y.T @ y - C @ Syx.T) / n)
        if diagonal_R:
            R = np.diag(np.diag(R))
        R = R + min_var * np.eye(p)
        m0 = ms[0]
        P0 = _sym(Ps[0]) + min_var * np.eye(len(m0))
    return {"A": A, "Q": Q, "C": C, "R": R, "m0": m0, "P0": P0}, lls
