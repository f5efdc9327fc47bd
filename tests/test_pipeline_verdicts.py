"""``vid2gait run`` on what the tracker judged (its ``verdict``): a clip that is not a gait fails with the
reason and nothing modelled, a doubtful one is done but 'suspect'; and part of a clip (--start/--end)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.pipeline import process_video, run_folder

FRAMES = Path(__file__).resolve().parents[1] / "fixtures" / "clips" / "walk_textured_side"


@pytest.fixture()
def videos(tmp_path):
    folder = tmp_path / "videos"
    shutil.copytree(FRAMES / "frames", folder / "walk")
    return folder


def _judged(monkeypatch, verdict):
    import vid2gait.track as track_mod

    real = track_mod.track_video

    def judged(*args, **kwargs):
        res = real(*args, **kwargs)
        res.info["verdict"] = verdict
        return res

    monkeypatch.setattr(track_mod, "track_video", judged)


def test_not_a_gait_fails_with_the_reason(monkeypatch, videos, tmp_path):
    _judged(monkeypatch, {"status": "failed", "reasons": ["both legs tracked in only 5 % of the frames"]})
    batch = run_folder(videos, tmp_path / "out", init_dir=FRAMES.parent, models=("ar-gauss",))
    v = batch.videos[0]
    assert v.status == "failed" and "not a gait" in v.reason and "5 %" in v.reason
    assert batch.exit_code == 1 and not (tmp_path / "out" / "walk" / "models").exists()


def test_suspect_is_done_and_flagged(monkeypatch, videos, tmp_path):
    _judged(monkeypatch, {"status": "suspect", "reasons": ["stride frequency 0.30 Hz is outside a gait's"]})
    out = tmp_path / "out"
    (tmp_path / "kp").mkdir()
    shutil.copy(FRAMES / "keypoints.json", tmp_path / "kp" / "walk.json")
    batch = run_folder(videos, out, init_dir=tmp_path / "kp", models=("ar-gauss",))
    v = batch.videos[0]
    assert v.status == "suspect" and "0.30 Hz" in v.reason and v.ok
    assert batch.exit_code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_suspect"] == 1 and summary["videos"][0]["status"] == "suspect"
    assert (out / "walk" / "models" / "ar-gauss").is_dir()
    assert "suspect track" in (out / "walk" / "report.html").read_text()


def test_part_of_a_clip_keeps_the_clip_frame_numbers(videos, tmp_path):
    from vid2gait.keypoints import read_keypoints
    from vid2gait.synthetic import render_gait

    render = json.loads((FRAMES / "render.json").read_text())["options"]
    truth = render_gait(**render)
    kp = truth.keypoints_at(15)
    kp_path = tmp_path / "kp15.json"
    kp.to_json(kp_path)
    out = tmp_path / "out"
    process_video(videos / "walk", out, init=kp_path, models=("ar-gauss",), start="10", end="50")
    s = AngleSeries.from_csv(out / "angles.csv")
    assert s.n_frames == 40 and s.start_frame == 10
    doc = json.loads((out / "track.json").read_text())
    assert doc["info"]["clip_range"] == {"start_frame": 10, "end_frame": 50}
    err = np.degrees(s.values[5:] - truth.truth.values[15:50])
    assert np.sqrt(np.nanmean(err[:, [2, 3, 6, 7]] ** 2)) < 2.0
    assert read_keypoints(kp_path).frame == 15
