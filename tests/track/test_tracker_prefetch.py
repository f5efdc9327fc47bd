"""The tracking loop's pyramid prefetch (worker thread) changes no value."""

from __future__ import annotations

import numpy as np

from vid2gait.synthetic import render_gait
from vid2gait.track import _tracker
from vid2gait.track.frame._points import Pyramid
from vid2gait.track.run import Pyramids


def test_prefetched_pyramids_equal_serial_ones():
    video = render_gait("walk", 6, rng=1)
    grey = [f[..., 1].copy() for f in video.frames]
    threaded = Pyramids(grey, 2, threaded=True)
    serial = Pyramids(grey, 2, threaded=False)
    a = b = None
    try:
        for u in range(len(grey)):
            a, b = threaded.get(u, a), serial.get(u, b)
            ref = Pyramid(grey[u], 2)
            for lev in range(2):
                assert np.array_equal(a.levels[lev], ref.levels[lev])
                assert np.array_equal(b.levels[lev], ref.levels[lev])
    finally:
        threaded.close()
        serial.close()


def test_track_angles_equal_with_and_without_prefetch(monkeypatch):
    video = render_gait("run", 20, rng=1)
    # (by default: only when a core is free)
    monkeypatch.setattr(_tracker, "prefetch_enabled", lambda option: True)
    on = _tracker.track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    assert on.timing["pyramid_prefetch"]
    monkeypatch.undo()
    monkeypatch.setenv("VID2GAIT_NO_PREFETCH", "1")
    off = _tracker.track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    assert not off.timing["pyramid_prefetch"]
    np.testing.assert_array_equal(on.angles.values, off.angles.values)
