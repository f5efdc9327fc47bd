"""Exact maximum likelihood of ``y(t) = A phi(t) + B v(t)`` with independent non-Gaussian sources (torch).

Without output noise the log-likelihood of the targets given the regressors is
``sum_t sum_i log p_i((W (y(t) - A phi(t)))_i) + T log|det W|`` with ``W = B^-1`` (the paper's
problem, whose two-stage answer is least squares then ICA of the residuals). Each ``p_i`` is a
zero-mean Gaussian mixture (its location belongs to ``A``); the sources are scaled to unit variance
after the fit. ``A``, ``W`` and the mixtures are fitted jointly by L-BFGS
(``torch.optim.LBFGS`` with a strong-Wolfe line search) on a batch of independent problems at once
(leading batch dimension; rows padded and masked), in float64 and with no random draws, so the same
start gives the same answer bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["MLProblem", "MLResult", "fit_ml_batch", "SIGMA_PRIOR", "MEAN_PRIOR", "DENSITY_ITERS",
           "DENSITY_STARTS", "SCALE_START", "TORCH_THREADS"]

#: Weak priors on each mixture component, relative to the sources' standard deviation s (totals, not
#: per row): variance inverse-gamma, -log p = SIGMA_PRIOR^2 s^2 / (2 sigma^2) + log sigma^2 (a component
#: shrinking onto one sample makes the likelihood unbounded; one with no samples shrinks to the mode
#: sigma = SIGMA_PRIOR s / sqrt(2) instead of drifting wide), and mean normal with sd MEAN_PRIOR s.
#: Without them, unused components drifted to scale 50 and mean -367 at weight 0.2 % and syntheses drew
#: from them (bench_ar_ml.py part c, real takes: 100-250 degrees out of range). SIGMA_PRIOR 0.3 puts
#: the mode at 0.21 s, about a kernel bandwidth of 500-2,000 rows (Silverman: 0.9 n^-1/5 = 0.26-0.20):
#: at 0.1 (mode 0.07 s) components fitted the sample's clusters and tilted W towards them (known
#: systems, 500 frames, 24 draws: Amari index 0.0335 against ar-ica's 0.0285; docs/ar_ml.md). The
#: registry's gait ``ar-ml`` keeps 0.1 and the quantile start alone (``GAIT_ML``, models/_registry.py).
SIGMA_PRIOR = 0.3
MEAN_PRIOR = 3.0

#: Iterations of the densities-only stage (A and W held at the two-stage start): the mixtures start
#: from quantiles of the ICA sources and must fit them before A and W may move.
DENSITY_ITERS = 50

#: Starts of the densities-only stage, per source the one of higher held-out likelihood kept:
#: ``quantiles`` (means spread over the sources' quantiles) fits uniform and bimodal sources; from it
#: alone a Laplace source ended as a location mixture with a rounded peak, and its unmixing row was
#: the worst (known systems, 500 frames: row error 0.155 against ICA's 0.108); ``scales`` (zero
#: means) reaches the peaked shape.
DENSITY_STARTS = ("quantiles", "scales")
#: The scale start's smallest and largest component scale, times the source's sd.
SCALE_START = (0.25, 2.0)

#: Torch threads during a fit: one thread gives the same float reductions on every machine (bit-for-bit
#: reproducible fits) and, for these small batched problems, is 50 times faster than two threads on a
#: loaded 2-core machine (4.7 against 234 ms per loss + gradient at 500 rows x 4 sources).
TORCH_THREADS = 1

_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


@contextmanager
def _torch_threads(n: int) -> Iterator[None]:
    """Run with ``n`` torch intra-op threads, restoring the caller's setting afterwards."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


@dataclass(frozen=True)
class MLProblem:
    """One regression ``y = A phi + B v``: ``phi`` (n, dp), ``y`` (n, d), the start ``a0`` (d, dp) and
    ``w0`` (d, d) (the two-stage estimate: least squares, unmixing of the ICA of its residuals), and
    the ridge ``lam`` of that least squares (absolute: added to ``phi^T phi``). The likelihood is
    penalised by ``lam ||W A||^2 / 2``, the penalty whose Gaussian maximum is that ridge estimate, so
    the ML estimate differs from the start by the densities only, not by dropping the ridge."""

    phi: np.ndarray
    y: np.ndarray
    a0: np.ndarray
    w0: np.ndarray
    lam: float = 0.0


@dataclass(frozen=True)
class MLResult:
    """Fitted ``a`` (d, dp), ``w`` (d, d) and per-source mixtures ``weights``, ``means``, ``scales``
    (d, K) (zero mean, unit variance); ``loglik0`` / ``loglik`` are the mean per-row log-likelihoods
    (nats) at the start (with the densities fitted) and at the end; ``improved`` says which was kept
    (the end when it lowered the penalised objective: likelihood, variance prior and ridge)."""

    a: np.ndarray
    w: np.ndarray
    weights: np.ndarray
    means: np.ndarray
    scales: np.ndarray
    loglik0: float
    loglik: float
    improved: bool


def _mixture(logit, mu, log_sd):  # type: ignore[no-untyped-def]
    """Weights, means, scales of zero-mean mixtures from free parameters (..., K).

    The scale is left free (it trades with ``W``'s row scale at no cost in likelihood); holding the
    mixture at unit variance instead let the fit add a ghost component (weight 0.3 %, scale 17) that
    supplies the variance while the other components spike on the sources, and syntheses drew from
    it (bench_ar_ml.py part c: real takes 400-1100 degrees out of range)."""
    import torch

    pi = torch.softmax(logit, dim=-1)
    return pi, mu - (pi * mu).sum(-1, keepdim=True), torch.exp(log_sd)


def _nll(params, phi, y, mask, counts, lam, linv, sp):  # type: ignore[no-untyped-def]
    """Sum over the batch of each problem's negative log-likelihood per row (plus the prior and the
    ridge penalty ``lam ||W A||^2 / 2``, ``W A = W~ A~ L^-1`` in the free coordinates); ``sp``: the
    variance prior's scale (``SIGMA_PRIOR``)."""
    import torch

    a, w, logit, mu, log_sd = params
    e = y - phi @ a.transpose(1, 2)  # (b, n, d)
    s = e @ w.transpose(1, 2)
    pi, m, sd = _mixture(logit, mu, log_sd)  # (b, d, K)
    z = (s[..., None] - m[:, None]) / sd[:, None]  # (b, n, d, K)
    comp = torch.log(pi)[:, None] - torch.log(sd)[:, None] - _HALF_LOG_2PI - 0.5 * z * z
    ll = (torch.logsumexp(comp, dim=-1).sum(-1) * mask).sum(-1)  # (b,)
    ll = ll + counts * torch.linalg.slogdet(w)[1]
    s_sd = torch.sqrt((s * s * mask[..., None]).sum(1) / counts[:, None])  # (b, d): the sources' sd
    rel_sd, rel_mu = sd / s_sd[..., None], m / s_sd[..., None]
    prior = (0.5 * sp**2 / rel_sd**2 + 2 * torch.log(rel_sd)
             + 0.5 * (rel_mu / MEAN_PRIOR) ** 2).sum((-1, -2))
    ridge = 0.5 * lam * ((w @ a @ linv) ** 2).sum((-1, -2))
    per_problem = (prior + ridge - ll) / counts
    return per_problem.sum(), ll / counts, per_problem


def _nll_closure(params, data):  # type: ignore[no-untyped-def]
    """L-BFGS's closure: the negative log-likelihood of ``params`` on ``data``, its gradients set anew."""

    def closure():  # type: ignore[no-untyped-def]
        for p in params:
            p.grad = None
        loss = _nll(params, *data)[0]
        loss.backward()
        return loss

    return closure


def _lbfgs(free, closure, max_iter: int) -> None:  # type: ignore[no-untyped-def]
    import torch

    if max_iter <= 0:
        return
    opt = torch.optim.LBFGS(free, lr=1.0, max_iter=max_iter, history_size=20, tolerance_grad=1e-9,
                            tolerance_change=1e-12, line_search_fn="strong_wolfe")
    opt.step(closure)


def _start_mixtures(s0: np.ndarray, n_mix: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Free mixture parameters (b, d, K) from the start sources (b, n, d, padded rows NaN): means at
    evenly spaced quantiles, equal weights, scales of the quantile spacing."""
    q = (np.arange(n_mix) + 0.5) / n_mix
    mu = np.moveaxis(np.nanquantile(s0, q, axis=1), 0, -1)  # (b, d, K)
    sd = np.full_like(mu, max(1.0 / n_mix, 0.2))
    return np.zeros_like(mu), mu, np.log(sd)


def _start_scale_mixtures(s0: np.ndarray, n_mix: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The second start (b, d, K): every mean at 0, scales ``SCALE_START`` times each source's sd (a
    scale mixture: the peaked, heavy-tailed shape that the quantile start's spread means do not reach)."""
    sd = np.nanstd(s0, axis=1)[..., None] * np.geomspace(*SCALE_START, n_mix)[None, None, :]
    return np.zeros_like(sd), np.zeros_like(sd), np.log(sd)


_STARTS = {"quantiles": _start_mixtures, "scales": _start_scale_mixtures}


def _source_objective(params, phi, y, mask, counts, lam, linv, sp, *,  # type: ignore[no-untyped-def]
                      prior: bool = True):
    """Per source (b, d): the negative log-likelihood per row of its density over the rows of
    ``mask`` (plus its prior), with ``A`` and ``W`` as they are: separable over sources."""
    import torch

    a, w, logit, mu, log_sd = params
    s = (y - phi @ a.transpose(1, 2)) @ w.transpose(1, 2)
    pi, m, sd = _mixture(logit, mu, log_sd)
    z = (s[..., None] - m[:, None]) / sd[:, None]
    comp = torch.log(pi)[:, None] - torch.log(sd)[:, None] - _HALF_LOG_2PI - 0.5 * z * z
    ll = (torch.logsumexp(comp, dim=-1) * mask[..., None]).sum(1)  # (b, d)
    if not prior:
        return -ll / counts[:, None]
    s_sd = torch.sqrt((s * s * mask[..., None]).sum(1) / counts[:, None])
    rel_sd, rel_mu = sd / s_sd[..., None], m / s_sd[..., None]
    pen = (0.5 * sp**2 / rel_sd**2 + 2 * torch.log(rel_sd)
           + 0.5 * (rel_mu / MEAN_PRIOR) ** 2).sum(-1)
    return (pen - ll) / counts[:, None]


def _densities_from(params, data, start) -> list:  # type: ignore[no-untyped-def]
    """The densities-only stage (``DENSITY_ITERS``, ``A`` and ``W`` held) on ``data`` from ``start``;
    returns the fitted mixture parameters (the tensors in ``params`` are left at them)."""
    import torch

    with torch.no_grad():
        for p, v in zip(params[2:], start):
            p.copy_(torch.as_tensor(v, dtype=torch.float64))

    _lbfgs(params[2:], _nll_closure(params, data), DENSITY_ITERS)
    return [p.detach().clone() for p in params[2:]]


def _fit_densities(params, data, s0: np.ndarray, n_mix: int,  # type: ignore[no-untyped-def]
                   starts: tuple[str, ...]) -> None:
    """The densities-only stage from each of ``starts`` (``DENSITY_STARTS``); per source the start whose
    mixture has the higher held-out likelihood (two folds of alternate rows, each fitted on the
    other) is kept, fitted on every row. The training likelihood would favour the mixture that
    fits the sample's clusters (and tilts ``W`` towards them)."""
    import torch

    phi, y, mask, counts, lam, linv, sp = data
    parity = (torch.arange(mask.shape[1]) % 2)[None, :].to(mask.dtype)
    folds = [mask * parity, mask * (1 - parity)]
    makers = _STARTS
    best: list[Any] = []
    best_held = None
    for name in starts:
        held = torch.zeros(mask.shape[0], y.shape[-1], dtype=torch.float64)
        if len(starts) > 1:
            for fit_m, test_m in (folds, folds[::-1]):
                s0_k = np.where(fit_m.numpy()[..., None] > 0, s0, np.nan)
                fit_data = (phi, y, fit_m, fit_m.sum(1).clamp(min=1), lam, linv, sp)
                _densities_from(params, fit_data, makers[name](s0_k, n_mix))
                with torch.no_grad():
                    held = held + _source_objective(params, phi, y, test_m, test_m.sum(1).clamp(min=1),
                                                    lam, linv, sp, prior=False)
        now = _densities_from(params, data, makers[name](s0, n_mix))
        held = torch.where(torch.isfinite(held), held, torch.full_like(held, math.inf))
        if best_held is None:
            best, best_held = now, held
        else:
            better = (held < best_held)[..., None]
            best = [torch.where(better, n, b) for n, b in zip(now, best)]
            best_held = torch.minimum(held, best_held)
    with torch.no_grad():
        for p, v in zip(params[2:], best):
            p.copy_(v)


def fit_ml_batch(problems: list[MLProblem], *, n_mix: int = 4, max_iter: int = 100,
                 fix_a: bool = False, sigma_prior: float = SIGMA_PRIOR,
                 starts: tuple[str, ...] = DENSITY_STARTS) -> list[MLResult]:
    """Maximum-likelihood fits of several independent problems (same ``d`` and ``dp``) in one batch.

    The densities are fitted first with ``A``, ``W`` at the start (``DENSITY_ITERS`` iterations), then
    everything jointly (``max_iter``; ``fix_a`` keeps ``A`` at its start). A problem whose joint fit is
    not finite or does not lower its penalised objective keeps the start (``improved`` False). Runs on
    ``TORCH_THREADS`` threads. ``sigma_prior``: the components' variance prior (``SIGMA_PRIOR``);
    ``starts``: the densities' starts (``DENSITY_STARTS``; several: chosen per source by held-out
    likelihood).
    """
    bad = sorted(set(starts) - set(_STARTS))
    if not starts or bad:
        raise ValueError(f"fit_ml_batch starts must be some of {sorted(_STARTS)}; got {list(starts)}")
    if not (np.isfinite(sigma_prior) and sigma_prior > 0):
        raise ValueError(f"fit_ml_batch sigma_prior must be a positive number; got {sigma_prior!r}")
    with _torch_threads(TORCH_THREADS):
        return _fit_batch(problems, n_mix=n_mix, max_iter=max_iter, fix_a=fix_a,
                          sigma_prior=float(sigma_prior), starts=tuple(starts))


def _padded(problems: list[MLProblem]) -> tuple[np.ndarray, ...]:
    """Preconditioned, padded arrays of the batch: regressors whitened (``phi_w = phi L^-T`` with
    ``L L^T = phi^T phi / n``) and targets unmixed by the start (``y_w = y W0^T``), so the free
    ``A~ = W0 A L`` and ``W~ = W W0^-1`` (identity at the start) are on one scale and L-BFGS's curvature
    model fits them; returns ``phi_w, y_w, mask, L, W0, lam``."""
    d, dp = problems[0].a0.shape
    if any(p.a0.shape != (d, dp) or p.phi.shape[1] != dp or p.y.shape[1] != d for p in problems):
        raise ValueError("fit_ml_batch needs problems of one shape (d, dp); group them by shape first")
    nb, n_max = len(problems), max(p.y.shape[0] for p in problems)
    phi, y, mask = np.zeros((nb, n_max, dp)), np.zeros((nb, n_max, d)), np.zeros((nb, n_max))
    chol, w0 = np.zeros((nb, dp, dp)), np.stack([p.w0 for p in problems])
    for i, p in enumerate(problems):
        n = p.y.shape[0]
        gram = p.phi.T @ p.phi / n
        chol[i] = np.linalg.cholesky(gram + 1e-12 * max(float(np.trace(gram)), 1e-300) * np.eye(dp))
        phi[i, :n] = np.linalg.solve(chol[i], p.phi.T).T
        y[i, :n], mask[i, :n] = p.y @ p.w0.T, 1.0
    return phi, y, mask, chol, w0, np.array([p.lam for p in problems], dtype=float)


def _fit_batch(problems: list[MLProblem], *, n_mix: int, max_iter: int, fix_a: bool, sigma_prior: float,
               starts: tuple[str, ...]) -> list[MLResult]:
    import torch

    phi, y, mask, chol, w0, lam = _padded(problems)
    a_free = w0 @ np.stack([p.a0 for p in problems]) @ chol
    s0 = y - phi @ a_free.transpose(0, 2, 1)
    s0[mask == 0] = np.nan
    t = {k: torch.tensor(v, dtype=torch.float64) for k, v in
         {"phi": phi, "y": y, "mask": mask, "counts": mask.sum(1), "lam": lam,
          "linv": np.linalg.inv(chol)}.items()}
    data = (t["phi"], t["y"], t["mask"], t["counts"], t["lam"], t["linv"], sigma_prior)
    eye = np.broadcast_to(np.eye(w0.shape[1]), w0.shape)
    params = [torch.tensor(v, dtype=torch.float64).requires_grad_(True)
              for v in (a_free, eye, *_start_mixtures(s0, int(n_mix)))]

    closure = _nll_closure(params, data)
    _fit_densities(params, data, s0, int(n_mix), starts)
    start = [p.detach().clone() for p in params]
    with torch.no_grad():
        _, ll0, obj0 = (x.numpy() for x in _nll(start, *data))
    _lbfgs(params[1:] if fix_a else params, closure, int(max_iter))
    with torch.no_grad():
        _, ll1, obj1 = (x.numpy() for x in _nll(params, *data))
    logdet0 = np.linalg.slogdet(w0)[1]  # W = W~ W0: the start's part of log|det W|
    return [_result(params, start, (phi[i], y[i], mask[i], chol[i], w0[i]), i, float(ll0[i] + logdet0[i]),
                    float(ll1[i] + logdet0[i]), bool(obj1[i] < obj0[i])) for i in range(len(problems))]


def _result(params, start, arrays, i: int, ll0: float, ll1: float,  # type: ignore[no-untyped-def]
            lower: bool) -> MLResult:
    """Problem ``i``'s estimate back in the original coordinates, each source scaled to unit variance
    over the rows (``W``'s row and the mixture together: the likelihood is unchanged); the start
    unless the fit lowered the penalised objective (``lower``) and is finite."""
    import torch

    phi, y, mask, chol, w0 = arrays
    end = [p.detach()[i].numpy() for p in params]
    improved = bool(lower and np.isfinite(ll1) and all(np.isfinite(v).all() for v in end))
    a_free, w_free, logit, mu, log_sd = end if improved else [p[i].numpy() for p in start]
    rows = mask > 0
    src = (y[rows] - phi[rows] @ a_free.T) @ w_free.T
    c = 1.0 / np.sqrt(np.mean(src * src, axis=0))
    a = np.linalg.solve(w0, a_free) @ np.linalg.inv(chol)
    pi, m, sd = (x.numpy() for x in _mixture(*(torch.tensor(v) for v in (logit, mu, log_sd))))
    return MLResult(a=a, w=c[:, None] * (w_free @ w0), weights=pi, means=c[:, None] * m,
                    scales=c[:, None] * sd, loglik0=ll0, loglik=ll1 if improved else ll0, improved=improved)
