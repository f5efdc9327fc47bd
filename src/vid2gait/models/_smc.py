"""Sequential Monte Carlo for an LDS with non-Gaussian input: guided filter and backward simulation.

Model (time first)::

    x(0) ~ N(m0, P0),  x(t+1) = A x(t) + B v(t),  v(t) ~ q (independent components),
    y(t) = C x(t) + w(t),  w ~ N(0, R)

Proposal. The input density is approximated by a product of 1-D Gaussian mixtures
(:attr:`InputDensity.proposal_mixture`). Each particle draws one mixture component per input from
the mixture weights; given that component the input is Gaussian, so the optimal (Kalman-like)
proposal ``v | x(t-1), y(t), component`` is exact and the weight is the predictive density of
``y(t)`` times ``q(v) / q_mix(v)``. The ratio corrects for the approximation (an auxiliary variable
construction), so the filter targets the exact model; with Gaussian input it is the optimal proposal
and the ratio is 1. Because ``v`` is drawn already conditioned on ``y(t)``, precise observations do
not collapse the weights, as they do in a bootstrap filter. Resampling is systematic, when the effective
sample size falls below half the particles.

Backward simulation (Godsill, Doucet & West 2004) draws smoothed trajectories from the stored particle
clouds; it needs a square invertible ``B`` (a non-degenerate transition density).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._smc_density import InputDensity, _mix_logpdf

__all__ = ["FilterResult", "particle_filter", "backward_simulate", "systematic_resample",
           "proposal_mixture"]

_LOG2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class FilterResult:
    """Output of a particle filter pass.

    Attributes
    ----------
    log_likelihood : float
        Unbiased-in-``exp`` estimate of ``log p(y(0..T-1))``.
    means : ndarray of shape (n_frames, n_states)
        Filtered means ``E[x(t) | y(0..t)]``.
    covs : ndarray of shape (n_frames, n_states, n_states)
        Filtered covariances.
    pred_y : ndarray of shape (n_frames, n_outputs)
        One-step predictions ``E[y(t) | y(0..t-1)]``.
    ess : ndarray of shape (n_frames,)
        Effective sample size after each update.
    n_resampled : int
        How many steps resampled.
    particles, log_weights : ndarray or None
        ``(n_frames, n_particles, n_states)`` and ``(n_frames, n_particles)`` (normalised) when stored.
    """

    log_likelihood: float
    means: np.ndarray
    covs: np.ndarray
    pred_y: np.ndarray
    ess: np.ndarray
    n_resampled: int
    particles: np.ndarray | None = None
    log_weights: np.ndarray | None = None


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices drawn by systematic resampling from normalised ``weights`` of shape (N,)."""
    n = len(weights)
    u = (rng.random() + np.arange(n)) / n
    cdf = np.cumsum(weights)
    cdf[-1] = 1.0
    return np.searchsorted(cdf, u)


def _logsumexp(a: np.ndarray) -> float:
    m = float(np.max(a))
    return m + float(np.log(np.sum(np.exp(a - m))))


class _ComponentTable:
    """Kalman quantities of the input-space proposal for each combination of mixture components.

    A combination (one component per input) is coded in mixed radix ``sum_i c_i K^i``. With at most
    ``max_table`` combinations all are computed once per filter pass; otherwise those drawn at a step
    are computed then (memory stays bounded).
    """

    def __init__(self, G: np.ndarray, R: np.ndarray, mix: tuple[np.ndarray, ...], *,
                 max_table: int = 4096) -> None:
        self.G, self.R = G, R
        self.w, self.mu, self.var = mix
        self.k = self.w.shape[1]
        self.m = self.w.shape[0]
        self.n_comb = self.k**self.m if self.m * np.log(max(self.k, 1)) < np.log(1e15) else None
        self.table = (self._compute(np.arange(self.n_comb))
                      if self.n_comb is not None and self.n_comb <= max_table else None)

    def _compute(self, codes: np.ndarray | None = None, comp: np.ndarray | None = None
                 ) -> tuple[np.ndarray, ...]:
        """(Linv (u, p, p), logdet S (u,), gain (u, m, p), posterior chol (u, m, m)) per combination.

        Combinations given by ``codes`` (u,) or directly as component indices ``comp`` (u, m).
        """
        if comp is None:
            comp = np.stack([(codes // self.k**i) % self.k for i in range(self.m)], axis=1)
        var = self.var[np.arange(self.m)[None], comp]                        # (u, m)
        GD = self.G[None] * var[:, None, :]                                  # G diag(var)
        S = GD @ self.G.T + self.R[None]
        L = np.linalg.cholesky(S)
        Linv = np.linalg.inv(L)
        logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(1)
        Sinv = np.swapaxes(Linv, 1, 2) @ Linv
        K = np.swapaxes(GD, 1, 2) @ Sinv                                     # diag(var) G^T S^-1
        P = var[:, :, None] * np.eye(self.m)[None] - K @ GD
        P = 0.5 * (P + np.swapaxes(P, 1, 2)) + 1e-12 * np.eye(self.m)[None]
        return Linv, logdet, K, np.linalg.cholesky(P)

    def get(self, comp: np.ndarray) -> tuple[np.ndarray, ...]:
        """The four arrays of :meth:`_compute`, one entry per particle (``comp`` of shape (N, m))."""
        if self.table is not None:
            codes = comp @ (self.k ** np.arange(self.m))
            return tuple(a[codes] for a in self.table)
        uniq, inv = np.unique(comp, axis=0, return_inverse=True)
        return tuple(a[inv.reshape(-1)] for a in self._compute(comp=uniq))


def proposal_mixture(density: InputDensity, *, max_table: int = 4096,
                     inflate: float = 1.2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-input Gaussian mixtures the proposal uses: weights, means, variances (n_inputs, K).

    The density's own mixture approximation while its ``K ** n_inputs`` component combinations are
    at most ``max_table``; beyond that (many inputs) one moment-matched Gaussian per input, its
    variance inflated by ``inflate`` for heavier tails. Either way the weights carry the exact
    density ratio, so only the efficiency changes, not the target.
    """
    w, mu, var = density.proposal_mixture
    n_in, k = w.shape
    if k == 1 or n_in * np.log(k) <= np.log(max_table):
        return w, mu, var
    wn = w / w.sum(axis=1, keepdims=True)
    mean = (wn * mu).sum(axis=1, keepdims=True)
    second = (wn * (var + mu**2)).sum(axis=1, keepdims=True)
    return np.ones((n_in, 1)), mean, inflate * (second - mean**2)


def particle_filter(y: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray, R: np.ndarray,
                    m0: np.ndarray, P0: np.ndarray, density: InputDensity, *, n_particles: int,
                    rng: np.random.Generator, store: bool = False, max_table: int = 4096) -> FilterResult:
    """Guided particle filter for ``y`` of shape (n_frames, n_outputs); see the module docstring.

    ``max_table`` bounds the number of mixture-component combinations (see :func:`proposal_mixture`).
    """
    n, p = y.shape
    d, m = B.shape
    N = n_particles
    G = C @ B
    mix = proposal_mixture(density, max_table=max_table)
    table = _ComponentTable(G, R, mix, max_table=max_table)
    w_mix, mu_mix = mix[0], mix[1]
    k = w_mix.shape[1]
    cum_w = np.cumsum(w_mix / w_mix.sum(axis=1, keepdims=True), axis=1)
    means = np.empty((n, d))
    covs = np.empty((n, d, d))
    pred_y = np.empty((n, p))
    ess = np.empty(n)
    parts = np.empty((n, N, d)) if store else None
    logws = np.empty((n, N)) if store else None
    n_res = 0

    # t = 0: the exact Gaussian posterior of x(0) | y(0); all weights equal
    S0 = C @ P0 @ C.T + R
    L0 = np.linalg.cholesky(S0)
    r0 = y[0] - C @ m0
    z0 = np.linalg.solve(L0, r0)
    ll = -0.5 * (z0 @ z0 + 2.0 * np.log(np.diag(L0)).sum() + p * _LOG2PI)
    K0 = np.linalg.solve(S0, C @ P0).T
    post_m = m0 + K0 @ r0
    post_P = P0 - K0 @ S0 @ K0.T
    post_P = 0.5 * (post_P + post_P.T) + 1e-12 * np.eye(d)
    X = post_m + rng.standard_normal((N, d)) @ np.linalg.cholesky(post_P).T
    logw = np.full(N, -np.log(N))
    pred_y[0] = C @ m0
    for t in range(n):
        if t > 0:
            W = np.exp(logw)
            if 1.0 / np.sum(W**2) < 0.5 * N:
                X = X[systematic_resample(W, rng)]
                logw = np.full(N, -np.log(N))
                n_res += 1
            u = rng.random((N, m))
            comp = (u[:, :, None] > cum_w[None]).sum(axis=2).clip(0, k - 1)     # (N, m)
            mu = mu_mix[np.arange(m)[None], comp]                                 # (N, m)
            AX = X @ A.T
            yhat = AX @ C.T + mu @ G.T                                            # (N, p)
            pred_y[t] = np.exp(logw) @ yhat
            r = y[t] - yhat
            eps = rng.standard_normal((N, m))
            if k == 1:  # one combination (Gaussian input): plain matrix products
                Linv, logdet, K, Pc = (a[0] for a in table.table)  # type: ignore[union-attr]
                z = r @ Linv.T
                logpy = -0.5 * ((z**2).sum(1) + logdet + p * _LOG2PI)
                v = mu + r @ K.T + eps @ Pc.T
            else:
                Linv, logdet, K, Pc = table.get(comp)
                z = np.einsum("nij,nj->ni", Linv, r)
                logpy = -0.5 * ((z**2).sum(1) + logdet + p * _LOG2PI)
                v = mu + np.einsum("nij,nj->ni", K, r) + np.einsum("nij,nj->ni", Pc, eps)
            X = AX + v @ B.T
            incr = logpy
            if density.kind != "gaussian":
                incr = incr + density.logpdf(v) - _mix_logpdf(v, *mix).sum(axis=1)
            a = logw + incr
            ll += _logsumexp(a)
            logw = a - _logsumexp(a)
        W = np.exp(logw)
        ess[t] = 1.0 / np.sum(W**2)
        means[t] = W @ X
        dx = X - means[t]
        covs[t] = (dx * W[:, None]).T @ dx
        if store:
            parts[t] = X  # type: ignore[index]
            logws[t] = logw  # type: ignore[index]
    return FilterResult(float(ll), means, covs, pred_y, ess, n_res, parts, logws)


def backward_simulate(res: FilterResult, A: np.ndarray, B: np.ndarray, density: InputDensity, *,
                      n_trajectories: int, rng: np.random.Generator) -> np.ndarray:
    """Smoothed trajectories by backward simulation, shape (n_trajectories, n_frames, n_states).

    Needs ``res`` from :func:`particle_filter` with ``store=True`` and a square invertible ``B``.
    """
    if res.particles is None or res.log_weights is None:
        raise ValueError("backward simulation needs a filter pass with store=True")
    X, LW = res.particles, res.log_weights
    n, N, d = X.shape
    Binv = np.linalg.inv(B)
    out = np.empty((n_trajectories, n, d))
    W_last = np.exp(LW[-1])
    out[:, -1] = X[-1, rng.choice(N, size=n_trajectories, p=W_last / W_last.sum())]
    for t in range(n - 2, -1, -1):
        AX = X[t] @ A.T                                                     # (N, d)
        v = (out[:, t + 1][:, None, :] - AX[None]) @ Binv.T                # (J, N, m)
        lp = density.logpdf(v.reshape(-1, v.shape[-1])).reshape(n_trajectories, N) + LW[t][None]
        lp -= lp.max(axis=1, keepdims=True)
        w = np.exp(lp)
        w /= w.sum(axis=1, keepdims=True)
        cdf = np.cumsum(w, axis=1)
        u = rng.random((n_trajectories, 1))
        j = (cdf < u).sum(axis=1).clip(0, N - 1)
        out[:, t] = X[t, j]
    return out
