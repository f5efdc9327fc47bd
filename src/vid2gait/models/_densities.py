"""One-dimensional input densities: histogram (the paper's, section 3.3), Gaussian kernel, standard normal.

Each density has ``pdf``, ``cdf``, ``sample(n, *, rng)`` and a JSON + array state for model files.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.special import ndtr

from ..errors import InputShapeError, NonFiniteError

__all__ = ["HistogramDensity", "KDEDensity", "GaussianDensity", "density_from_state", "fd_bin_edges"]


def _check_samples(x: np.ndarray, who: str) -> np.ndarray:
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size < 2:
        raise InputShapeError(f"{who} needs at least 2 samples; got {x.size}")
    if not np.isfinite(x).all():
        raise NonFiniteError(f"{who}: samples contain {int((~np.isfinite(x)).sum())} non-finite values")
    return x


def fd_bin_edges(x: np.ndarray, *, n_bins: int | None = None) -> np.ndarray:
    """Histogram bin edges: Freedman-Diaconis width ``2 IQR / n^(1/3)`` unless ``n_bins`` is given.

    The bins cover the samples' range; between 3 and 200 bins.

    Parameters
    ----------
    x : ndarray of shape (n_samples,)
    n_bins : int, optional

    Returns
    -------
    edges : ndarray of shape (n_bins + 1,)
    """
    x = np.asarray(x, dtype=float)
    lo, hi = float(x.min()), float(x.max())
    if hi - lo < 1e-12:
        lo, hi = lo - 0.5, hi + 0.5
    if n_bins is None:
        q75, q25 = np.percentile(x, [75, 25])
        width = 2.0 * (q75 - q25) / x.size ** (1.0 / 3.0)
        n_bins = int(math.ceil((hi - lo) / width)) if width > 0 else 10
        n_bins = int(np.clip(n_bins, 3, 200))
    return np.linspace(lo, hi, int(n_bins) + 1)


class HistogramDensity:
    """Piecewise-constant density from a histogram of samples (the paper's input density, section 3.3).

    Parameters
    ----------
    edges : ndarray of shape (n_bins + 1,)
        Increasing bin edges.
    probs : ndarray of shape (n_bins,)
        Probability of each bin (sums to 1).

    Notes
    -----
    The CDF is piecewise linear between edges, so :meth:`sample` draws by inverse CDF: a uniform
    number is mapped through the inverse of that CDF (uniform within the chosen bin).
    """

    kind = "histogram"

    def __init__(self, edges: np.ndarray, probs: np.ndarray) -> None:
        self.edges = np.asarray(edges, dtype=float)
        self.probs = np.asarray(probs, dtype=float)
        self._cum = np.concatenate([[0.0], np.cumsum(self.probs)])
        self._cum /= self._cum[-1]

    @classmethod
    def fit(cls, x: np.ndarray, *, n_bins: int | None = None) -> HistogramDensity:
        """Histogram of ``x`` (shape (n_samples,)) with Freedman-Diaconis bins (:func:`fd_bin_edges`)."""
        x = _check_samples(x, "HistogramDensity.fit")
        edges = fd_bin_edges(x, n_bins=n_bins)
        counts, _ = np.histogram(x, bins=edges)
        return cls(edges, counts / counts.sum())

    def pdf(self, x: np.ndarray) -> np.ndarray:
        """Density at ``x`` (any shape); 0 outside the edges."""
        x = np.asarray(x, dtype=float)
        idx = np.searchsorted(self.edges, x, side="right") - 1
        inside = (idx >= 0) & (idx < self.probs.size)
        widths = np.diff(self.edges)
        out = np.zeros(x.shape)
        out[inside] = self.probs[idx[inside]] / widths[idx[inside]]
        return out

    def cdf(self, x: np.ndarray) -> np.ndarray:
        """Cumulative distribution at ``x`` (piecewise linear)."""
        return np.interp(np.asarray(x, dtype=float), self.edges, self._cum)

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` samples by inverse CDF, shape (n,)."""
        rng = np.random.default_rng(rng)
        u = rng.uniform(size=n)
        # inverse of the piecewise-linear CDF: the bin k with cum[k] <= u < cum[k+1] (never an empty
        # bin), then the same fraction of the way through that bin
        idx = np.clip(np.searchsorted(self._cum, u, side="right") - 1, 0, self.probs.size - 1)
        lo, hi = self._cum[idx], self._cum[idx + 1]
        frac = np.clip((u - lo) / np.maximum(hi - lo, 1e-300), 0.0, 1.0)
        return self.edges[idx] + frac * (self.edges[idx + 1] - self.edges[idx])

    def var(self) -> float:
        """Variance of the piecewise-uniform distribution."""
        a, b = self.edges[:-1], self.edges[1:]
        m = float(np.sum(self.probs * (a + b) / 2))
        m2 = float(np.sum(self.probs * (a * a + a * b + b * b) / 3))
        return m2 - m * m

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"kind": self.kind}, {"edges": self.edges, "probs": self.probs}


class KDEDensity:
    """Gaussian kernel density estimate (Silverman's bandwidth unless given).

    Parameters
    ----------
    points : ndarray of shape (n_samples,)
    bandwidth : float
        Kernel standard deviation.
    """

    kind = "kde"

    def __init__(self, points: np.ndarray, bandwidth: float) -> None:
        self.points = np.asarray(points, dtype=float)
        self.bandwidth = float(bandwidth)

    @classmethod
    def fit(cls, x: np.ndarray, *, bandwidth: float | None = None) -> KDEDensity:
        """Kernel density of ``x`` (shape (n_samples,)); bandwidth ``0.9 min(sd, IQR/1.34) n^(-1/5)``."""
        x = _check_samples(x, "KDEDensity.fit")
        if bandwidth is None:
            q75, q25 = np.percentile(x, [75, 25])
            spread = min(float(x.std()), float(q75 - q25) / 1.34) or float(x.std()) or 1.0
            bandwidth = 0.9 * spread * x.size ** (-0.2)
        return cls(x, bandwidth)

    def pdf(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        z = (x[..., None] - self.points) / self.bandwidth
        return np.exp(-0.5 * z * z).mean(axis=-1) / (self.bandwidth * math.sqrt(2 * math.pi))

    def cdf(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return ndtr((x[..., None] - self.points) / self.bandwidth).mean(axis=-1)

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` samples: a random data point plus kernel noise, shape (n,)."""
        rng = np.random.default_rng(rng)
        return rng.choice(self.points, size=n) + self.bandwidth * rng.standard_normal(n)

    def var(self) -> float:
        return float(self.points.var() + self.bandwidth**2)

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"kind": self.kind, "bandwidth": self.bandwidth}, {"points": self.points}


class GaussianDensity:
    """Standard normal density N(0, 1), the input density of the Gaussian models."""

    kind = "gaussian"

    def pdf(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)

    def cdf(self, x: np.ndarray) -> np.ndarray:
        return ndtr(np.asarray(x, dtype=float))

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        return np.random.default_rng(rng).standard_normal(n)

    def var(self) -> float:
        return 1.0

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"kind": self.kind}, {}


def density_from_state(
    params: dict[str, Any], arrays: dict[str, np.ndarray]
) -> HistogramDensity | KDEDensity | GaussianDensity:
    """Rebuild a density from ``get_state()`` output."""
    kind = params.get("kind")
    if kind == "histogram":
        return HistogramDensity(arrays["edges"], arrays["probs"])
    if kind == "kde":
        return KDEDensity(arrays["points"], params["bandwidth"])
    if kind == "gaussian":
        return GaussianDensity()
    raise ValueError(f"unknown density kind {kind!r}; expected 'histogram', 'kde' or 'gaussian'")
