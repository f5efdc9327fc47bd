"""The committed clips of fixtures/clips are what scripts/make_fixtures.py makes today."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from vid2gait import AngleSeries, read_keypoints
from vid2gait.synthetic import render_gait
from vid2gait.video import read_video

ROOT = Path(__file__).resolve().parents[2]
CLIPS_DIR = ROOT / "fixtures" / "clips"


def _clips():
    spec = importlib.util.spec_from_file_location("make_fixtures", ROOT / "scripts" / "make_fixtures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.CLIPS


CLIPS = _clips()


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_committed_clip_is_current(name):
    frame_folder, options = CLIPS[name]
    folder = CLIPS_DIR / name
    video = render_gait(**options)
    committed = AngleSeries.from_csv(folder / "angles.csv")
    # the file holds 6 decimals; other CPUs' libm may differ in the last digit, so compare numerically
    np.testing.assert_allclose(np.degrees(committed.values), np.degrees(video.truth.values), atol=2e-6)
    np.testing.assert_allclose(committed.root[:, [0, 1, 3]], video.truth.root[:, [0, 1, 3]], atol=2e-6)
    kp = read_keypoints(folder / "keypoints.json", frame_size=video.frame_size)
    np.testing.assert_allclose(kp.points, video.keypoints[0], atol=1e-9)
    if frame_folder:
        diff = np.abs(read_video(folder / "frames").frames.astype(np.int16) - video.frames)
        # identical here; another CPU's SIMD paths in OpenCV may round a few pixels differently
        assert diff.max() <= 2 and diff.mean() < 0.05
    else:
        decoded = read_video(folder / "video.mp4").frames
        assert decoded.shape == video.frames.shape
        # mp4v is lossy: a few grey levels of mean error (noise and clutter edges cost the most)
        assert np.abs(decoded.astype(np.int16) - video.frames).mean() < 8.0
    assert committed.n_frames == options["n_frames"]


def test_fixtures_are_small():
    total = sum(p.stat().st_size for p in CLIPS_DIR.rglob("*") if p.is_file())
    assert total < 3e6  # the brief's budget for committed clips


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_render_json_reproduces_the_options(name):
    import json

    doc = json.loads((CLIPS_DIR / name / "render.json").read_text())
    frame_folder, options = CLIPS[name]
    assert doc["frame_folder"] == frame_folder
    assert {k: tuple(v) if isinstance(v, list) else v for k, v in doc["options"].items()} == options
