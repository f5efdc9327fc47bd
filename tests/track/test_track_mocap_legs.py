"""Legs and near arm on real human motion: a CMU mocap walk rendered as a stick figure and tracked.

Real swings end with a fast knee extension (~7 deg per frame) that the synthetic gaits do not have; a
tracker that trusts its constant-velocity prediction there lags by up to 9 deg
(``scripts/bench_track_mocap.py`` prints the same figure over every mocap file found).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES

synthetic = pytest.importorskip("vid2gait.synthetic")
mocap = pytest.importorskip("vid2gait.mocap")

_WALK = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"


@pytest.mark.slow
@pytest.mark.parametrize(("facing", "seed"), [("right", 1), ("left", 2)])
def test_mocap_walk_legs_and_near_arm(facing, seed):
    from vid2gait.track import track_video

    series = mocap.load_mocap(_WALK).select(list(JOINT_NAMES))
    series = series.crop(1, series.n_frames)  # frame 0 has missing joints
    video = synthetic.render_stick(series, facing=facing, rng=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # a lost frame is measured, not raised
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    assert not res.lost.any()
    far = "left" if facing == "right" else "right"
    six = [j for j, n in enumerate(JOINT_NAMES) if not n.startswith((f"{far}_shoulder", f"{far}_elbow"))]
    assert np.isfinite(res.angles.values[:, six]).all()
    err = np.degrees(res.angles.values[:, six] - video.truth.values[:, six])
    rmse = np.sqrt(np.mean(err ** 2, axis=0))
    # measured: largest of the six 0.52 (right, seed 1: the far knee) and 0.08 deg (left, seed 2);
    # skipping the coarse level when the prediction looked right gave 2.09 and 2.57 deg (near knee)
    assert rmse.max() <= 1.0, dict(zip([JOINT_NAMES[j] for j in six], rmse.round(2)))
