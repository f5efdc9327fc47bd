"""The real walker's legs (issue 14 on real footage): her legs marked by hand on vtest.avi
(fixtures/people/vtest_walker_legs.json) state their own error, the comparison with them
(vid2gait.evaluate._legmarks) tells misfit from swaps, a cast shadow is told from a dark garment
(track/post/_shadow.py), and on the 85-frame crop (fixtures/people/vtest_walker.mp4) the tracker shows
almost no leg that is more than 20 deg off her marked leg (the silhouette check, judged near her, reports
them unknown)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.evaluate._legmarks import CONFIDENTLY_WRONG_DEG, leg_agreement, segment_angle
from vid2gait.track import TrackOptions, track_video
from vid2gait.track.post._shadow import shadow_mask

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "people"
CROP_FRAME, CROP_X, CROP_Y = 480, 60, 150  # the crop's origin in vtest.avi (fixtures/people/README.md)
_K = {k: i for i, k in enumerate(KEYPOINT_NAMES)}


@pytest.fixture(scope="module")
def legs() -> dict:
    return json.loads((FIXTURES / "vtest_walker_legs.json").read_text())


def _as_keypoints(legs: dict, first: int, n: int, swap: range = range(0)) -> np.ndarray:
    """The marks as a track's keypoints: chain leg A on the left (near) side, B on the right, swapped in
    the frames ``swap``."""
    kp = np.full((n, len(KEYPOINT_NAMES), 2), np.nan)
    for f, mark in legs["frames"].items():
        u = int(f) - first
        kp[u, _K["pelvis"]] = mark["hip"]
        for leg in mark["legs"].values():
            if leg["knee"] is None:
                continue
            side = "left" if leg["id"].endswith("A") else "right"
            if int(f) in swap:
                side = "right" if side == "left" else "left"
            kp[u, _K[f"{side}_hip"]], kp[u, _K[f"{side}_knee"]] = mark["hip"], leg["knee"]
            kp[u, _K[f"{side}_ankle"]] = leg["ankle"]
    return kp


def test_the_leg_marks_state_their_own_error(legs):
    """The repeat marking's spread, recomputed from the file, is the one the file states."""
    px, thigh, shank = [], [], []
    for f, again in legs["repeat"]["frames"].items():
        mark = legs["frames"][f]
        for role in ("front", "back"):
            a, b = mark["legs"][role], again[role]
            px += [math.dist(a[j], b[j]) for j in ("knee", "ankle")]
            thigh.append(segment_angle(mark["hip"], a["knee"]) - segment_angle(mark["hip"], b["knee"]))
            shank.append(segment_angle(a["knee"], a["ankle"]) - segment_angle(b["knee"], b["ankle"]))
    err = legs["marking_error"]
    assert len(legs["repeat"]["frames"]) >= 5 and len(legs["frames"]) == 23
    assert np.sqrt(np.mean(np.square(px))) == pytest.approx(err["points_px"]["rms"], abs=0.01)
    assert np.sqrt(np.mean(np.square(thigh))) == pytest.approx(err["thigh_deg"]["rms"], abs=0.05)
    assert np.sqrt(np.mean(np.square(shank))) == pytest.approx(err["shank_deg"]["rms"], abs=0.05)
    # the 20-deg line of a confidently wrong leg is well beyond the marks' own worst spread (9-10 deg)
    assert max(err["thigh_deg"]["max"], err["shank_deg"]["max"]) < CONFIDENTLY_WRONG_DEG / 2


def test_the_comparison_tells_misfit_from_swaps(legs):
    n = 140
    conf = np.ones(n)
    exact = leg_agreement(_as_keypoints(legs, 440, n), conf, legs, 440, "left")
    assert exact is not None and exact.frames == 23
    assert exact.confidently_wrong == 0 and exact.swaps.startswith("0/")
    assert exact.legs["near"]["chain"]["thigh_rmse"] == 0 and exact.legs["far"]["chain"]["shank_rmse"] == 0
    # the legs' labels swapped over 500-512 (3 marked frames): no misfit with either labelling, 3 swaps
    swapped = leg_agreement(_as_keypoints(legs, 440, n, range(500, 513)), conf, legs, 440, "left")
    assert swapped.legs["near"]["either"]["thigh_rmse"] == 0 and swapped.confidently_wrong == 0
    assert swapped.swaps.startswith("3/") and swapped.legs["near"]["chain"]["thigh_rmse"] > 5
    # a near shank turned 30 deg about its knee is confidently wrong in every frame it is marked
    kp = _as_keypoints(legs, 440, n)
    knee, ankle = kp[:, _K["left_knee"]], kp[:, _K["left_ankle"]]
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    d = ankle - knee
    kp[:, _K["left_ankle"]] = knee + np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    bent = leg_agreement(kp, conf, legs, 440, "left")
    assert bent.legs["near"]["either"]["wrong"] >= 0.9 and bent.legs["far"]["either"]["wrong"] == 0
    # unreported frames are not compared
    assert leg_agreement(kp, np.zeros(n), legs, 440, "left").reported_leg_frames == 0
    with pytest.raises(ValueError, match="facing"):
        leg_agreement(kp, conf, legs, 440, "up")


def test_a_cast_shadow_is_told_from_a_dark_garment():
    rng = np.random.default_rng(0)
    background = np.clip(150 + rng.normal(0, 8, (40, 60, 3)), 0, 255).astype(np.float32)
    colour = background.copy()
    colour[5:15, 5:25] *= 0.85  # a soft shadow: the background dimmed, its colour kept
    colour[20:35, 5:25] = (70, 45, 35)  # dark jeans (BGR) on pale paving: alpha ~0.3
    colour[20:35, 35:55] = background[20:35, 35:55] * (1.0, 0.7, 0.7)  # a colour change, not dimming
    foreground = np.zeros((40, 60), bool)
    foreground[5:15, 5:25] = foreground[20:35, 5:25] = foreground[20:35, 35:55] = True
    shadow = shadow_mask(colour, background, foreground)
    assert shadow[5:15, 5:25].mean() > 0.95
    assert not shadow[20:35, 5:25].any() and shadow[20:35, 35:55].mean() < 0.05
    assert not shadow[~foreground].any()


@pytest.mark.slow
def test_the_real_walkers_legs_shown_are_seldom_confidently_wrong(legs):
    """Automatic initialisation on the crop (frames 480-565: 14 marked frames, 28 leg-frames)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(FIXTURES / "vtest_walker.mp4", options=TrackOptions())
    check = res.info["silhouette_check"]
    # judged near her, the check applies despite the other pedestrians (over the whole frame: far share
    # 0.31, not applicable)
    assert check["applies"], check["reason"]
    got = leg_agreement(res.keypoints, res.angles.confidence, legs, CROP_FRAME, res.angles.facing,
                        (CROP_X, CROP_Y))
    assert got is not None and got.marked_leg_frames == 28
    # measured: 1 leg-frame shown, 27 deg / 50 deg off (without the check near her: 16 shown, all wrong)
    assert got.wrong_leg_frames <= 3
