"""judge_gait: real mocap gaits pass; garbage a tracker might write (noise, drift, wrong facing, too few
frames, impossible angles) is flagged with its reason."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES
from vid2gait.evaluate import judge_gait
from vid2gait.mocap import load_mocap
from vid2gait.series import AngleSeries

CMU = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"


@pytest.fixture(scope="module")
def walk() -> AngleSeries:
    """A real walk (CMU 16_15, 30 Hz) with a root travelling the way it faces."""
    s = load_mocap(CMU / "subject16" / "16_15.amc")
    n = s.n_frames
    x = np.linspace(100.0, 100.0 + 3 * 4.6 * 40.0, n)  # three body heights at scale 40 px
    x = x if s.facing == "right" else x[::-1]
    root = np.c_[x, np.full(n, 200.0), np.zeros(n), np.full(n, 40.0)]
    return replace(s, root=root)


def test_real_walk_is_ok(walk):
    v = judge_gait(walk)
    assert v.status == "ok", v.reasons
    assert 0.7 <= v.measures["stride_hz"] <= 1.3
    assert v.measures["periodicity"] > 0.7


def test_noise_is_not_periodic(walk):
    rng = np.random.default_rng(0)
    v = judge_gait(replace(walk, values=np.radians(rng.normal(20, 10, walk.values.shape))))
    assert v.status == "suspect"
    assert any("repeat" in r for r in v.reasons)


def test_constant_rate_drift_is_flagged(walk):
    t = np.arange(walk.n_frames)[:, None] / walk.fps
    drift = walk.values + np.radians(20.0) * t  # 20 deg/s winding: 80 deg over the 4-s clip
    v = judge_gait(replace(walk, values=drift))
    assert any("drifts" in r for r in v.reasons), v.to_dict()


def test_travel_against_facing_is_flagged(walk):
    other = "left" if walk.facing == "right" else "right"
    v = judge_gait(replace(walk, facing=other))
    assert v.status == "suspect"
    assert v.measures["travel_against_facing_heights"] == pytest.approx(3.0, abs=0.05)


def test_few_tracked_frames_fail(walk):
    vals = walk.values.copy()
    keep = np.zeros(walk.n_frames, bool)
    keep[::5] = True  # isolated frames: no run long enough
    vals[~keep] = np.nan
    v = judge_gait(replace(walk, values=vals))
    assert v.status == "failed"
    assert v.measures["tracked_share"] == pytest.approx(keep.mean(), abs=1e-3)


def test_hips_at_120_deg_are_outside_human_ranges(walk):
    vals = walk.values.copy()
    hips = [JOINT_NAMES.index("left_hip"), JOINT_NAMES.index("right_hip")]
    vals[:, hips] += np.radians(100.0)
    v = judge_gait(replace(walk, values=vals))
    assert v.status == "suspect"
    assert v.measures["out_of_range_share"] > 0.5


def test_series_without_hips_fails():
    s = AngleSeries(values=np.zeros((60, 1)), fps=30.0, joint_names=("left_knee",))
    assert judge_gait(s).status == "failed"
