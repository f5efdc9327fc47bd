"""Automatic initialisation (no keypoints given) against the renderer's ground truth.

Distances are in units of the thigh length (the renderer's ``truth.root[:, 3]`` pixels per unit), so the
tolerances do not depend on the frame size.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES, KEYPOINT_NAMES
from vid2gait.errors import InputShapeError, SequenceTooShortError, TrackingError
from vid2gait.track.init._auto import auto_init, fit_auto_init

synthetic = pytest.importorskip("vid2gait.synthetic")

_MIRROR = [KEYPOINT_NAMES.index(n.replace("left", "@").replace("right", "left").replace("@", "right"))
           for n in KEYPOINT_NAMES]
_LEG_POINTS = [KEYPOINT_NAMES.index(f"{s}_{j}") for s in ("left", "right") for j in ("knee", "ankle")]
_LEG_JOINTS = [JOINT_NAMES.index(f"{s}_{j}") for s in ("left", "right") for j in ("hip", "knee")]


def _errors(points, truth, scale):
    """Per-keypoint distance (thigh lengths) and whether the legs fit the mirrored truth better."""
    err = np.linalg.norm(points - truth, axis=1) / scale
    mirrored = np.linalg.norm(points - truth[_MIRROR], axis=1) / scale
    return err, bool(mirrored[_LEG_POINTS].mean() < err[_LEG_POINTS].mean())


def _check(result, video, *, median_tol=0.1, angle_tol=5.0, leg_tol=6.0):
    kp = result.keypoints
    f = kp.frame
    assert kp.facing == video.facing
    err, swapped = _errors(kp.points, video.keypoints[f], video.truth.root[f, 3])
    assert not swapped, "left and right legs are swapped"
    assert np.median(err) <= median_tol, err
    ang = np.degrees([result.angles[k] - video.truth.values[f, j] for j, k in enumerate(JOINT_NAMES)])
    far = "left" if video.facing == "right" else "right"
    seen = [j for j, k in enumerate(JOINT_NAMES) if not k.startswith((f"{far}_shoulder", f"{far}_elbow"))]
    assert np.sqrt(np.mean(ang[seen] ** 2)) <= angle_tol, dict(zip(JOINT_NAMES, np.round(ang, 1)))
    assert np.abs(ang[_LEG_JOINTS]).max() <= leg_tol, dict(zip(JOINT_NAMES, np.round(ang, 1)))
    return err, ang


@pytest.mark.parametrize(
    ("gait", "facing", "background", "seed"),
    [
        ("walk", "right", "texture", 301),
        ("walk", "left", "plain", 302),
        ("walk", "right", "clutter", 303),
        ("run", "left", "texture", 304),
        ("run", "right", "plain", 305),
        ("run", "left", "clutter", 306),
    ],
)
def test_side_view_matches_truth(gait, facing, background, seed):
    video = synthetic.render_gait(gait, 40, rng=seed, size=(320, 240), facing=facing, background=background)
    result = fit_auto_init(video.frames)
    assert result.keypoints.frame < 10  # an early frame, as the tracker expects
    # Tolerances: the median keypoint within 0.1 thigh length (4.6 px here; the brief's target); the six
    # angles other than the far arm's within 5 deg RMS (the far arm is mostly hidden behind the trunk:
    # its angles are the model's guess, not checked) and the legs' four angles within 6 deg each
    # (measured on 24 other seeds: RMS < 3 deg but for one at 4.4, legs < 5 deg).
    _check(result, video)
    assert result.side_margin > 0.1  # near and far shades differ: the side choice has evidence


def test_same_shade_keeps_sides_from_occlusion():
    # With near and far limbs in one colour, the near thigh and arm still cover the trunk: measured
    # correct on 6 of 6 seeds; tolerance as above.
    video = synthetic.render_gait("walk", 40, rng=311, facing="left", same_shade=True)
    _check(fit_auto_init(video.frames), video)


def test_large_frames_in_input_pixels():
    video = synthetic.render_gait("walk", 40, rng=312, size=(640, 480), background="texture")
    result = fit_auto_init(video.frames)
    _check(result, video)  # keypoints are in the input's pixels: 0.1 unit is 9 px at this size
    f = result.keypoints.frame
    assert result.scale == pytest.approx(video.truth.root[f, 3], rel=0.05)


def test_grey_frames_fit_up_to_sides():
    # Grey frames: the figure is found and fitted as in colour, but the side cues are weaker (in grey the
    # far limbs are about as bright as the trunk): left/right is not checked here (measured: 1 of 4
    # seeds right), only the fit up to a mirror.
    video = synthetic.render_gait("walk", 30, rng=314, background="texture")
    grey = video.frames.mean(axis=-1).round().astype(np.uint8)
    kp = auto_init(grey)
    f = kp.frame
    assert kp.facing == "right"
    err, swapped = _errors(kp.points, video.keypoints[f], video.truth.root[f, 3])
    if swapped:
        err = np.linalg.norm(kp.points - video.keypoints[f][_MIRROR], axis=1) / video.truth.root[f, 3]
    assert np.median(err) <= 0.1


def test_noise_and_blur():
    # Sensor noise of 8 grey levels and a 1-px blur over clutter: the silhouette is ~1 px wider and
    # ragged; the median keypoint error stays within 0.15 thigh length (measured 0.03-0.12) and the legs
    # within 8 deg; a thin, nearly straight arm may bend at the wrong place (its elbow measured 24 deg
    # off here), so the arms are held to 15 deg RMS only.
    video = synthetic.render_gait("run", 40, rng=313, facing="left", background="clutter", noise_sigma=8.0,
                                  blur_sigma=1.0)
    _check(fit_auto_init(video.frames), video, median_tol=0.15, angle_tol=15.0, leg_tol=8.0)


def _two_people():
    big = synthetic.render_gait("walk", 30, rng=321, size=(320, 240), facing="right")
    small = synthetic.render_gait("run", 30, rng=322, size=(160, 120), facing="left")
    frames = big.frames.copy()
    region = frames[:, 120:, 160:]
    person = np.abs(small.frames.astype(int) - 150).max(axis=-1) > 0  # plain background is grey 150
    region[person] = small.frames[person]
    return frames, big, small, np.array([160.0, 120.0])


def test_several_people_largest_or_nearest():
    frames, big, small, offset = _two_people()
    result = fit_auto_init(frames)
    _check(result, big)
    chosen = fit_auto_init(frames, near=(280.0, 200.0))
    f = chosen.keypoints.frame
    err, swapped = _errors(chosen.keypoints.points, small.keypoints[f] + offset, small.truth.root[f, 3])
    assert chosen.keypoints.facing == "left" and not swapped
    assert np.median(err) <= 0.15  # a 23 px/unit figure: 0.15 unit is 3.4 px
    assert chosen.scale == pytest.approx(small.truth.root[f, 3], rel=0.08)


def test_float_frames_in_unit_range():
    video = synthetic.render_gait("run", 30, rng=351)
    kp = auto_init(video.frames.astype(np.float32) / 255.0)
    err, swapped = _errors(kp.points, video.keypoints[kp.frame], video.truth.root[kp.frame, 3])
    assert kp.facing == "right" and not swapped and np.median(err) <= 0.1  # as for the uint8 frames


def test_frame_keyword_and_returned_keypoints():
    # A forced frame is fitted as it is; frame 14 of this clip has the legs apart (hips 31 and -12 deg).
    # Frames with the legs crossing fit less well (median error up to ~0.2 unit measured): the default
    # choice avoids them.
    video = synthetic.render_gait("walk", 30, rng=331)
    kp = auto_init(video.frames, frame=14)
    assert kp.frame == 14 and kp.facing == "right"
    err, swapped = _errors(kp.points, video.keypoints[14], video.truth.root[14, 3])
    assert not swapped and np.median(err) <= 0.1
    kp.check_inside(320, 240)


@pytest.mark.slow
def test_speed_on_150_frames():
    video = synthetic.render_gait("walk", 150, rng=341)
    fit_auto_init(video.frames[:20])  # warm imports
    t0 = time.thread_time()
    auto_init(video.frames)
    # Measured 0.75-0.9 s of CPU (one thread, 2-core machine under load); the bound leaves room for a
    # slower CI machine.
    assert time.thread_time() - t0 < 3.0


def test_errors_name_the_input():
    with pytest.raises(SequenceTooShortError, match=r"at least 2 frames .*; got 1"):
        auto_init(np.zeros((1, 48, 64, 3), np.uint8))
    with pytest.raises(InputShapeError, match=r"frames must have shape \(n_frames, height, width\[, 3\]\); "
                                              r"got \(5, 48\)"):
        auto_init(np.zeros((5, 48), np.uint8))
    still = np.full((5, 48, 64, 3), 100, np.uint8)
    with pytest.raises(TrackingError, match=r"no moving person found in the 5-frame 64x48 clip"):
        auto_init(still)
    with pytest.raises(TypeError, match=r"frames must be uint8 .*; got dtype bool"):
        auto_init(still > 0)
    with pytest.raises(InputShapeError, match=r"frame must be in \[0, 5\); got 7"):
        auto_init(still, frame=7)
    with pytest.raises(InputShapeError, match=r"near must be an \(x, y\) pixel inside the 64x48 frame"):
        auto_init(still, near=(80.0, 10.0))


_TRACKED: dict = {}


def _tracked_errors(gait):
    """RMSE (deg) after frame 30 of the six joints other than the far arm's, tracked from the truth
    keypoints of frame 0 and from the automatic initialisation (150 frames, textured side view)."""
    if gait not in _TRACKED:
        import warnings

        from vid2gait.track import track_video

        video = synthetic.render_gait(gait, 150, rng=1)
        far = "left" if video.facing == "right" else "right"
        seen = [j for j, k in enumerate(JOINT_NAMES) if not k.startswith((f"{far}_shoulder", f"{far}_elbow"))]
        out = {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=UserWarning)  # lost frames are measured, not raised
            for name, init in (("keypoints", video.keypoints_at(0)), ("auto", None)):
                res = track_video(video.frames, init=init, fps=video.fps)
                err = np.degrees(res.angles.values[30:, seen] - video.truth.values[30:, seen])
                out[name] = float(np.mean(np.sqrt(np.nanmean(err**2, axis=0))))
        _TRACKED[gait] = out
    return _TRACKED[gait]


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["walk", "run"])
def test_tracking_from_auto_init(gait):
    err = _tracked_errors(gait)
    # Measured: walk 0.064 deg (keypoint init 0.060), run 0.17 deg (0.12). Without the init's
    # self-calibration (refine_init=False) the tracker keeps the silhouette fit's pose error (about
    # 0.5-2 deg per joint) as a bias: 1.2 deg for both. 3 deg bounds it either way.
    assert err["auto"] <= 3.0, err


@pytest.mark.slow
def test_tracking_from_auto_init_within_1_5x_of_keypoint_init():
    # The target. Measured: 0.064 deg against 0.060 from the truth keypoints of frame 0 (ratio
    # 1.07; 1.2 deg, ratio 20, before the self-calibration of the initial pose).
    err = _tracked_errors("walk")
    assert err["auto"] <= 1.5 * err["keypoints"], err


@pytest.mark.slow
def test_refine_init_option_and_info():
    from vid2gait.track import track_video

    video = synthetic.render_gait("walk", 40, rng=5)
    res = track_video(video.frames, fps=video.fps)
    passes = res.info["init_refinement"]
    assert res.info["init"] == "auto" and 1 <= len(passes) <= 4
    assert passes[0]["rms_px_after"] < passes[0]["rms_px_before"]
    f = res.info["init_frame"]
    err = np.degrees(res.angles.values[f] - video.truth.values[f])
    raw = track_video(video.frames, fps=video.fps, refine_init=False)
    assert "init_refinement" not in raw.info
    err_raw = np.degrees(raw.angles.values[f] - video.truth.values[f])
    seen = [j for j, k in enumerate(JOINT_NAMES) if not k.startswith(("left_shoulder", "left_elbow"))]
    # Measured at the initialisation frame, the six joints other than the far arm: up to 4.2 deg off
    # unrefined, within 0.08 deg after 4 passes.
    assert np.abs(err_raw[seen]).max() > 1.0
    assert np.abs(err[seen]).max() < 0.3, np.round(err, 2)
    keyed = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    assert "init_refinement" not in keyed.info  # only an automatic initialisation is refined


@pytest.mark.slow
@pytest.mark.parametrize(("yaw", "facing", "seed"), [(30.0, "right", 7), (-30.0, "left", 8)])
def test_tracking_oblique_view_from_auto_init(yaw, facing, seed):
    from vid2gait.track import track_video

    video = synthetic.render_gait("walk", 90, rng=seed, yaw_deg=yaw, facing=facing)
    far = "left" if facing == "right" else "right"
    seen = [j for j, k in enumerate(JOINT_NAMES) if not k.startswith((f"{far}_shoulder", f"{far}_elbow"))]
    res = track_video(video.frames, fps=video.fps)
    err = np.degrees(res.angles.values[30:, seen] - video.truth.values[30:, seen])
    rmse = np.sqrt(np.nanmean(err**2, axis=0))
    # The silhouette fit is a side view (yaw 0: ~12 deg RMS here unrefined); the self-calibration
    # passes recover the yaw. Measured: yaw 30.46 / -29.94 deg, RMSE after frame 30 mean 0.43 / 0.18
    # deg, worst joint 0.58 / 0.36 (the oblique-view bound, with keypoint init, is 4 deg).
    assert res.info["yaw_deg"] == pytest.approx(yaw, abs=1.5)
    assert rmse.max() <= 4.0 and rmse.mean() <= 1.0, np.round(rmse, 2)
    # The far arm: right where reported, else unknown. Measured: seed 7 never reported from the
    # initialisation frame on (hidden there, so no appearance is learned for it, and its guessed pose
    # there is unknown too); seed 8 reported in 27 % of the frames, 1.2 / 2.5 deg (shoulder / elbow).
    reported, far_rmse = _far_arm_after_init(res, video)
    assert reported >= {7: 0.0, 8: 0.2}[seed], reported
    assert far_rmse.max() <= 3.0, (reported, np.round(far_rmse, 2))


def _far_arm_after_init(res, video):
    """Fraction of the frames from the initialisation frame on with far-arm angles, and their RMSE (deg;
    zeros where never reported). The initialisation frame counts too: an automatic fit's arm that is
    hidden there (placed by guess) is reported unknown."""
    far = "left" if video.facing == "right" else "right"
    cols = [JOINT_NAMES.index(f"{far}_shoulder"), JOINT_NAMES.index(f"{far}_elbow")]
    rows = slice(res.info["init_frame"], None)
    est = res.angles.values[rows][:, cols]
    seen = np.isfinite(est[:, 0])
    if not seen.any():
        return 0.0, np.zeros(2)
    err = np.degrees(est[seen] - video.truth.values[rows][:, cols][seen])
    return float(seen.mean()), np.sqrt(np.mean(err**2, axis=0))


@pytest.mark.slow
def test_oblique_far_arm_right_or_unknown():
    from vid2gait.track import track_video

    # A walk at yaw 30 deg whose far arm is behind the trunk at the initialisation frame (9): the
    # side-view silhouette fit drew it over the background behind the trunk (22 / 20 deg off), the
    # calibration cannot correct an arm seen in few of its frames, and the tracker, having learned its
    # appearance there, followed that template where the arm came out: 10.1 / 6.6 deg (shoulder / elbow)
    # in 54 % of the frames. Moved out of sight at the initialisation (nothing in the silhouette shows
    # it), it is learned nowhere and reported unknown: measured in 0 % of the frames from frame 9 on.
    video = synthetic.render_gait("walk", 150, rng=1, yaw_deg=30.0)
    res = track_video(video.frames, fps=video.fps)
    reported, far_rmse = _far_arm_after_init(res, video)
    assert res.info["yaw_deg"] == pytest.approx(30.0, abs=1.0)
    assert far_rmse.max() <= 3.0, (reported, np.round(far_rmse, 2))


def test_walking_in_place_on_a_plain_background():
    # In place (a treadmill) the temporal background holds the static trunk and head; they are painted
    # out from the surroundings, and the facing is the one whose model fits the bent knees and the feet
    # (measured 4 of 4 seeds, median error 0.016-0.044 unit). On textured or cluttered backgrounds the
    # painted background is not good enough: not supported (see the module notes).
    video = synthetic.render_gait("walk", 60, rng=341, in_place=True, facing="left")
    result = fit_auto_init(video.frames)
    assert result.in_place
    _check(result, video)
