"""Overlay videos and film strips: sizes, frame counts, the skeleton where the track put it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.render import (
    SIDE_COLORS,
    synth_keypoints,
    webm_path,
    write_synth_overlay,
    write_synth_strip,
    write_tracked_overlay,
)
from vid2gait.series import AngleSeries
from vid2gait.video import read_video

from .conftest import walk_angles

KNEE, ANKLE = KEYPOINT_NAMES.index("right_knee"), KEYPOINT_NAMES.index("right_ankle")


def test_tracked_overlay_draws_the_track(fake_track, tmp_path):
    frames, track, _ = fake_track
    path = write_tracked_overlay(frames, track, tmp_path / "tracked.mp4")
    video = read_video(path)
    assert video.n_frames == 40 and video.frame_size == (160, 120)
    f = 5
    mid = ((track.keypoints[f, KNEE] + track.keypoints[f, ANKLE]) / 2).round().astype(int)
    got = video.frames[f, mid[1], mid[0]].astype(int)
    # mp4v is lossy and the bone is ~1 px wide at this size: the near (orange) colour within 70 levels,
    # far from the grey background (60)
    assert np.abs(got - SIDE_COLORS["near"]).max() < 70
    # a lost frame shows no skeleton at that place, but a red LOST box at the top right
    lost = video.frames[21].astype(int)
    assert np.abs(lost[mid[1], mid[0]] - 60).max() < 25
    assert (lost[5:20, 110:, 2] > 150).sum() > 50


def test_webm_copy_has_the_same_frames(fake_track, tmp_path):
    frames, track, _ = fake_track
    path = write_tracked_overlay(frames, track, tmp_path / "tracked.mp4", webm=True)
    assert webm_path(path) == tmp_path / "tracked.webm"
    mp4, web = read_video(path), read_video(tmp_path / "tracked.webm")
    assert web.n_frames == mp4.n_frames == 40 and web.frame_size == mp4.frame_size
    # two lossy codecs of the same drawing: within a few grey levels of each other on average
    assert np.abs(web.frames.astype(int) - mp4.frames.astype(int)).mean() < 4
    # a failure half-way leaves neither file
    def stop(done, total):
        if done == 5:
            raise RuntimeError("stopped at frame 5")

    with pytest.raises(RuntimeError, match="frame 5"):
        write_tracked_overlay(frames, track, tmp_path / "bad.mp4", webm=True, progress=stop)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tracked.mp4", "tracked.webm"]


def test_synth_keypoints_follow_the_tracked_root(fake_track):
    frames, track, truth = fake_track
    s = AngleSeries(truth, 30.0)
    kp = synth_keypoints(s, track, root="tracked")
    # the truth angles on the tracked root and skeleton give back the tracked keypoints (gaps in the
    # root are interpolated linearly, which is exact for this straight-line path)
    ok = ~track.lost
    np.testing.assert_allclose(kp[ok], track.keypoints[ok], atol=1e-6)
    steady = synth_keypoints(s, track, root="steady")
    pelvis = KEYPOINT_NAMES.index("pelvis")
    assert np.ptp(steady[:, pelvis, 0]) < 1e-9 and abs(steady[0, pelvis, 0] - 80.0) < 1e-6
    with pytest.raises(ValueError, match="root must be 'tracked' or 'steady'; got 'moving'"):
        synth_keypoints(s, track, root="moving")


def test_synth_overlay_panels_side_by_side(fake_track, tmp_path):
    frames, track, _ = fake_track
    g = AngleSeries(walk_angles(50, hz=1.2), 30.0)
    ng = AngleSeries(walk_angles(35, phase=1.0), 30.0)
    path = write_synth_overlay(frames, track, {"Gaussian": g, "non-Gaussian": ng}, tmp_path / "s.mp4")
    video = read_video(path)
    # three 160x120 panels; as many frames as the shortest input (35)
    assert video.frame_size == (480, 120) and video.n_frames == 35
    # the synthesized panels have the neutral background, not the video's grey
    assert np.abs(video.frames[3, 110, 170:200].astype(int) - (226, 233, 236)).max() < 20
    # taller inputs are drawn at max_height per panel, the skeleton scaled with them
    small = read_video(write_synth_overlay(frames, track, {"G": g}, tmp_path / "h.mp4", max_height=60))
    assert small.frame_size == (2 * 80, 60)
    def drawn_centroid(panel, raw, top):
        """Centroid (x, y) of the pixels the overlay drew over the raw frame, below the label box."""
        d = np.abs(panel.astype(int) - raw.astype(int)).max(axis=2)
        d[:top] = 0
        ys, xs = np.nonzero(d > 60)
        return np.array([xs.mean(), ys.mean()])

    raw = np.asarray(frames[3])
    # compare below the label box (its text keeps its size, so it covers more of the small panel)
    c_full = drawn_centroid(video.frames[3, :, :160], raw, 48)
    raw_half = cv2.resize(raw, (80, 60), interpolation=cv2.INTER_AREA)
    c_half = drawn_centroid(small.frames[3, :, :80], raw_half, 24)
    # the skeleton's legs sit where they did, at half the scale (within 3 px of the full-size drawing)
    assert np.abs(2 * c_half - c_full).max() < 3.0, (c_full, c_half)
    strip = write_synth_strip(frames, track, {"Gaussian": g, "non-Gaussian": ng}, tmp_path / "strip.png",
                              n_columns=5)

    img = cv2.imread(str(strip))
    assert img.shape[0] == 3 * 120 and img.shape[1] >= 5 * 40
    with pytest.raises(ValueError, match="at least one synthesized series"):
        write_synth_overlay(frames, track, {}, tmp_path / "x.mp4")
    assert not (tmp_path / "x.mp4").exists()


def test_missing_skeleton_is_a_clear_error(fake_track, tmp_path):
    from dataclasses import replace

    frames, track, truth = fake_track
    bare = replace(track, info={})
    with pytest.raises(Exception, match=r"track_result.info has no 'skeleton'"):
        write_synth_overlay(frames, bare, {"G": AngleSeries(truth, 30.0)}, tmp_path / "s.mp4")
    assert not list(tmp_path.iterdir())  # nothing half-written
