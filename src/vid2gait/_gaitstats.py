"""Small helpers of the pipeline: the longest fully tracked run, stride frequency, flat score tables."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .series import AngleSeries

__all__ = ["longest_finite_run", "stride_frequency", "flatten_scores"]


def longest_finite_run(series: AngleSeries) -> AngleSeries:
    """The longest run of consecutive frames where every angle is finite (``start_frame`` kept right).

    Raises
    ------
    SequenceTooShortError
        If no frame is fully finite.
    """
    from .errors import SequenceTooShortError

    ok = np.isfinite(series.values).all(axis=1)
    if not ok.any():
        raise SequenceTooShortError(
            f"every one of the {series.n_frames} tracked frames has a lost angle; nothing to model")
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    k = int(np.argmax(stops - starts))
    if starts[k] == 0 and stops[k] == series.n_frames:
        return series
    return series.crop(int(starts[k]), int(stops[k]))


def stride_frequency(series: AngleSeries, *, fmin: float = 0.3, fmax: float = 3.5) -> float | None:
    """Stride frequency in Hz: the spectral peak of the left-minus-right hip angle.

    The hip difference swings once per stride (one cycle of each leg), so its fundamental is the
    stride frequency; the peak of a zero-padded, Hann-windowed periodogram in ``[fmin, fmax]`` Hz is
    refined by parabolic interpolation. Falls back to the sum of all joints' spectra without both hips.
    Frequencies below one cycle per series length are not searched. Returns None for a series shorter
    than 8 frames or without a peak in the band.

    Parameters
    ----------
    series : AngleSeries
        Finite angles (NaN frames are not allowed).
    fmin, fmax : float
        Search band, Hz.

    Returns
    -------
    float or None
    """
    v = series.values
    if series.n_frames < 8 or not np.isfinite(v).all():
        return None
    fmin = max(fmin, series.fps / series.n_frames)  # at least one whole cycle in the window
    names = series.joint_names
    if "left_hip" in names and "right_hip" in names:
        x = (series.column("left_hip") - series.column("right_hip"))[:, None]
    else:
        x = v
    x = x - x.mean(axis=0)
    n = x.shape[0]
    nfft = 1 << max(12, math.ceil(math.log2(n)) + 3)
    win = np.hanning(n)[:, None]
    p = (np.abs(np.fft.rfft(x * win, n=nfft, axis=0)) ** 2).sum(axis=1)
    f = np.fft.rfftfreq(nfft, d=1.0 / series.fps)
    band = (f >= fmin) & (f <= min(fmax, series.fps / 2))
    if not band.any() or p[band].max() <= 0:
        return None
    i = int(np.flatnonzero(band)[np.argmax(p[band])])
    if 0 < i < len(p) - 1:
        a, b, c = np.log(p[i - 1] + 1e-300), np.log(p[i] + 1e-300), np.log(p[i + 1] + 1e-300)
        den = a - 2 * b + c
        off = 0.5 * (a - c) / den if den != 0 else 0.0
        return float(f[i] + off * (f[1] - f[0]))
    return float(f[i])


def flatten_scores(scores: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` to ``{"a b": 1}`` (for one-row-per-model tables); lists are left out."""
    out: dict[str, Any] = {}
    for k, v in scores.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_scores(v, prefix=f"{key} "))
        elif isinstance(v, list | tuple):
            continue
        else:
            out[key] = v
    return out
