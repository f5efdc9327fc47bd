"""The far arm on real human motion: committed CMU mocap clips rendered as stick figures and tracked.

Real arms swing less than the synthetic ones and hide behind the trunk for longer (often more than half
of each stride), and the two arms of one person do not swing alike; a bridge over such gaps was measured
up to 15-25 deg off (``scripts/bench_track_mocap.py``). Where the tracker reports the far arm (measured,
or bridged by a bridge that passed its validation, ``vid2gait.track._fill``) its error must stay small;
the rest is reported unknown (NaN).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES

synthetic = pytest.importorskip("vid2gait.synthetic")
mocap = pytest.importorskip("vid2gait.mocap")

_FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"


def _track(name: str, start: int, facing: str, seed: int):
    from vid2gait.track import track_video

    path = next(_FIXTURES.rglob(name))
    series = mocap.load_mocap(path).select(list(JOINT_NAMES))
    series = series.crop(start, series.n_frames)
    assert np.isfinite(series.values).all()
    video = synthetic.render_stick(series, facing=facing, rng=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # a lost frame is measured, not raised
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    far = "left" if facing == "right" else "right"
    cols = [JOINT_NAMES.index(f"{far}_shoulder"), JOINT_NAMES.index(f"{far}_elbow")]
    return res.angles.values[:, cols], video.truth.values[:, cols], res


# (clip, first frame, facing, renderer seed as in the bench, least fraction of frames reported)
_CASES = [
    ("09_06.amc", 0, "right", 2, 0.3),  # a 36-frame run, far arm hidden for 15 frames mid-clip
    ("09_06.amc", 0, "left", 2, 0.15),
    ("16_15.amc", 1, "right", 3, 0.0),  # a walk; frame 0 has missing joints
    ("16_15.amc", 1, "left", 3, 0.0),
]


@pytest.mark.parametrize(("name", "start", "facing", "seed", "min_reported"), _CASES)
def test_far_arm_where_reported_is_accurate(name, start, facing, seed, min_reported):
    est, truth, res = _track(name, start, facing, seed)
    shown = np.isfinite(est[:, 0])
    assert np.array_equal(shown, np.isfinite(est[:, 1]))  # a limb is reported whole or not at all
    assert shown.mean() >= min_reported
    rmse = np.degrees(np.sqrt(np.mean((est[shown] - truth[shown]) ** 2, axis=0)))
    # measured (shoulder / elbow): 09_06 right 0.1 / 0.0 deg in 33 % of the frames, left 0.0 / 0.6 in
    # 19 % (before the bridges were validated, its 15-frame gap was bridged by a spline: 14.7 / 5.0 and
    # 11.4 / 11.8 deg in 78-81 % of the frames). 16_15: the far arm is hidden from frame 1 on and never
    # re-acquired, so it is reported in the keypoint frame only (0.0 / 0.0 deg, 1 %); once the tracker
    # re-acquires it, this checks its bridges too
    assert np.all(rmse <= 3.0), rmse
