"""Input densities of :class:`vid2gait.models.ParticleLDS`: independent 1-D components, unit variance.

Each component density knows its log-density, how to sample, and a Gaussian-mixture approximation of
itself that the particle filter uses to build Kalman-like proposals (the exact density corrects the
importance weights, so the filter targets the exact model, not the approximation).

Kinds: ``gaussian`` (standard normal), ``laplace`` (unit-variance Laplace, fixed shape), ``mixture``
(a fitted 1-D Gaussian mixture per component), ``histogram`` (the paper's histogram density, with a 1 %
Gaussian floor so that a value outside the training range has finite density).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["InputDensity", "DENSITY_KINDS"]

DENSITY_KINDS = ("gaussian", "laplace", "mixture", "histogram")
_LOG2PI = float(np.log(2.0 * np.pi))
_HIST_FLOOR = 0.01  # weight of the N(0, 1) floor mixed into a histogram density


def _norm_logpdf(x: np.ndarray, mu: np.ndarray | float, var: np.ndarray | float) -> np.ndarray:
    return -0.5 * ((x - mu) ** 2 / var + np.log(var) + _LOG2PI)


def _mix_logpdf(x: np.ndarray, w: np.ndarray, mu: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Log-density of 1-D mixtures: x (N, n), w/mu/var (n, K) -> (N, n)."""
    coef = w / np.sqrt(2.0 * np.pi * var)
    q = np.sum(coef[None] * np.exp(-0.5 * (x[:, :, None] - mu[None]) ** 2 / var[None]), axis=2)
    bad = q < 1e-250
    with np.errstate(divide="ignore"):
        out = np.log(q)
    if bad.any():  # far tails: the stable log-sum-exp
        with np.errstate(divide="ignore"):
            lw = np.log(w)
        xb = x[bad]
        cols = np.nonzero(bad)[1]
        a = lw[cols] + _norm_logpdf(xb[:, None], mu[cols], var[cols])
        mx = a.max(axis=1, keepdims=True)
        out[bad] = (mx + np.log(np.exp(a - mx).sum(axis=1, keepdims=True)))[:, 0]
    return out


def _fit_mixture_grid(x: np.ndarray, mass: np.ndarray, k: int, n_iter: int = 80) -> tuple[np.ndarray, ...]:
    """Weighted EM for a k-component 1-D mixture on grid points ``x`` with probabilities ``mass``."""
    mass = mass / mass.sum()
    cdf = np.cumsum(mass)
    mu = np.interp((np.arange(k) + 0.5) / k, cdf, x)
    var = np.full(k, float(np.sum(mass * (x - np.sum(mass * x)) ** 2)) / k + 1e-3)
    w = np.full(k, 1.0 / k)
    for _ in range(n_iter):
        a = np.log(w)[None] + _norm_logpdf(x[:, None], mu[None], var[None])
        a -= a.max(axis=1, keepdims=True)
        r = np.exp(a)
        r /= r.sum(axis=1, keepdims=True)
        r *= mass[:, None]
        nk = r.sum(0) + 1e-12
        w = nk / nk.sum()
        mu = (r * x[:, None]).sum(0) / nk
        var = np.maximum((r * (x[:, None] - mu) ** 2).sum(0) / nk, 1e-3)
    return w, mu, var


@functools.lru_cache(maxsize=1)
def _laplace_mixture(k: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A zero-mean Gaussian-scale mixture fitted to the unit-variance Laplace density (deterministic)."""
    b = 1.0 / np.sqrt(2.0)
    x = np.linspace(-12.0, 12.0, 4001)
    w, mu, var = _fit_mixture_grid(x, np.exp(-np.abs(x) / b), k, n_iter=300)
    return w, np.zeros_like(mu), var


class InputDensity:
    """Product of ``n_inputs`` independent unit-variance 1-D densities of one kind.

    Parameters
    ----------
    kind : {'gaussian', 'laplace', 'mixture', 'histogram'}
    n_inputs : int
    arrays : dict of ndarray, optional
        ``mix_w, mix_mu, mix_var`` (n_inputs, K) for ``mixture``; ``edges`` (n_inputs, n_bins + 1) and
        ``probs`` (n_inputs, n_bins) for ``histogram``.
    """

    def __init__(self, kind: str, n_inputs: int, arrays: dict[str, np.ndarray] | None = None) -> None:
        if kind not in DENSITY_KINDS:
            raise ValueError(f"density must be one of {DENSITY_KINDS}; got {kind!r}")
        self.kind = kind
        self.n_inputs = int(n_inputs)
        self.arrays = {k: np.asarray(v, float) for k, v in (arrays or {}).items()}
        self._proposal = self._make_proposal()

    # ------------------------------------------------------------------ construction
    @classmethod
    def fit(cls, kind: str, sources: np.ndarray, *, n_components: int = 3, n_bins: int | None = None
            ) -> InputDensity:
        """Fit the density of each column of ``sources`` (n_samples, n_inputs), assumed unit variance."""
        n, m = sources.shape
        if kind in ("gaussian", "laplace"):
            return cls(kind, m)
        if kind == "histogram":
            nb = n_bins or int(np.clip(np.sqrt(n), 8, 40))
            edges = np.empty((m, nb + 1))
            probs = np.empty((m, nb))
            for i in range(m):
                lo, hi = np.min(sources[:, i]), np.max(sources[:, i])
                pad = 0.05 * (hi - lo) + 1e-6
                edges[i] = np.linspace(lo - pad, hi + pad, nb + 1)
                probs[i] = np.histogram(sources[:, i], bins=edges[i])[0] / n
            return cls(kind, m, {"edges": edges, "probs": probs})
        # mixture: 1-D EM on the samples (each sample a grid point of equal mass)
        w = np.empty((m, n_components))
        mu = np.empty_like(w)
        var = np.empty_like(w)
        for i in range(m):
            xs = np.sort(sources[:, i])
            w[i], mu[i], var[i] = _fit_mixture_grid(xs, np.ones(n), n_components)
            var[i] = np.maximum(var[i], 0.01)
        return cls(kind, m, {"mix_w": w, "mix_mu": mu, "mix_var": var})

    def _make_proposal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.n_inputs
        if self.kind == "gaussian":
            return np.ones((m, 1)), np.zeros((m, 1)), np.ones((m, 1))
        if self.kind == "laplace":
            w, mu, var = _laplace_mixture()
            return np.tile(w, (m, 1)), np.tile(mu, (m, 1)), np.tile(var, (m, 1))
        if self.kind == "mixture":
            return self.arrays["mix_w"], self.arrays["mix_mu"], self.arrays["mix_var"]
        edges, probs = self.arrays["edges"], self.arrays["probs"]
        k = 4
        out = np.empty((3, m, k + 1))
        for i in range(m):
            c = 0.5 * (edges[i, 1:] + edges[i, :-1])
            xs = np.concatenate([c, np.linspace(-8, 8, 161)])
            dx = edges[i, 1] - edges[i, 0]
            fine = np.exp(_norm_logpdf(np.linspace(-8, 8, 161), 0.0, 1.0)) * 0.1 * _HIST_FLOOR
            ms = np.concatenate([probs[i] * (1 - _HIST_FLOOR), fine])
            w, mu, var = _fit_mixture_grid(xs, ms, k)
            var = np.maximum(var, dx**2)
            # a broad component keeps the proposal's tails at least as heavy as the floor's
            out[:, i] = np.stack([np.append(w * 0.98, 0.02), np.append(mu, 0.0), np.append(var, 4.0)])
        return out[0], out[1], out[2]

    # ------------------------------------------------------------------ evaluation
    @property
    def proposal_mixture(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gaussian-mixture approximation: weights, means, variances, each (n_inputs, K)."""
        return self._proposal

    def logpdf_each(self, v: np.ndarray) -> np.ndarray:
        """Per-component log-density of ``v`` (N, n_inputs) -> (N, n_inputs)."""
        v = np.atleast_2d(v)
        if self.kind == "gaussian":
            return _norm_logpdf(v, 0.0, 1.0)
        if self.kind == "laplace":
            b = 1.0 / np.sqrt(2.0)
            return -np.abs(v) / b - np.log(2.0 * b)
        if self.kind == "mixture":
            return _mix_logpdf(v, *self._proposal)
        edges, probs = self.arrays["edges"], self.arrays["probs"]
        out = np.empty(v.shape)
        for i in range(self.n_inputs):
            e = edges[i]
            dens = probs[i] / np.diff(e)
            j = np.searchsorted(e, v[:, i]) - 1
            inside = (j >= 0) & (j < len(dens))
            p = np.where(inside, dens[np.clip(j, 0, len(dens) - 1)], 0.0) * (1 - _HIST_FLOOR)
            p = p + _HIST_FLOOR * np.exp(_norm_logpdf(v[:, i], 0.0, 1.0))
            out[:, i] = np.log(p)
        return out

    def logpdf(self, v: np.ndarray) -> np.ndarray:
        """Joint log-density of ``v`` (N, n_inputs) -> (N,)."""
        return self.logpdf_each(v).sum(axis=1)

    def proposal_logpdf(self, v: np.ndarray) -> np.ndarray:
        """Joint log-density of the mixture approximation, (N, n_inputs) -> (N,)."""
        if self.kind == "gaussian":
            return self.logpdf(v)
        return _mix_logpdf(np.atleast_2d(v), *self._proposal).sum(axis=1)

    def cdf_each(self, x: np.ndarray, i: int) -> np.ndarray:
        """CDF of component ``i`` at the points ``x`` (any shape)."""
        from scipy.special import ndtr

        x = np.asarray(x, dtype=float)
        if self.kind == "gaussian":
            return ndtr(x)
        if self.kind == "laplace":
            b = 1.0 / np.sqrt(2.0)
            return np.where(x < 0, 0.5 * np.exp(x / b), 1.0 - 0.5 * np.exp(-x / b))
        if self.kind == "mixture":
            w, mu, var = (a[i] for a in self._proposal)
            return np.sum(w * ndtr((x[..., None] - mu) / np.sqrt(var)), axis=-1) / w.sum()
        e, pr = self.arrays["edges"][i], self.arrays["probs"][i]
        cum = np.concatenate([[0.0], np.cumsum(pr)])
        return (1 - _HIST_FLOOR) * np.interp(x, e, cum / cum[-1]) + _HIST_FLOOR * ndtr(x)

    def component(self, i: int) -> _Component:
        """Component ``i`` as a 1-D density with ``cdf`` (for :func:`vid2gait.evaluate.kl_divergence`)."""
        return _Component(self, i)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` samples, shape (n, n_inputs)."""
        m = self.n_inputs
        if self.kind == "gaussian":
            return rng.standard_normal((n, m))
        if self.kind == "laplace":
            return rng.laplace(0.0, 1.0 / np.sqrt(2.0), (n, m))
        if self.kind == "mixture":
            w, mu, var = self._proposal
            out = np.empty((n, m))
            for i in range(m):
                c = rng.choice(len(w[i]), size=n, p=w[i] / w[i].sum())
                out[:, i] = mu[i, c] + np.sqrt(var[i, c]) * rng.standard_normal(n)
            return out
        edges, probs = self.arrays["edges"], self.arrays["probs"]
        out = np.empty((n, m))
        for i in range(m):
            p = probs[i] / probs[i].sum()
            j = rng.choice(len(p), size=n, p=p)
            out[:, i] = edges[i, j] + rng.random(n) * np.diff(edges[i])[j]
            floor = rng.random(n) < _HIST_FLOOR
            out[floor, i] = rng.standard_normal(int(floor.sum()))
        return out


class _Component:
    """One component of an :class:`InputDensity`, seen as a 1-D density with ``cdf``."""

    def __init__(self, parent: InputDensity, i: int) -> None:
        self.parent, self.i = parent, i

    def cdf(self, x: np.ndarray) -> np.ndarray:
        return self.parent.cdf_each(x, self.i)
