"""Is a tracked angle series a gait at all? A verdict (ok, suspect, failed) with its reasons.

A tracker that slid off the person still writes numbers. Before they are modelled, the series is judged
against what a human gait is, measured on real motion capture (CMU and Bandai Namco walks and runs, 148
clips; ``docs/benchmarks_real.md``): joint angles within the human ranges, leg motion that repeats at a
stride frequency, no angle winding at a constant rate, the person facing the way they travel, and enough
tracked frames to model. Each limit below names the measure behind it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..series import AngleSeries

__all__ = ["GaitVerdict", "judge_gait", "HUMAN_RANGES_DEG"]

#: Joint ranges (degrees) of a gait: the mocap's extremes (hip -40..84, knee -1..140, shoulder -76..69,
#: elbow 0..160 over the 148 clips) widened by 20 deg for tracking error and gaits not in the set.
HUMAN_RANGES_DEG: dict[str, tuple[float, float]] = {
    "hip": (-60.0, 105.0), "knee": (-20.0, 160.0), "shoulder": (-95.0, 90.0), "elbow": (-20.0, 180.0)}
#: share of tracked frames with a joint outside HUMAN_RANGES_DEG above which the series is suspect
#: (a tracking error spike may leave the range for a frame or two; the mocap never does)
_OUT_OF_RANGE_SHARE = 0.05
#: below this share of frames with both legs tracked the clip failed; below the second (half: the model
#: sees less of the gait than it misses) it is suspect. Honest gaps, a far leg unknown where it crosses
#: behind the near one, are not suspect themselves (the cluttered run fixture: 62 %)
_FAILED_TRACKED_SHARE, _SUSPECT_TRACKED_SHARE = 0.3, 0.5
#: stride frequencies of a gait, Hz: the mocap's 0.78-1.77 widened to slow walks and sprints
_STRIDE_BAND_HZ = (0.5, 2.5)
#: the shortest tracked run (seconds) that is judged and modelled: one stride at 1 Hz; a shorter run holds
#: no whole gait cycle (the shortest mocap clip, a 0.8 s run, would fail: it is a fragment)
_MIN_RUN_SECONDS = 1.0
#: periodicity: the autocorrelation of the hip angles at one stride. Mocap walks and runs (151 clips or
#: 10-s windows): 0.72-0.99, median 0.97; white noise -0.01; suspect below this
_MIN_PERIODICITY = 0.3
#: drift: the share of an angle's variance that a straight line in time explains. Mocap: at most 0.22;
#: a tracker winding at 3 deg/s under a 10-deg swing for 10 s: 0.63
_MAX_TREND_R2 = 0.5
#: travel against the facing direction counts only beyond this many body heights (walking in place,
#: on a treadmill, does not travel); body height ~ 4.6 thigh lengths (the default skeleton)
_MIN_TRAVEL_HEIGHTS, _HEIGHT_PER_SCALE = 1.0, 4.6


@dataclass(frozen=True)
class GaitVerdict:
    """``status`` 'ok', 'suspect' (modelled, flagged) or 'failed' (not a gait: not modelled)."""

    status: str
    reasons: tuple[str, ...] = ()
    measures: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"status": self.status, "reasons": list(self.reasons), "measures": dict(self.measures)}


def _joint_kind(name: str) -> str:
    return name.rsplit("_", 1)[-1]


def _longest_run(ok: np.ndarray) -> tuple[int, int]:
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if not len(starts):
        return 0, 0
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


def _periodicity(hips: np.ndarray, fps: float, stride_hz: float) -> float:
    """Mean autocorrelation of the hip angles at one stride period (1: a perfect repeat)."""
    lag = int(round(fps / stride_hz))
    if lag < 1 or lag >= len(hips) - 4:
        return math.nan
    x = hips - hips.mean(axis=0)
    num = (x[:-lag] * x[lag:]).sum(axis=0)
    den = np.sqrt((x[:-lag] ** 2).sum(axis=0) * (x[lag:] ** 2).sum(axis=0))
    return float(np.mean(num / np.maximum(den, 1e-12)))


def _trend_r2(x: np.ndarray) -> float:
    """The largest share of an angle's variance that a straight line in time explains."""
    t = np.arange(len(x), dtype=float)
    t -= t.mean()
    xc = x - x.mean(axis=0)
    slope = (t[:, None] * xc).sum(axis=0) / (t ** 2).sum()
    var = (xc ** 2).sum(axis=0)
    r2 = (slope ** 2 * (t ** 2).sum()) / np.maximum(var, 1e-12)
    return float(r2.max())


def _travel_against_facing(series: AngleSeries, ok: np.ndarray) -> float:
    """Travel along x against the facing direction, in body heights (positive: against)."""
    if series.root is None or ok.sum() < 2:
        return 0.0
    root = np.asarray(series.root, float)[ok]
    x, scale = root[:, 0], np.nanmedian(root[:, 3])
    if not (math.isfinite(scale) and scale > 0):
        return 0.0
    travel = (x[-1] - x[0]) / (scale * _HEIGHT_PER_SCALE)
    return float(-travel if series.facing == "right" else travel)


def judge_gait(series: AngleSeries) -> GaitVerdict:
    """Judge a tracked series (NaN where unknown) against human gaits; see the module's limits."""
    names = list(series.joint_names)
    legs = [i for i, n in enumerate(names) if _joint_kind(n) in ("hip", "knee")]
    hips = [i for i, n in enumerate(names) if _joint_kind(n) == "hip"]
    if not hips:
        return GaitVerdict("failed", ("no hip angles to judge a gait by",))
    v = np.degrees(np.asarray(series.values, float))
    ok = np.isfinite(v[:, legs]).all(axis=1)
    share = float(ok.mean()) if len(ok) else 0.0
    measures: dict = {"tracked_share": round(share, 3)}
    failed, suspect = [], []
    if share < _FAILED_TRACKED_SHARE:
        failed.append(f"both legs tracked in only {100 * share:.0f} % of the frames")
    elif share < _SUSPECT_TRACKED_SHARE:
        suspect.append(f"both legs tracked in only {100 * share:.0f} % of the frames")
    a, b = _longest_run(ok)
    min_len = _MIN_RUN_SECONDS * series.fps
    measures["longest_run_frames"] = b - a
    if b - a < min_len:
        failed.append(f"the longest tracked run is {b - a} frames; {min_len:.0f} "
                      f"({_MIN_RUN_SECONDS:g} s) are needed to judge a gait")
    out = 0
    for i, n in enumerate(names):
        lo, hi = HUMAN_RANGES_DEG.get(_joint_kind(n), (-360.0, 360.0))
        col = v[ok, i]
        out += int(np.sum((col < lo) | (col > hi)))
    out_share = out / max(ok.sum(), 1)
    measures["out_of_range_share"] = round(float(out_share), 4)
    if out_share > _OUT_OF_RANGE_SHARE:
        suspect.append(f"{100 * out_share:.0f} % of the tracked frames have a joint outside human ranges")
    if b - a >= min_len:
        _judge_run(series, v[a:b], hips, legs, measures, suspect)
    against = _travel_against_facing(series, ok)
    measures["travel_against_facing_heights"] = round(against, 2)
    if against > _MIN_TRAVEL_HEIGHTS:
        suspect.append(f"travels {against:.1f} body heights against its facing ({series.facing})")
    status = "failed" if failed else "suspect" if suspect else "ok"
    return GaitVerdict(status, tuple(failed + suspect), measures)


def _judge_run(series: AngleSeries, run: np.ndarray, hips: list[int], legs: list[int], measures: dict,
               suspect: list[str]) -> None:
    """The stride, periodicity and drift checks on the longest tracked run (degrees), in place."""
    from ._stats import stride_frequency

    part = AngleSeries(values=np.radians(run[:, legs]), fps=series.fps,
                       joint_names=tuple(series.joint_names[i] for i in legs))
    stride = float(stride_frequency(part, band=(0.2, min(4.0, series.fps / 2))).frequency_hz)
    measures["stride_hz"] = round(stride, 3)
    if not _STRIDE_BAND_HZ[0] <= stride <= _STRIDE_BAND_HZ[1]:
        suspect.append(f"stride frequency {stride:.2f} Hz is outside a gait's "
                       f"{_STRIDE_BAND_HZ[0]}-{_STRIDE_BAND_HZ[1]} Hz")
    periodicity = _periodicity(run[:, hips], series.fps, stride)
    measures["periodicity"] = round(periodicity, 3) if math.isfinite(periodicity) else None
    if math.isfinite(periodicity) and periodicity < _MIN_PERIODICITY:
        suspect.append(f"the hips do not repeat from stride to stride (autocorrelation {periodicity:.2f})")
    r2 = _trend_r2(run[:, legs])
    measures["trend_r2"] = round(r2, 3)
    if r2 > _MAX_TREND_R2:
        suspect.append(f"a joint angle drifts at a constant rate ({100 * r2:.0f} % of its variance)")
