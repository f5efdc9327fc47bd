"""The tracker on "other renderings" (issue 3): the stick figures degraded the way real footage is.

Codec round trips, lighting that changes through the clip, a textured background, motion blur and thin
limbs; tracked from the keypoints of frame 0, RMSE per joint in degrees over the legs and the near arm
(the far arm is hidden half of each stride; test_track_accuracy.py covers it). The issue states no bound
for these clips: where the degradation is mild (codecs, lighting, background) the bound is its 1 degree
for the clean textured side view, where it blurs or thins the limbs its 3 degrees for noisy, blurred
clips. ``scripts/bench_track_robustness.py`` measures the whole table, including the cases that fail
(interlacing, motion-blurred runs, the "footage" mix).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES
from vid2gait.keypoints import Keypoints
from vid2gait.track import track_video
from vid2gait.track.prepare._clip import brightness_gains, load_clip

synthetic = pytest.importorskip("vid2gait.synthetic")


def _main_rmse(estimate: np.ndarray, truth: np.ndarray, facing: str) -> dict[str, float]:
    far = "left" if facing == "right" else "right"
    arm = (far + "_shoulder", far + "_elbow")
    cols = [j for j, n in enumerate(JOINT_NAMES) if not n.startswith(arm)]
    rmse = np.sqrt(np.nanmean(np.degrees(estimate[:, cols] - truth[:, cols]) ** 2, axis=0))
    return {JOINT_NAMES[j]: float(r) for j, r in zip(cols, rmse)}


def _track(frames, keypoints0, facing, fps=30.0):
    kp = Keypoints(points=keypoints0, frame=0, facing=facing)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # a lost frame is measured, not raised
        return track_video(frames, init=kp, fps=fps)


def _scaled(frames: np.ndarray, gain: np.ndarray) -> np.ndarray:
    out = frames.astype(np.float32) * gain.astype(np.float32)[:, None, None, None]
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def test_brightness_gains_recover_known_gains():
    video = synthetic.render_gait("walk", 30, rng=3, background="texture")
    # constant lighting: every gain exactly 1, and the tracker's input is the clip itself
    assert np.all(brightness_gains(video.frames) == 1.0)
    assert load_clip(video.frames).frames is video.frames
    gain = 1.0 + np.random.default_rng(4).uniform(-0.2, 0.2, 30)
    gain[0] = 1.0
    est = brightness_gains(_scaled(video.frames, gain))
    big = np.abs(gain - 1.0) > 0.02  # (gains within 1 % of 1 are left alone)
    # measured: within 0.13 % of 1 / gain
    np.testing.assert_allclose(est[big], 1.0 / gain[big], rtol=0.005)
    # the matched frames have the unscaled frames' mean brightness within 1.5 % (the 1 % deadband and
    # rounding; measured 0.9 %, 1.3 grey levels)
    matched = load_clip(_scaled(video.frames, gain)).frames.reshape(30, -1).mean(axis=1)
    np.testing.assert_allclose(matched, video.frames.reshape(30, -1).mean(axis=1), rtol=0.015)


def test_mp4_round_trip(tmp_path):
    from vid2gait.video import read_video, write_video

    video = synthetic.render_gait("walk", 150, rng=1)
    path = tmp_path / "walk.mp4"
    write_video(path, video.frames, fps=video.fps)  # mp4v at OpenCV's default bit rate (PSNR ~35 dB)
    back = read_video(path)
    assert back.frames.shape == video.frames.shape
    res = _track(back, video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    assert not res.lost.any()
    # measured: largest 0.29 (left knee; 0.12 before the codec); run 0.43
    assert max(main.values()) <= 1.0, main


def test_brightness_ramp():
    video = synthetic.render_gait("walk", 150, rng=1)
    frames = _scaled(video.frames, 1.0 + 0.3 * np.arange(150) / 149)  # 30 % brighter by the end
    res = _track(frames, video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    assert not res.lost.any()
    # measured: largest 0.32 (right elbow); without brightness matching the track was lost (52.7)
    assert max(main.values()) <= 1.0, main


def test_brightness_flicker_run():
    video = synthetic.render_gait("run", 150, rng=1)
    gain = 1.0 + np.random.default_rng(101).uniform(-0.1, 0.1, 150)  # +-10 % per frame
    gain[0] = 1.0
    res = _track(_scaled(video.frames, gain), video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    assert not res.lost.any()
    # measured: largest 0.43 (right elbow; 0.40 with constant lighting); without matching 1.46
    assert max(main.values()) <= 1.0, main


@pytest.mark.slow
def test_jpeg_blocking():
    import cv2

    video = synthetic.render_gait("walk", 150, rng=1)
    frames = np.stack([cv2.imdecode(cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 30])[1],
                                    cv2.IMREAD_COLOR) for f in video.frames])
    res = _track(frames, video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    # measured: largest 0.35 (right knee); run 0.24
    assert max(main.values()) <= 1.0, main


@pytest.mark.slow
def test_textured_background_run():
    video = synthetic.render_gait("run", 150, rng=1, background="texture")
    res = _track(video.frames, video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    # measured: largest 0.57 (left knee); walk 0.17
    assert max(main.values()) <= 1.0, main


@pytest.mark.slow
def test_motion_blur_walk():
    # a shutter open the whole frame: three renderings at 90 fps averaged; truth their mean
    video = synthetic.render_gait("walk", 450, fps=90.0, rng=1)
    frames = video.frames.reshape(150, 3, *video.frames.shape[1:]).astype(np.float32).mean(axis=1)
    frames = np.clip(frames + 0.5, 0, 255).astype(np.uint8)
    truth = video.truth.values.reshape(150, 3, -1).mean(axis=1)
    res = _track(frames, video.keypoints[1], video.facing)
    main = _main_rmse(res.angles.values, truth, video.facing)
    # measured: largest 0.75 (right knee); the run's faster swing 3.4 (not tested)
    assert max(main.values()) <= 3.0, main


@pytest.mark.slow
def test_thin_limbs():
    video = synthetic.render_gait("walk", 150, rng=1, limb_thickness=0.6)
    res = _track(video.frames, video.keypoints[0], video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    # measured: largest 0.88 (right elbow); run 1.11
    assert max(main.values()) <= 3.0, main


@pytest.mark.slow
def test_plain_coloured_limbs_run():
    # Flat orange near limbs are grey 151 on the grey-150 background: invisible in luminance (the near
    # leg was lost, hip 80.6 deg RMSE at confidence 0.9). Their edges show 3 times as strongly in the
    # blue channel, which is tracked instead. Measured: largest 1.22 deg (left knee); walk 0.85.
    video = synthetic.render_gait("run", 150, rng=1, texture="plain")
    res = _track(video.frames, video.keypoints[0], video.facing)
    assert res.info["grey"]["projection"] == "blue", res.info["grey"]
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    assert max(main.values()) <= 3.0, main


def test_textured_limbs_keep_luminance():
    # where luminance shows every segment's edges (textured clothes), it is what is tracked: the
    # best colour channel scores 1.06 / 1.18 times luminance (walk / run), under the margin of 2
    from vid2gait.body import Skeleton
    from vid2gait.body._support import rasterise
    from vid2gait.track.prepare._channel import choose_projection, edge_scores

    for gait in ("walk", "run"):
        video = synthetic.render_gait(gait, 2, rng=1)
        skeleton, pose = Skeleton.from_keypoints(Keypoints(points=video.keypoints[0], facing=video.facing))
        labels, _, _ = rasterise(skeleton, pose, video.frames.shape[1:3])
        scores = edge_scores(video.frames[0], labels)
        assert set(scores) == {"luminance", "blue", "green", "red"}
        assert max(scores.values()) < 1.5 * scores["luminance"], scores
        assert choose_projection(scores) == "luminance"
    # plain limbs: blue
    video = synthetic.render_gait("walk", 2, rng=1, texture="plain")
    skeleton, pose = Skeleton.from_keypoints(Keypoints(points=video.keypoints[0], facing=video.facing))
    labels, _, _ = rasterise(skeleton, pose, video.frames.shape[1:3])
    scores = edge_scores(video.frames[0], labels)
    assert choose_projection(scores) == "blue" and scores["blue"] >= 2.5 * scores["luminance"], scores
    # a grey clip (all channels equal) has nothing to choose
    grey = np.repeat(video.frames[0].mean(axis=2, keepdims=True).astype(np.uint8), 3, axis=2)
    assert choose_projection(edge_scores(grey, labels)) == "luminance"


def _shaken(frames: np.ndarray, keypoints0: np.ndarray, seed: int, amplitude: float):
    """Every frame translated by a random whole number of pixels within +-amplitude (frame 0 too)."""
    import cv2

    d = np.round(np.random.default_rng(seed).uniform(-amplitude, amplitude, (len(frames), 2)))
    h, w = frames.shape[1:3]
    out = np.empty_like(frames)
    for i, f in enumerate(frames):
        M = np.array([[1.0, 0.0, d[i, 0]], [0.0, 1.0, d[i, 1]]])
        out[i] = cv2.warpAffine(f, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out, keypoints0 + d[0]


@pytest.mark.slow
@pytest.mark.parametrize(("gait", "seed", "bound"), [("walk", 2, 1.0), ("run", 3, 3.0)])
def test_camera_shake(gait, seed, bound):
    # The camera jumps by up to 2 px every frame: the constant-velocity prediction of the root is off
    # by as much, and the limb search bent the limbs to make up for it (walk 2.0, run 25.1 deg). The
    # root aligned alone before the search: measured 0.16 / 1.69 deg.
    video = synthetic.render_gait(gait, 150, rng=seed)
    frames, kp0 = _shaken(video.frames, video.keypoints[0], seed + 200, 2.0)
    res = _track(frames, kp0, video.facing)
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    assert max(main.values()) <= bound, main


@pytest.mark.slow
def test_thick_limbs_run_measured_thickness():
    # Limbs 1.6 times as thick as the default skeleton's: tracked with the default radii the run's
    # legs misfit (12.7 deg, keypoint init); the automatic initialisation's calibration measures the
    # thickness (1.607) and the tracker uses it. Measured: worst joint after frame 30 0.61 deg (3.78
    # at the default thickness).
    video = synthetic.render_gait("run", 150, rng=1, limb_thickness=1.6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)
        res = track_video(video.frames, fps=video.fps)
    assert res.info["thickness"] == pytest.approx(1.6, abs=0.05)
    main = _main_rmse(res.angles.values[30:], video.truth.values[30:], video.facing)
    assert max(main.values()) <= 1.5, main
    # from keypoints, the thickness fitted to the initialisation frame's silhouette: measured 1.64,
    # worst joint 0.41 deg
    kp = Keypoints(points=video.keypoints[0], frame=0, facing=video.facing)
    keyed = track_video(video.frames, init=kp, fps=video.fps)
    assert keyed.info["thickness"] == pytest.approx(1.6, abs=0.1), keyed.info.get("thickness_fit")
    main = _main_rmse(keyed.angles.values, video.truth.values, video.facing)
    assert max(main.values()) <= 1.0, main


@pytest.mark.parametrize(("thickness", "low", "high"),
                         [(0.6, 0.55, 0.75), (1.0, 0.95, 1.15), (1.6, 1.5, 1.75)])
def test_thickness_fitted_to_a_silhouette(thickness, low, high):
    # measured: 0.673, 1.051, 1.641 (the silhouette keeps the anti-aliased rim: ~5 % wide)
    from vid2gait.body import Skeleton
    from vid2gait.track.foreground import Silhouettes
    from vid2gait.track.init._passes import measure_thickness

    video = synthetic.render_gait("walk", 40, rng=1, limb_thickness=thickness)
    skeleton, pose = Skeleton.from_keypoints(Keypoints(points=video.keypoints[0], facing=video.facing))
    h, w = video.frames.shape[1:3]
    factor, report = measure_thickness(Silhouettes(video.frames, (w, h)), skeleton, pose, 0)
    assert factor is not None and low <= factor <= high, report


def test_thickness_given_and_validated():
    video = synthetic.render_gait("walk", 3, rng=1)
    kp = Keypoints(points=video.keypoints[0], frame=0, facing=video.facing)
    assert track_video(video.frames, init=kp, thickness=1.2).info["thickness"] == 1.2
    with pytest.raises(ValueError, match="thickness"):
        track_video(video.frames, init=kp, thickness=0.0)


def _smaller(video) -> tuple[np.ndarray, np.ndarray]:
    """The clip in the middle of a frame twice as wide and tall (the person half as tall a share of it),
    and its frame-0 keypoints there."""
    n, h, w = video.frames.shape[:3]
    out = np.empty((n, 2 * h, 2 * w, 3), dtype=np.uint8)
    out[:] = video.frames[:, :1, :1]  # the plain background's grey
    out[:, h // 2:h // 2 + h, w // 2:w // 2 + w] = video.frames
    return out, video.keypoints[0] + [w // 2, h // 2]


def test_small_person_is_tracked_taller():
    video = synthetic.render_gait("run", 150, rng=1)
    frames, kp0 = _smaller(video)
    res = _track(frames, kp0, video.facing)
    # the person, 160 px of 480 rows, would be 80 px tall at 240 rows: tracked at 420
    assert res.info["person_height_px"] == pytest.approx(160, abs=5)
    assert 400 <= res.info["working_height"] <= 440
    main = _main_rmse(res.angles.values, video.truth.values, video.facing)
    # measured 0.28 (at 240 rows: 6.17); over seeds 1-4, walk and run, 0.13-0.82 at 420 rows
    assert max(main.values()) <= 1.0, main


def test_working_height_rule():
    from vid2gait.track.prepare import working_height as _wh

    def _working_height(base, rows, person, minimum):
        return _wh(base, rows, person, minimum, 720)

    assert _working_height(240, 480, 320.0, 140.0) == 240  # 160 px at 240 rows: as asked
    assert _working_height(240, 480, 160.0, 140.0) == 420
    assert _working_height(240, 1080, 60.0, 140.0) == 720  # at most 720 rows
    assert _working_height(240, 240, 50.0, 140.0) == 480  # at most twice the input
    assert _working_height(240, 480, 160.0, 0.0) == 240  # 0: never
    assert _working_height(240, 480, float("nan"), 140.0) == 240
    video = synthetic.render_gait("walk", 3, rng=1)
    kp = Keypoints(points=video.keypoints[0], frame=0, facing=video.facing)
    with pytest.raises(ValueError, match="min_person_height"):
        track_video(video.frames, init=kp, min_person_height=-1.0)
