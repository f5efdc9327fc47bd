"""The silhouette check of tracked limbs (``vid2gait.track._silcheck``): quiet on good tracks, flags a limb
posed wrong, declares itself not applicable where the background moves, catches a real failure."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from vid2gait.keypoints import Keypoints
from vid2gait.synthetic import render_gait
from vid2gait.track import track_video
from vid2gait.track._shared import LIMBS
from vid2gait.track.post._silcheck import SilhouetteCheck, _two_of_three, limb_misfit


def _track(frames: np.ndarray, keypoints: np.ndarray, facing: str, fps: float, check: bool = False):
    """The tracker's result, without its own silhouette check unless ``check`` (the raw track to judge)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return track_video(frames, init=Keypoints(points=keypoints, frame=0, facing=facing), fps=fps,
                           silhouette_check=check)


@pytest.fixture(scope="module", params=["walk", "run"])
def clean(request):
    v = render_gait(request.param, 120, rng=3)
    return v, _track(v.frames, v.keypoints[0], v.facing, v.fps)


def _limb_errors(values: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(n, 4) the larger absolute error (degrees) of each limb's two joints (NaN where unknown)."""
    err = np.abs(np.degrees(values - truth))
    return np.stack([np.maximum(err[:, a], err[:, b]) for a, b, _ in LIMBS], axis=1)


def test_clean_track_is_not_flagged(clean):
    v, res = clean
    check = limb_misfit(v.frames, res)
    assert isinstance(check, SilhouetteCheck)
    assert check.applies, check.reason
    assert check.misfit.shape == check.on_foreground.shape == (res.n_frames, 4)
    judged = np.isfinite(check.on_foreground)
    assert judged.mean() > 0.6  # measured 0.82 / 0.91 (walk / run; the far arm is often hidden)
    assert check.misfit.mean() <= 0.01  # measured 0 (walk and run, seed 3)
    # the good limbs' rendered core lies on the foreground
    assert np.nanmedian(check.on_foreground) >= 0.99  # measured 1.0
    assert not check.joint_misfit().any()


@pytest.mark.parametrize(("joint", "limb"), [(7, 3), (3, 1)])  # right (near) knee, left (far) knee
def test_corrupted_knee_is_flagged_there_only(clean, joint, limb):
    v, res = clean
    values = res.angles.values.copy()
    values[40:61, joint] += math.radians(35.0)
    bad = replace(res, angles=replace(res.angles, values=values))
    check = limb_misfit(v.frames, bad)
    assert check.applies
    assert check.misfit[40:61, limb].mean() >= 0.75  # measured 1.0 near, 0.90 / 1.0 far (walk / run)
    outside = np.ones(res.n_frames, dtype=bool)
    outside[39:62] = False  # the two-of-three rule may reach one frame beyond the range
    assert not check.misfit[outside].any()  # measured: none
    assert not np.delete(check.misfit, limb, axis=1).any()  # measured: none
    joints = check.joint_misfit()
    j1, j2, _ = LIMBS[limb]
    assert np.array_equal(joints[:, j1], check.misfit[:, limb])
    assert np.array_equal(joints[:, j2], joints[:, j1])


def _moving_background(shift: str) -> tuple[np.ndarray, object]:
    import cv2

    v = render_gait("walk", 90, rng=1, background="texture")
    rng = np.random.default_rng(5)
    h, w = v.frames.shape[1:3]
    out = np.empty_like(v.frames)
    for i, f in enumerate(v.frames):
        d = rng.uniform(-3.0, 3.0, 2) if shift == "shake" else np.array([float(2 * i % 40), 0.0])
        M = np.array([[1.0, 0.0, d[0]], [0.0, 1.0, d[1]]])
        out[i] = cv2.warpAffine(f, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return out, v


@pytest.mark.parametrize("shift", ["shake", "scroll"])
def test_not_applicable_where_the_background_moves(shift):
    frames, v = _moving_background(shift)
    res = _track(frames, v.keypoints[0], v.facing, v.fps)
    check = limb_misfit(frames, res)
    assert not check.applies
    assert check.reason
    assert not check.misfit.any()
    if shift == "shake":  # +-3 px: measured median shift 2.0 px against the background model (limit 1)
        assert check.stats["shift_px"] > 1.3
    else:  # scrolling by up to 38 px: measured peak 0.04 (limit 0.3)
        assert check.stats["registration"] < 0.15


def test_static_textured_background_applies():
    v = render_gait("walk", 60, rng=1, background="texture")
    res = _track(v.frames, v.keypoints[0], v.facing, v.fps)
    check = limb_misfit(v.frames, res)
    assert check.applies, check.reason
    assert check.stats["shift_px"] < 0.3  # measured 0.05
    assert check.stats["registration"] > 0.6  # measured 0.78
    err = _limb_errors(res.angles.values, v.truth.values)
    good = err <= 3.0
    assert (check.misfit & good).sum() <= 0.01 * good.sum()  # measured 0
    # what it flags is wrong: measured 18 frames of the far arm, 47-134 deg off (a real tracking failure)
    assert np.all(err[check.misfit] > 10.0)


def test_motion_blurred_run_failures_are_caught():
    # the robustness bench's motion_blur case (a 1/30 s shutter: three renderings at 90 fps averaged), seed 3
    n = 150
    v = render_gait("run", 3 * n, fps=90.0, rng=3)
    frames = np.clip(v.frames.reshape(n, 3, *v.frames.shape[1:]).astype(np.float32).mean(axis=1) + 0.5,
                     0, 255).astype(np.uint8)
    truth = v.truth.values.reshape(n, 3, -1).mean(axis=1)
    res = _track(frames, v.keypoints[1], v.facing, 30.0)
    check = limb_misfit(frames, res)
    assert check.applies, check.reason
    err = _limb_errors(res.angles.values, truth)
    bad, good = err > 10.0, err <= 3.0
    assert bad.sum() >= 40  # measured 80 limb-frames more than 10 deg off (the left leg mostly)
    assert (check.misfit & bad).sum() / bad.sum() >= 0.55  # measured 0.72
    assert (check.misfit & good).sum() / good.sum() <= 0.01  # measured 0.002
    # track_video does the same by default: those limbs are reported unknown (NaN), the rest kept
    checked = _track(frames, v.keypoints[1], v.facing, 30.0, check=True)
    info = checked.info["silhouette_check"]
    assert info["applies"] and sum(info["misfit_frames"].values()) == int(check.misfit.sum())
    joints = check.joint_misfit() & np.isfinite(res.angles.values)
    assert np.isnan(checked.angles.values[joints]).all()
    np.testing.assert_array_equal(checked.angles.values[~joints], res.angles.values[~joints])
    # and each blanked limb takes a quarter off its frame's confidence
    blanked = (check.misfit & np.isfinite(res.angles.values[:, [a for a, _, _ in LIMBS]])).sum(axis=1)
    np.testing.assert_allclose(checked.angles.confidence, res.angles.confidence * (1 - 0.25 * blanked))
    assert blanked.max() >= 1


def test_two_of_three():
    raw = np.array([[1, 0, 1, 1, 0, 0, 1, 1, 1, 0]], dtype=bool).T
    expected = [False, False, True, True, False, False, True, True, True, False]
    assert _two_of_three(raw)[:, 0].tolist() == expected


def test_no_skeleton_decides_nothing(clean):
    v, res = clean
    info = dict(res.info, skeleton=None)
    check = limb_misfit(v.frames, replace(res, info=info))
    assert not check.applies and not check.misfit.any()


def test_shadow_under_the_feet_is_not_a_misfit(monkeypatch):
    # a static camera's scene often has the person's shadow on the ground: foreground no limb covers
    import cv2

    from vid2gait.conventions import KEYPOINT_NAMES
    from vid2gait.track.post import _silcheck

    v = render_gait("run", 150, rng=1)
    frames = v.frames.copy()
    ankles = [KEYPOINT_NAMES.index("left_ankle"), KEYPOINT_NAMES.index("right_ankle")]
    ground = int(np.nanmax(v.keypoints[:, ankles, 1])) + 4
    for t in range(len(frames)):
        m = np.zeros(frames.shape[1:3], np.uint8)
        cv2.ellipse(m, (int(v.keypoints[t, ankles, 0].mean()), ground), (35, 5), 0, 0, 360, 1, -1)
        on_ground = (m > 0) & np.all(frames[t] == frames[t][:1, :1], axis=-1)  # the plain background
        f = frames[t].astype(np.float32)
        f[on_ground] *= 0.6
        frames[t] = f.astype(np.uint8)
    res = _track(frames, v.keypoints[0], v.facing, v.fps)
    err = _limb_errors(res.angles.values, v.truth.values)
    good = err <= 3.0
    assert good[:, [1, 3]].mean() > 0.95  # the shadow does not disturb the tracker (legs 0.04-0.28 deg)
    check = limb_misfit(frames, res)
    assert check.applies, check.reason
    assert (check.misfit & good).sum() <= 0.01 * good.sum()  # measured 0
    # without the ground rule the shadow is uncovered foreground: measured 200 limb-frames flagged
    monkeypatch.setattr(_silcheck, "_ground_row", lambda *args: math.nan)
    assert limb_misfit(frames, res).misfit.sum() >= 50
