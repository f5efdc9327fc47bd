"""A walker on the spot (a treadmill walker) tracked from keypoints: the render-person CMU 16_15 walk with
its travel removed. Their still head and trunk are part of the clip's background, so the people finder's
boxes hold the moving legs alone and the foreground silhouettes miss the trunk; the person's boxes must
not judge the model off them (the loss rule's head test re-acquired this clip 13 times and lost 100 of
118 frames) and the calibration passes must not fit the model to the silhouettes (legs RMSE 39 deg).
Truth: the renderer's joint angles."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.keypoints import Keypoints
from vid2gait.synthetic.person import render_person
from vid2gait.track import track_video
from vid2gait.track.init._start import MIN_TRUNK_ON_FOREGROUND, trunk_on_foreground

_CMU_WALK = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"
_LEGS = [2, 3, 6, 7]  # hips and knees, both sides (JOINT_NAMES order)
_FRAMES = 75  # over one calibration window (45 frames) and two strides: 2 re-acquisitions before the fix


@pytest.fixture(scope="module")
def on_the_spot():
    video = render_person(_CMU_WALK, size=(320, 240), facing="right", n_frames=_FRAMES, gait="walk", rng=0,
                          in_place=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (a lost frame is asserted on, not raised)
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    return video, res


def test_the_trunk_axis_share_on_a_mask():
    mask = np.zeros((100, 60), bool)
    kp = Keypoints(np.tile([30.0, 50.0], (15, 1)), frame=0, facing="right")
    kp.points[2], kp.points[1] = (30.0, 80.0), (30.0, 20.0)  # pelvis, neck
    mask[50:, :] = True  # the lower half of the axis on the foreground
    assert trunk_on_foreground(mask, kp) == pytest.approx(0.52, abs=0.05)
    kp.points[1] = (30.0, -40.0)  # the neck out of the frame: those samples count as off
    assert trunk_on_foreground(mask, kp) < 0.3


@pytest.mark.slow
def test_a_walker_on_the_spot_is_held_from_keypoints(on_the_spot):
    video, res = on_the_spot
    person = res.info["person"]
    assert person["finding"] and person["box_bounds"] is False and person["in_background"], person
    assert res.info["reinit"] == 0, res.info["reinit"]
    assert int(res.lost.sum()) <= 2, int(res.lost.sum())
    err = np.degrees(res.angles.values[:, _LEGS] - video.truth.values[:, _LEGS])
    reported = np.isfinite(err).mean()
    legs = float(np.sqrt(np.nanmean(err**2)))
    assert reported >= 0.9, reported  # (measured 1.0)
    assert legs <= 6.0, legs  # (measured 3.5 deg; 39 deg with the calibration passes, 27 before the fix)
    # the calibration was not run: the silhouettes do not hold the trunk
    refinement = res.info["init_refinement"] or []
    assert not any(r.get("kept") for r in refinement), refinement
    assert any("part of the clip's background" in str(r.get("failed", "")) for r in refinement), refinement


def test_the_calibration_gate_separates_on_the_spot_from_across():
    from vid2gait.track.foreground import Silhouettes

    shares = {}
    for in_place in (True, False):
        video = render_person(_CMU_WALK, size=(160, 120), facing="right", n_frames=30, gait="walk", rng=0,
                              in_place=in_place, codec=None)
        sil = Silhouettes(video.frames, (160, 120))
        shares[in_place] = trunk_on_foreground(sil.mask(0), video.keypoints_at(0))
    assert shares[True] < MIN_TRUNK_ON_FOREGROUND <= shares[False], shares
