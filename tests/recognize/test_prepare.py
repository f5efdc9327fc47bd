"""prepare_series: a gappy joint that would cut the gap-free run short is dropped, not the frames."""

from __future__ import annotations

import numpy as np

from vid2gait import JOINT_NAMES, AngleSeries
from vid2gait.recognize import prepare_series


def _series(values: np.ndarray) -> AngleSeries:
    return AngleSeries(values=values, fps=30.0, joint_names=JOINT_NAMES)


def test_gappy_joint_dropped_for_a_long_run():
    t = np.arange(150) / 30.0
    vals = np.stack([np.sin(2 * np.pi * (t + k / 8)) for k in range(8)], axis=1)
    vals[::10, 1] = np.nan  # left elbow lost every 10th frame: 90 % observed, runs of 9 frames
    out = prepare_series(_series(vals))
    assert "left_elbow" not in out.joint_names and len(out.joint_names) == 7
    assert out.n_frames == 150  # without the drop the longest gap-free run is 9 frames


def test_gap_in_every_joint_keeps_the_joints():
    t = np.arange(150) / 30.0
    vals = np.stack([np.sin(2 * np.pi * (t + k / 8)) for k in range(8)], axis=1)
    vals[40:44] = np.nan  # every joint lost for 4 frames: dropping joints cannot help
    out = prepare_series(_series(vals))
    assert len(out.joint_names) == 8 and out.n_frames == 106


def test_a_few_missing_frames_keep_the_joint():
    t = np.arange(150) / 30.0
    vals = np.stack([np.sin(2 * np.pi * (t + k / 8)) for k in range(8)], axis=1)
    vals[70:75, 1] = np.nan  # as Bandai walk active_017: the run of 75 frames is half the take
    out = prepare_series(_series(vals))
    assert len(out.joint_names) == 8 and out.n_frames == 75


def test_two_joints_lost_together_are_dropped_together():
    t = np.arange(150) / 30.0
    vals = np.stack([np.sin(2 * np.pi * (t + k / 8)) for k in range(8)], axis=1)
    vals[::12, 0:2] = np.nan  # the far arm (shoulder and elbow) lost together every 12th frame
    out = prepare_series(_series(vals))
    assert out.joint_names == JOINT_NAMES[2:] and out.n_frames == 150
