"""Model-fit metrics: residual RMS, KL divergence of input densities, held-out k-step prediction error."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError
from ..models._scoring import kl_divergence, rms_deg
from ..series import AngleSeries

__all__ = ["residual_rms", "kl_divergence", "prediction_error", "amari_index"]


def residual_rms(model: Any, series: AngleSeries) -> float:
    """RMS one-step prediction residual of a fitted model on ``series``, degrees.

    Parameters
    ----------
    model : fitted gait model with ``predict(series, k=1)``
    series : AngleSeries of shape (n_frames, n_joints)

    Returns
    -------
    float
        ``sqrt(mean((y_hat(t | t-1) - y(t))^2))`` over the frames the model can predict, in degrees.
    """
    return rms_deg(model.predict(series, k=1), series.values)


def prediction_error(
    model: Any,
    series: AngleSeries,
    *,
    k: Sequence[int] = (1, 5, 15),
    holdout: float | int = 0.25,
    rng: np.random.Generator | int | None = None,
) -> dict[int, float]:
    """k-step prediction error on a held-out tail, degrees RMS.

    A fresh copy of ``model`` (same hyperparameters) is fitted on the head of ``series``; then each
    tail frame ``t`` is predicted from the true frames up to ``t - k`` (which may lie in the head).

    Parameters
    ----------
    model : gait model (fitted or not; only its hyperparameters are used)
    series : AngleSeries of shape (n_frames, n_joints)
    k : sequence of int, default (1, 5, 15)
        Prediction horizons, frames.
    holdout : float or int, default 0.25
        Tail length: a fraction of the frames (float in (0, 1)) or a number of frames (int).
    rng : int, numpy.random.Generator or None
        Passed to the copy's ``fit`` (ICA restarts).

    Returns
    -------
    dict
        ``{k: RMS error in degrees over the tail}``.

    Raises
    ------
    SequenceTooShortError
        If the tail would be empty or the whole series.
    """
    n = series.n_frames
    n_tail = int(round(holdout * n)) if isinstance(holdout, float) else int(holdout)
    if not 1 <= n_tail < n:
        raise SequenceTooShortError(
            f"prediction_error: holdout={holdout!r} of {n} frames gives a tail of {n_tail} frames; "
            f"need between 1 and {n - 1}")
    fresh = type(model)(**model.get_params())
    head = series.crop(0, n - n_tail)
    if "rng" in inspect.signature(fresh.fit).parameters:
        fresh.fit(head, rng=rng)
    else:  # pragma: no cover - models without randomness
        fresh.fit(head)
    out = {}
    for kk in k:
        pred = fresh.predict(series, k=int(kk))
        out[int(kk)] = rms_deg(pred[n - n_tail :], series.values[n - n_tail :])
    return out


def amari_index(unmixing: np.ndarray, mixing: np.ndarray) -> float:
    """Amari index of ``P = unmixing @ mixing``: 0 when ``P`` is a scaled permutation, at most 1.

    ``(sum_i (sum_j |p_ij| / max_j |p_ij| - 1) + sum_j (sum_i |p_ij| / max_i |p_ij| - 1)) / (2 m (m-1))``.

    Parameters
    ----------
    unmixing : ndarray of shape (m, m)
        Estimated ``W`` (for a fitted model, ``inv(model.B_)``).
    mixing : ndarray of shape (m, m)
        True ``B``.
    """
    p = np.abs(np.asarray(unmixing, dtype=float) @ np.asarray(mixing, dtype=float))
    if p.ndim != 2 or p.shape[0] != p.shape[1] or p.shape[0] < 2:
        raise InputShapeError(f"amari_index needs square matrices of size >= 2; got product shape {p.shape}")
    m = p.shape[0]
    rows = (p / p.max(axis=1, keepdims=True)).sum(axis=1) - 1
    cols = (p / p.max(axis=0, keepdims=True)).sum(axis=0) - 1
    return float((rows.sum() + cols.sum()) / (2 * m * (m - 1)))
