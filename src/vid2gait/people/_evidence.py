"""Walker evidence of one person track: periodic leg motion, travel, whole body in view, duration.

The leg signal is the horizontal spread of the foreground in the lower part of the box (legs apart,
legs together: two periods per stride), or the box height (which bobs at the same step rate); its
periodicity is the normalised autocorrelation at the step period, searched over the stride range.
"""

from __future__ import annotations

import numpy as np

from ._detect import CUE_BRIDGED
from ._options import PeopleOptions

__all__ = ["in_view_mask", "periodicity", "motion", "walker_score"]

#: Steps per stride (a stride is a full gait cycle, one step of each leg).
_STEPS_PER_STRIDE = 2
#: Peaks recur at multiples of the period: the first peak reaching this share of the highest is the
#: period (noise can raise a multiple above it).
_FIRST_PEAK_SHARE = 0.8
#: Autocorrelation at half the period above which the period is a stride (two steps), not a step:
#: between the anti-phase of half a step (-0.5 and lower) and one step's likeness (-0.06 and higher).
_ANTIPHASE_MAX = -0.25
#: Shortest lag searched, frames (lag 1 is dominated by smoothing of the box).
_MIN_LAG = 2
#: Net travel below this many body heights gives no facing (walking in place, standing).
_FACING_MIN_TRAVEL = 0.3


def in_view_mask(boxes: np.ndarray, cues: np.ndarray, work_size: tuple[int, int],
                 options: PeopleOptions) -> np.ndarray:
    """Frames whose box is detected, clear of the frame border and of full height (work pixels)."""
    m = options.border_margin
    w, h = work_size
    heights = boxes[:, 3] - boxes[:, 1]
    detected = cues != CUE_BRIDGED
    typical = np.percentile(heights[detected], 80) if detected.any() else 0.0
    clear = (boxes[:, 0] > m) & (boxes[:, 1] > m) & (boxes[:, 2] < w - m) & (boxes[:, 3] < h - m)
    return detected & clear & (heights >= options.full_height_share * typical)


def _fill_gaps(signal: np.ndarray) -> np.ndarray:
    ok = np.isfinite(signal)
    if ok.all() or not ok.any():
        return np.nan_to_num(signal)
    idx = np.arange(signal.size)
    return np.interp(idx, idx[ok], signal[ok])


def _autocorrelation(x: np.ndarray, lag: int) -> float:
    a, b = x[:-lag], x[lag:]
    den = float(np.sqrt(np.dot(a, a) * np.dot(b, b)))
    return float(np.dot(a, b) / den) if den > 0 else 0.0


def periodicity(signal: np.ndarray, fps: float, options: PeopleOptions) -> tuple[float, float]:
    """Periodicity (autocorrelation at the step period, in [-1, 1]) and stride frequency (Hz) of a signal.

    ``signal`` has one value per frame (NaN where unmeasured, interpolated). Its slow trend (a moving
    mean over the slowest stride's step period) is removed first. Returns ``(0, nan)`` when the signal
    is too short to hold two periods of the fastest step.
    """
    x = _fill_gaps(np.asarray(signal, dtype=float))
    lo = max(_MIN_LAG, int(np.floor(fps / (_STEPS_PER_STRIDE * options.max_stride_hz))))
    hi = int(np.ceil(fps / (_STEPS_PER_STRIDE * options.min_stride_hz)))
    hi = min(hi, x.size // 2)
    if hi < lo + 1:
        return 0.0, float("nan")
    window = max(3, 2 * hi + 1)
    kernel = np.ones(window) / window
    trend = np.convolve(np.pad(x, window // 2, mode="reflect"), kernel, mode="valid")
    x = x - trend[: x.size]
    lags = np.arange(lo - 1, hi + 2)
    r = np.array([_autocorrelation(x, int(L)) if L >= 1 else 1.0 for L in lags])
    peaks = [i for i in range(1, len(lags) - 1) if r[i] >= r[i - 1] and r[i] >= r[i + 1]]
    best_r = max((r[i] for i in peaks), default=0.0)
    if best_r <= 0:
        return 0.0, float("nan")
    best = next(i for i in peaks if r[i] >= _FIRST_PEAK_SHARE * best_r)
    denom = r[best - 1] - 2 * r[best] + r[best + 1]
    offset = 0.5 * (r[best - 1] - r[best + 1]) / denom if denom < 0 else 0.0
    best_lag = lags[best] + float(np.clip(offset, -0.5, 0.5))
    stride_hz = fps / (_STEPS_PER_STRIDE * best_lag)
    if 2 * stride_hz <= options.max_stride_hz and _is_stride_lag(x, best_lag):
        stride_hz *= 2  # the period holds two steps
    return float(r[best]), float(stride_hz)


def _is_stride_lag(x: np.ndarray, lag: float) -> bool:
    """Whether a periodic leg signal's period ``lag`` holds two steps, not one.

    Shifted by half a step the leg spread is in anti-phase (legs apart against legs together): the
    autocorrelation there is strongly negative (-0.5 to -0.96 in the renderings). Shifted by half a
    stride, that is one step, it is positive or, where near and far legs spread unequally, about zero
    (vtest.avi at 10 fps: -0.06 to 0.3).
    """
    half = lag / 2.0
    lo = int(np.floor(half))
    if lo < 1:
        return False
    r_lo, r_hi = _autocorrelation(x, lo), _autocorrelation(x, lo + 1)
    return bool(r_lo + (half - lo) * (r_hi - r_lo) > _ANTIPHASE_MAX)


def motion(boxes: np.ndarray, frames: np.ndarray, detected: np.ndarray, height: float
           ) -> tuple[float, str]:
    """Net travel (pixels, from a straight-line fit of the box's foot point) and facing direction.

    Facing is ``'left'``/``'right'`` when the travel is mostly along x, ``'toward'`` (down the image, the
    usual camera looking down) or ``'away'`` when mostly along y, ``'none'`` under 0.3 body heights.
    """
    if detected.sum() < 2 or height <= 0:
        return 0.0, "none"
    t = frames[detected].astype(float)
    foot_x = 0.5 * (boxes[detected, 0] + boxes[detected, 2])
    foot_y = boxes[detected, 3]
    span = t.max() - t.min()
    dx = np.polyfit(t, foot_x, 1)[0] * span
    dy = np.polyfit(t, foot_y, 1)[0] * span
    travel = float(np.hypot(dx, dy))
    if travel < _FACING_MIN_TRAVEL * height:
        return travel, "none"
    if abs(dx) >= abs(dy):
        return travel, "right" if dx > 0 else "left"
    return travel, "toward" if dy > 0 else "away"


def height_jitter(heights: np.ndarray, frames: np.ndarray) -> float:
    """Spread of the box height about its straight-line trend (perspective), as a share of its mean:
    a walker's box height only bobs (0.01-0.06 in the renderings); a box that jumps between body
    parts (a person standing and gesturing, fragments of the background) spreads 0.2-0.5."""
    if heights.size < 3 or heights.mean() <= 0:
        return 0.0
    t = frames.astype(float)
    trend = np.polyval(np.polyfit(t, heights, 1), t)
    return float(np.std(heights - trend) / heights.mean())


def walker_score(periodic: float, travel_heights: float, in_view_share: float, duration_s: float,
                 height_share: float, options: PeopleOptions) -> float:
    """The walker score in [0, 1]: weighted leg periodicity and travel, times the time in full view
    (duration times the in-view share) and the size share (``height_share``: mean height over the frame
    height)."""
    p = np.clip((periodic - options.periodicity_floor)
                / max(1e-9, options.periodicity_full - options.periodicity_floor), 0.0, 1.0)
    t = np.clip(travel_heights / options.travel_full, 0.0, 1.0)
    seen = np.clip(duration_s * np.clip(in_view_share, 0.0, 1.0) / options.duration_full_s, 0.0, 1.0)
    size = np.clip(height_share / max(1e-9, options.size_full_share), 0.0, 1.0)
    return float((options.weight_periodic * p + options.weight_travel * t) * seen * size)
