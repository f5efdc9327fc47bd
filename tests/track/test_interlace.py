"""Interlaced video (vid2gait.track._interlace): detection, fields, the fold, and the tracker on fields.

The interlaced clips are built as ``scripts/bench_track_robustness.py`` builds them: a rendering at 60
fps, frame k's even rows from rendering 2k and its odd rows from rendering 2k + 1; the truth of a frame
is the mean of its two renderings' angles.
"""

from __future__ import annotations

import math
import warnings

import cv2
import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES, KEYPOINT_NAMES
from vid2gait.keypoints import Keypoints
from vid2gait.series import AngleSeries
from vid2gait.track import PrepareOptions, TrackOptions, TrackResult, track_video
from vid2gait.track.prepare._interlace import detect_interlaced, fold_fields, split_fields, track_interlaced

synthetic = pytest.importorskip("vid2gait.synthetic")


def _interlaced(gait: str, n: int, seed: int, **options):
    """An interlaced clip of ``n`` frames, its truth (radians), the keypoints of frame 0 (the mean of its
    two fields') and the facing."""
    v = synthetic.render_gait(gait, 2 * n, fps=60.0, rng=seed, **options)
    pairs = v.frames.reshape(n, 2, *v.frames.shape[1:])
    frames = pairs[:, 0].copy()
    frames[:, 1::2] = pairs[:, 1, 1::2]
    truth = v.truth.values.reshape(n, 2, -1).mean(axis=1)
    return frames, truth, 0.5 * (v.keypoints[0] + v.keypoints[1]), v.facing


def _mp4(frames: np.ndarray, tmp_path) -> np.ndarray:
    from vid2gait.video import read_video, write_video

    path = tmp_path / "clip.mp4"
    write_video(path, frames, fps=30.0)
    return read_video(path).frames


def _shaken(frames: np.ndarray, seed: int, amplitude: float, integer: bool) -> np.ndarray:
    d = np.random.default_rng(seed).uniform(-amplitude, amplitude, (len(frames), 2))
    if integer:
        d = np.round(d)
    h, w = frames.shape[1:3]
    return np.stack([cv2.warpAffine(f, np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]]), (w, h),
                                    borderMode=cv2.BORDER_REPLICATE) for f, (dx, dy) in zip(frames, d)])


# --- detection ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("gait", ["walk", "run"])
def test_detects_interlaced_clips(gait):
    frames, _, _, _ = _interlaced(gait, 60, 1)
    detected, score = detect_interlaced(frames)
    # measured 2.05 / 2.37 (walk / run; 150 frames, seeds 1-4: 1.91-2.04; progressive clips at most 0.71)
    assert detected and score > 1.6, score


def _progressive(case: str, tmp_path) -> np.ndarray:
    n = 60
    if case == "baseline":
        return synthetic.render_gait("run", n, rng=2).frames
    if case == "textured_background":
        return synthetic.render_gait("run", n, rng=2, background="texture").frames
    if case == "shake_int":
        return _shaken(synthetic.render_gait("walk", n, rng=2).frames, 3, 2.0, integer=True)
    if case == "motion_blur":  # a 1/30 s shutter: three renderings at 90 fps averaged
        v = synthetic.render_gait("run", 3 * n, fps=90.0, rng=2)
        f = v.frames.reshape(n, 3, *v.frames.shape[1:]).astype(np.float32).mean(axis=1)
        return np.clip(f + 0.5, 0, 255).astype(np.uint8)
    if case == "footage":  # plain limbs, textured background, noise 3, subpixel shake, mp4v
        v = synthetic.render_gait("run", n, rng=2, texture="plain", background="texture", noise_sigma=3.0)
        return _mp4(_shaken(v.frames, 4, 1.0, integer=False), tmp_path)
    if case == "noise_8":
        return synthetic.render_gait("walk", n, rng=2, noise_sigma=8.0).frames
    raise AssertionError(case)


@pytest.mark.parametrize("case", ["baseline", "textured_background", "shake_int", "motion_blur", "footage",
                                  "noise_8"])
def test_progressive_clips_are_not_interlaced(case, tmp_path):
    detected, score = detect_interlaced(_progressive(case, tmp_path))
    # measured 0.34-0.71 on every progressive case of the bench (walk and run, seeds 1-4; mp4 0.60-0.61,
    # footage 0.63-0.71); here baseline, textured, shake and blur 0.39, footage 0.68, noise 0.63
    assert not detected and score < 0.9, score


def test_interlaced_after_mp4_is_detected(tmp_path):
    frames, _, _, _ = _interlaced("run", 60, 1, texture="plain", background="texture", noise_sigma=3.0)
    detected, score = detect_interlaced(_mp4(frames, tmp_path))
    # measured 1.72 (1.48 at 150 frames); the codec smooths the combing, it does not hide it
    assert detected and score > 1.3, score


def test_static_clip_is_never_interlaced():
    still = synthetic.render_gait("walk", 1, rng=1).frames
    assert detect_interlaced(np.repeat(still, 40, axis=0)) == (False, pytest.approx(math.nan, nan_ok=True))
    noisy = np.repeat(still, 40, axis=0) + np.random.default_rng(0).normal(0, 8.0, (40, *still.shape[1:]))
    detected, score = detect_interlaced(np.clip(noisy, 0, 255).astype(np.uint8))
    # noise alone moves nothing: the moving threshold follows the frame difference's noise (NaN measured)
    assert not detected and not score > 1.0
    assert detect_interlaced(still) == (False, pytest.approx(math.nan, nan_ok=True))  # one frame


# --- fields ---------------------------------------------------------------------------------------------

def _edge_frame(edge: float, h: int = 120, w: int = 16, sigma: float = 1.0) -> np.ndarray:
    """Grey 40 above a horizontal edge at row ``edge`` (subpixel), 210 below, blurred by ``sigma`` rows."""
    from math import erf

    y = np.arange(h, dtype=float)
    col = 40 + 170 * 0.5 * (1 + np.array([erf((v - edge) / (sigma * math.sqrt(2))) for v in y]))
    return np.repeat(np.round(col)[:, None], w, axis=1).astype(np.uint8)


def _edge_row(img: np.ndarray) -> float:
    col = img[:, img.shape[1] // 2].astype(float)
    i = int(np.flatnonzero(col >= 125.0)[0])
    return i - 1 + (125.0 - col[i - 1]) / (col[i] - col[i - 1])


@pytest.mark.parametrize("edge", [50.0, 50.3, 50.5, 51.25, 51.7])
def test_split_fields_keep_a_still_edge_in_place(edge):
    frame = _edge_frame(edge)
    fields = split_fields(frame[None])
    assert fields.shape == (2, *frame.shape) and fields.dtype == np.uint8
    errors = [_edge_row(f) - edge for f in fields]
    # measured at most 0.12 row (linear interpolation between a field's rows)
    assert max(abs(e) for e in errors) <= 0.25, errors
    # cv2.resize puts the fields 0.40-0.61 row off, in opposite directions
    resized = [cv2.resize(frame[p::2], frame.shape[::-1], interpolation=cv2.INTER_LINEAR) for p in (0, 1)]
    assert min(abs(_edge_row(f) - edge) for f in resized) > 0.35


def test_split_fields_order_and_rows():
    rng = np.random.default_rng(5)
    frames = rng.integers(0, 256, (3, 11, 7, 3), dtype=np.uint8)  # odd height: 6 even rows, 5 odd
    fields = split_fields(frames)
    assert fields.shape == (6, 11, 7, 3)
    for k in range(3):  # each field keeps its own rows exactly, in time order (even field first)
        np.testing.assert_array_equal(fields[2 * k, 0::2], frames[k, 0::2])
        np.testing.assert_array_equal(fields[2 * k + 1, 1::2], frames[k, 1::2])
    # the rows between are the means of their neighbours (rounded)
    mid = 0.5 * (frames[0, 0:-2:2].astype(float) + frames[0, 2::2])
    assert np.abs(fields[0, 1:-1:2] - mid).max() <= 0.5 + 1e-9
    swapped = split_fields(frames, top_first=False)
    np.testing.assert_array_equal(swapped[0, 1::2], frames[0, 1::2])
    np.testing.assert_array_equal(swapped[1, 0::2], frames[0, 0::2])
    grey = split_fields(frames[..., 0])
    assert grey.shape == (6, 11, 7)


# --- the fold -------------------------------------------------------------------------------------------

def _field_result(m: int = 6) -> TrackResult:
    rng = np.random.default_rng(1)
    values = rng.normal(0, 0.3, (m, len(JOINT_NAMES)))
    values[0] = np.nan  # field 0 precedes the initialisation (field 1)
    values[3, 2] = np.nan  # one joint unknown in one field
    conf = np.array([0.0, 0.9, 0.8, 0.95, 0.6, 0.7])
    root = rng.normal(100, 5, (m, 4))
    root[0] = np.nan
    kp = rng.normal(100, 10, (m, len(KEYPOINT_NAMES), 2))
    kp[0] = np.nan
    series = AngleSeries(values=values, fps=60.0, joint_names=JOINT_NAMES, confidence=conf, root=root,
                         facing="right")
    return TrackResult(angles=series, keypoints=kp, residuals=np.array([np.nan, 0.0, 4.0, 6.0, 2.0, 2.0]),
                       lost=np.array([True, False, False, False, False, False]), frame_size=(32, 24),
                       timing={"seconds": 1.0}, info={"init_frame": 1, "skeleton": None,
                                                      "hidden_ranges": {"a": [[1, 2], [5, 5]], "b": []}})


def test_fold_fields():
    res = _field_result()
    out = fold_fields(res, 30.0, {"interlaced": {"fields": 6}})
    assert out.n_frames == 3 and out.angles.fps == 30.0 and out.frame_size == (32, 24)
    v = res.angles.values
    assert np.isnan(out.angles.values[0]).all()  # a field before the initialisation: NaN, lost
    np.testing.assert_allclose(out.angles.values[2], 0.5 * (v[4] + v[5]))
    assert np.isnan(out.angles.values[1, 2]) and np.isfinite(np.delete(out.angles.values[1], 2)).all()
    np.testing.assert_array_equal(out.confidence, [0.0, 0.8, 0.6])  # the smaller of the two
    np.testing.assert_array_equal(out.lost, [True, False, False])
    np.testing.assert_allclose(out.residuals[1:], [5.0, 2.0])
    assert np.isnan(out.residuals[0])
    np.testing.assert_allclose(out.angles.root[1], 0.5 * (res.angles.root[2] + res.angles.root[3]))
    np.testing.assert_allclose(out.keypoints[2], 0.5 * (res.keypoints[4] + res.keypoints[5]))
    assert np.isnan(out.keypoints[0]).all()
    # initialised on field 1, frame 0's later field: frame 0 is lost, the tracked frames start at 1
    assert out.info["init_frame"] == 1 and out.info["hidden_ranges"] == {"a": [[0, 2]], "b": []}
    assert out.info["interlaced"] == {"fields": 6} and out.timing == {"seconds": 1.0}
    with pytest.raises(ValueError, match="even"):
        fold_fields(TrackResult(angles=AngleSeries(values=v[:5], fps=60.0), keypoints=res.keypoints[:5],
                                residuals=res.residuals[:5], lost=res.lost[:5], frame_size=(32, 24)), 30.0)


def test_track_interlaced_calls_the_tracker_on_fields():
    frames = np.random.default_rng(2).integers(0, 256, (3, 24, 32, 3), dtype=np.uint8)
    calls = []

    def fake_track(fields, init, fps, options, progress):
        calls.append((fields.shape, init.frame, fps, options, progress))
        return _field_result()

    kp = Keypoints(np.full((len(KEYPOINT_NAMES), 2), 10.0), frame=1, facing="right")
    done = []
    opts = TrackOptions(prepare=PrepareOptions(working_height=48))
    out = track_interlaced(frames, 30.0, kp, fake_track, init_phase=0.0, score=1.9, options=opts,
                           progress=lambda d, t: done.append((d, t)))
    assert len(calls) == 1  # init_phase 0: no pilot
    shape, field, fps, options, progress = calls[0]
    assert shape == (6, 24, 32, 3) and field == 2 and fps == 60.0 and options is opts
    progress(4, 6)  # the fields' progress is reported in frames
    assert done == [(2, 3)]
    assert out.n_frames == 3 and out.angles.fps == 30.0
    assert out.info["interlaced"]["fields"] == 6 and out.info["interlaced"]["score"] == 1.9
    assert out.info["interlaced"]["detected"] is True


# --- end to end -----------------------------------------------------------------------------------------

def _main_rmse(est: np.ndarray, truth: np.ndarray, facing: str) -> float:
    far = "left" if facing == "right" else "right"
    cols = [j for j, nm in enumerate(JOINT_NAMES) if not nm.startswith((far + "_shoulder", far + "_elbow"))]
    return float(np.sqrt(np.nanmean(np.degrees(est[:, cols] - truth[:, cols]) ** 2, axis=0)).max())


def test_interlaced_run_tracked_on_fields():
    frames, truth, kp0, facing = _interlaced("run", 150, 1)
    kp = Keypoints(kp0, frame=0, facing=facing)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a lost frame is measured, not raised
        res = track_video(frames, init=kp, fps=30.0)  # detected, tracked by track_interlaced
    assert res.n_frames == 150 and res.angles.fps == 30.0 and res.frame_size == (320, 240)
    assert res.info["interlaced"]["fields"] == 300 and res.info["interlaced"]["detected"]
    assert not res.lost.any()
    rmse = _main_rmse(res.angles.values, truth, facing)
    # measured 0.41 deg (left knee; the plain tracker on the frames 12.2, on the fields from the keypoints
    # as given, init_phase=0, 4.9; the progressive run 0.28)
    assert rmse <= 1.0, rmse


def test_track_video_deinterlace_switch():
    frames, _, kp0, facing = _interlaced("walk", 20, 2)
    kp = Keypoints(kp0, frame=0, facing=facing)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plain = track_video(frames, init=kp, fps=30.0, deinterlace=False)
        forced = track_video(frames, init=kp, fps=30.0, deinterlace=True)
    assert "interlaced" not in plain.info
    assert forced.info["interlaced"]["fields"] == 40 and forced.n_frames == 20
    # a progressive clip is not deinterlaced by default
    video = synthetic.render_gait("walk", 20, rng=2)
    res = track_video(video.frames, init=video.keypoints_at(0), fps=30.0)
    assert "interlaced" not in res.info
