"""Descriptive statistics of gaits: higher-order moments and the stride frequency."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..errors import NonFiniteError, SequenceTooShortError
from ..series import AngleSeries

__all__ = ["higher_order_stats", "stride_frequency", "StrideFrequency"]


def _finite(series: AngleSeries, who: str, min_frames: int) -> np.ndarray:
    v = series.values
    if np.isnan(v).any():
        raise NonFiniteError(f"{who}: angles contain {int(np.isnan(v).sum())} NaN values; fill or trim them")
    if series.n_frames < min_frames:
        raise SequenceTooShortError(f"{who} needs at least {min_frames} frames; got {series.n_frames}")
    return v


def higher_order_stats(series: AngleSeries) -> dict[str, object]:
    """Skewness and excess kurtosis of each joint's angle and angular velocity.

    Velocities are first differences times the frame rate (rad/s); moments are the biased sample
    estimates (``scipy.stats.skew`` / ``kurtosis(fisher=True)``: 0 for a Gaussian).

    Returns
    -------
    dict
        ``joint_names`` and ndarrays of shape (n_joints,): ``angle_skewness``, ``angle_kurtosis``,
        ``velocity_skewness``, ``velocity_kurtosis``.
    """
    v = _finite(series, "higher_order_stats", 4)
    vel = np.diff(v, axis=0) * series.fps
    with np.errstate(invalid="ignore", divide="ignore"):
        return {
            "joint_names": list(series.joint_names),
            "angle_skewness": stats.skew(v, axis=0),
            "angle_kurtosis": stats.kurtosis(v, axis=0),
            "velocity_skewness": stats.skew(vel, axis=0),
            "velocity_kurtosis": stats.kurtosis(vel, axis=0),
        }


@dataclass(frozen=True)
class StrideFrequency:
    """Result of :func:`stride_frequency`.

    Attributes
    ----------
    frequency_hz : float
        Peak of the mean spectrum within the band (parabolic interpolation between bins).
    freqs : ndarray of shape (n_freqs,)
        Frequencies of the (zero-padded) spectrum, Hz.
    power : ndarray of shape (n_freqs,)
        Mean normalised power spectrum of the joints used.
    joints : tuple of str
    """

    frequency_hz: float
    freqs: np.ndarray
    power: np.ndarray
    joints: tuple[str, ...]


def stride_frequency(
    series: AngleSeries,
    *,
    joints: Sequence[str] | None = None,
    band: tuple[float, float] = (0.4, 3.0),
    n_fft: int = 4096,
) -> StrideFrequency:
    """Dominant frequency of the hip and knee angles: the stride (full gait cycle) frequency, Hz.

    Each joint's angle is detrended (mean removed), Hann-windowed, zero-padded to ``n_fft`` and its power
    spectrum normalised to unit sum; the spectra are averaged over ``joints`` and the largest peak inside
    ``band`` is refined by a parabola through the neighbouring bins. Hips swing once per stride; knees
    flex twice but unequally, so the mean spectrum peaks at the stride frequency. With a series of
    ``T`` seconds the resolution is about ``1 / T`` Hz (zero padding interpolates, it does not add
    information).

    Parameters
    ----------
    series : AngleSeries
    joints : sequence of str, optional
        Default: the series' joints whose name ends with ``hip`` or ``knee`` (all joints if none).
    band : (float, float), default (0.4, 3.0)
        Search band, Hz (walks ~0.8-1.1, runs ~1.2-1.6 strides per second).
    n_fft : int, default 4096

    Raises
    ------
    SequenceTooShortError
        Fewer than 8 frames.
    NonFiniteError
        NaN angles.
    """
    _finite(series, "stride_frequency", 8)
    if joints is None:
        joints = [j for j in series.joint_names if j.endswith(("hip", "knee"))] or list(series.joint_names)
    x = series.select(list(joints)).values
    x = x - x.mean(axis=0)
    win = np.hanning(x.shape[0])[:, None]
    n_fft = max(int(n_fft), x.shape[0])
    spec = np.abs(np.fft.rfft(x * win, n=n_fft, axis=0)) ** 2
    tot = spec.sum(axis=0)
    tot[tot == 0] = 1.0
    power = (spec / tot).mean(axis=1)
    freqs = np.fft.rfftfreq(n_fft, d=1.0 / series.fps)
    inband = np.flatnonzero((freqs >= band[0]) & (freqs <= min(band[1], series.fps / 2)))
    if inband.size == 0:
        raise ValueError(f"stride_frequency: band {band} Hz holds no frequency at {series.fps:g} fps")
    i = int(inband[np.argmax(power[inband])])
    f = float(freqs[i])
    if 0 < i < power.size - 1:
        a, b, c = power[i - 1], power[i], power[i + 1]
        den = a - 2 * b + c
        if den < 0:
            f += float(0.5 * (a - c) / den) * (freqs[1] - freqs[0])
    return StrideFrequency(frequency_hz=f, freqs=freqs, power=power, joints=tuple(joints))
