"""Scores shared by the models and by ``vid2gait.evaluate``: RMS in degrees and a histogram KL estimator."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ._densities import fd_bin_edges

__all__ = ["kl_divergence", "rms_deg", "mean_source_kl", "prediction_scores"]


class _HasCDF(Protocol):
    def cdf(self, x: np.ndarray) -> np.ndarray: ...


def rms_deg(pred: np.ndarray, truth: np.ndarray) -> float:
    """RMS in degrees of ``pred - truth`` (radians) over the entries where both are finite; NaN if none."""
    d = np.asarray(pred, dtype=float) - np.asarray(truth, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return float("nan")
    return float(np.degrees(np.sqrt(np.mean(d * d))))


def kl_divergence(samples: np.ndarray, density: _HasCDF, *, n_bins: int | None = None) -> float:
    """KL divergence ``D(p_hat || q)`` between the samples' empirical density and a model density.

    Estimator: the samples are binned (Freedman-Diaconis bins over their range, or ``n_bins``), giving
    bin probabilities ``p_k``; the model's probability of each bin is ``q_k = F(b_k+1) - F(b_k)`` from
    its CDF ``F``. ``D = sum_k p_k log(p_k / q_k)`` over bins with ``p_k > 0``, ``q_k`` floored at
    ``1e-12``. The mass the model puts outside the samples' range is ignored, so ``D >= 0`` up to that
    truncation. With ``n`` samples the estimate has a positive bias of about ``(n_bins - 1) / (2 n)``.

    Parameters
    ----------
    samples : ndarray of shape (n_samples,)
    density : object with ``cdf(x)``
        For example a model's ``densities_[i]`` or a frozen ``scipy.stats`` distribution.
    n_bins : int, optional

    Returns
    -------
    float
        Nats.
    """
    x = np.asarray(samples, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan")
    edges = fd_bin_edges(x, n_bins=n_bins)
    counts, _ = np.histogram(x, bins=edges)
    p = counts / counts.sum()
    q = np.maximum(np.diff(np.asarray(density.cdf(edges), dtype=float)), 1e-12)
    keep = p > 0
    return float(np.sum(p[keep] * np.log(p[keep] / q[keep])))


def mean_source_kl(sources: np.ndarray, densities: list[Any]) -> float:
    """Mean over components of :func:`kl_divergence` of ``sources[:, i]`` against ``densities[i]``."""
    s = np.asarray(sources, dtype=float)
    s = s[np.isfinite(s).all(axis=1)]
    if s.shape[0] < 2:
        return float("nan")
    return float(np.mean([kl_divergence(s[:, i], d) for i, d in enumerate(densities)]))


def prediction_scores(model: Any, series: Any, ks: Any = (1, 5, 15)) -> dict[str, Any]:
    """The ``score`` dict of a model with ``predict``, ``components_``, ``input_`` and ``densities_``.

    ``residual_rms_deg`` (one-step RMS error, degrees), ``kl`` (mean over sources of the histogram KL
    between the series' inputs and the model's input densities, nats; :func:`kl_divergence`) and
    ``prediction_rms_deg`` ({k: RMS degrees of the k-step predictions}).
    """
    pred1 = model.predict(series, k=1)
    ok = np.isfinite(pred1).all(axis=1)
    resid = ((series.values - pred1) @ model.components_)[ok]
    return {
        "residual_rms_deg": rms_deg(pred1, series.values),
        "kl": mean_source_kl(model.input_.sources(resid), model.densities_),
        "prediction_rms_deg": {int(k): rms_deg(model.predict(series, k=int(k)), series.values) for k in ks},
    }
