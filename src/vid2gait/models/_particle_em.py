"""Particle EM for :class:`vid2gait.models.ParticleLDS`: Gaussian start, E-step by SMC, M-steps.

E-step: the guided particle filter and backward simulation (:mod:`._smc`). M-step: ``C, R`` and ``A``
in closed form (least squares over the smoothed trajectories, eigenvalues of A optionally clipped);
``B`` and the sources by static ICA of the smoothed increments ``x(t+1) - A x(t)`` (or a
generalised, non-Gaussian M-step for A and B jointly); the input density re-fitted on those sources;
the initial state from the trajectories' ``x(0)``. North & Blake (2000) proposed this strategy,
which the paper (section 3.4) suggests for non-Gaussian gait models.
"""

from __future__ import annotations

import logging

import numpy as np

from ..series import AngleSeries
from ._kalman import kalman_em
from ._linear import clip_eigenvalues, spectral_radius
from ._smc import backward_simulate, particle_filter
from ._smc_density import InputDensity

__all__ = ["gaussian_start", "particle_em"]

logger = logging.getLogger(__name__)


def _sym(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + m.T)


def gaussian_start(series: AngleSeries, y0: np.ndarray, *, n_states: int | None, diagonal_R: bool,
                   max_radius: float | None, n_iter: int = 30) -> dict[str, np.ndarray]:
    """:class:`SubspaceLDS` identification, then Gaussian (Kalman) EM: ``A, Q, C, R, m0, P0``.

    The innovation form ``(A, C, K, Sigma)`` is turned into a start with separate noises,
    ``Q = K Sigma K^T + 0.05 s I`` and ``R = Sigma / 2`` (``s`` the mean innovation variance).
    """
    import scipy.linalg as sla

    from ._subspace import SubspaceLDS

    sub = SubspaceLDS(order=n_states).fit(series)  # no range bound: the class default
    A, C = sub.A_, sub.C_
    d = A.shape[0]
    sig = sub.innovation_cov_
    scale = float(np.trace(sig)) / len(sig)
    Q = sub.K_ @ sig @ sub.K_.T + 0.05 * scale * np.eye(d)
    R = 0.5 * sig + 1e-6 * scale * np.eye(len(sig))
    P0 = sla.solve_discrete_lyapunov(A, Q) if spectral_radius(A) < 1 else np.eye(d)
    g, _ = kalman_em(y0, A, Q, C, R, np.zeros(d), P0, n_iter=n_iter, diagonal_R=diagonal_R,
                     max_radius=max_radius)
    g["scale"] = np.asarray(scale)
    return g


def deconv_m_step(X: np.ndarray, A: np.ndarray, B: np.ndarray, max_r: float | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-Gaussian (generalised) M-step for A and B on smoothed trajectories X (J, T, d).

    Maximises ``sum log q(B^-1 (x(t+1) - A x(t))) - T log|det B|`` with adaptive generalised-Gaussian
    sources: the blind-deconvolution contrast of :mod:`._deconv` with an order-1 filter, started from
    the least-squares A and ICA B. Returns A, B and the unit-variance sources.
    """
    from ._deconv import ar_from_demixing, demixing_from_ar, natural_gradient_deconvolution

    zs = [x for x in X]
    res = natural_gradient_deconvolution(zs, demixing_from_ar(A, B), max_iter=200)
    A2, B2 = ar_from_demixing(res.W)
    if max_r is not None:
        A2 = clip_eigenvalues(A2, max_r)
    inc = (X[:, 1:] - X[:, :-1] @ A2.T).reshape(-1, A.shape[0])
    V = np.linalg.solve(B2, inc.T).T
    sd = V.std(axis=0)
    return A2, B2 * sd[None, :], V / sd




def particle_em(y0: np.ndarray, g: dict[str, np.ndarray], *, density: str, n_iter: int, n_particles: int,
                n_smooth: int, diagonal_R: bool, max_radius: float | None, m_step: str,
                rng: np.random.Generator) -> tuple:
    """Particle EM from the Gaussian estimate ``g`` (:func:`gaussian_start`) on centred ``y0``.

    Returns
    -------
    tuple
        ``(A, B, C, R, m0, P0, density, sources, log_likelihoods)``; ``sources`` of shape
        (n_smooth * (n_frames - 1), n_states), unit variance; one log-likelihood per iteration.
    """
    from ._ica import fit_ica

    A, C, R = g["A"], g["C"], g["R"]
    d = A.shape[0]
    scale = float(g["scale"])
    B = np.linalg.cholesky(g["Q"])
    m0, P0 = g["m0"], g["P0"]
    dens = InputDensity("laplace" if density == "laplace" else "gaussian", d)
    lls: list[float] = []
    V = np.zeros((0, d))
    for it in range(n_iter):
        res = particle_filter(y0, A, B, C, R, m0, P0, dens, n_particles=n_particles, rng=rng, store=True)
        lls.append(res.log_likelihood)
        X = backward_simulate(res, A, B, dens, n_trajectories=n_smooth, rng=rng)
        X0, X1 = X[:, :-1].reshape(-1, d), X[:, 1:].reshape(-1, d)
        Xa = X.reshape(-1, d)
        Ya = np.tile(y0, (X.shape[0], 1))
        C = np.linalg.lstsq(Xa, Ya, rcond=None)[0].T
        E = Ya - Xa @ C.T
        R = _sym(E.T @ E / len(E))
        if diagonal_R:
            R = np.diag(np.diag(R))
        R = R + 1e-8 * scale * np.eye(len(R))
        A = np.linalg.lstsq(X0, X1, rcond=None)[0].T
        if max_radius is not None:
            A = clip_eigenvalues(A, max_radius)
        inc = X1 - X0 @ A.T
        if density == "gaussian":
            B = np.linalg.cholesky(_sym(inc.T @ inc / len(inc)) + 1e-10 * np.eye(d))
            V = np.linalg.solve(B, inc.T).T
        else:
            # refine=False: the ML refinement (issue 4) moved this seeded MC path (test_particle KL)
            ica = fit_ica(inc, n_restarts=2, refine=False, rng=rng)
            B, V = ica.mixing, ica.sources
            if m_step == "deconv":
                A, B, V = deconv_m_step(X, A, B, max_radius)
        m0 = X[:, 0].mean(axis=0)
        dx = X[:, 0] - m0
        P0 = _sym(dx.T @ dx / len(dx)) + 1e-6 * np.eye(d) * max(scale, 1e-12)
        if density in ("histogram", "mixture"):
            dens = InputDensity.fit(density, V)
        logger.debug("ParticleLDS EM %d: log-lik %.2f", it, lls[-1])
    return A, B, C, R, m0, P0, dens, V, lls
