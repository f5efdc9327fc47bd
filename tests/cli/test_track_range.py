"""``vid2gait track --start/--end``: part of a clip, timed from the clip's start, init counted from it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vid2gait import AngleSeries, synthetic
from vid2gait.cli import main
from vid2gait.video import ClipRange, parse_time, read_part


def test_parse_time_frames_and_seconds():
    assert parse_time("120", 30.0) == 120
    assert parse_time("4s", 30.0) == 120 and parse_time("4.5s", 10.0) == 45 and parse_time(" .5s", 30.0) == 15
    assert parse_time(None, 30.0) is None
    with pytest.raises(ValueError, match="frame number"):
        parse_time("4 min", 30.0)
    with pytest.raises(ValueError, match="whole number"):
        parse_time("4.5", 30.0)
    with pytest.raises(ValueError, match="must come after"):
        ClipRange.parse("2s", "30", 30.0)


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    video = synthetic.render_gait("walk", 40, rng=3, size=(160, 120))
    folder = video.save(tmp_path_factory.mktemp("walk") / "walk", frame_folder=True)
    return video, folder


def test_read_part_keeps_only_the_part(clip):
    video, folder = clip
    part = read_part(folder / "frames", ClipRange(10, 25))
    assert part.n_frames == 15 and np.array_equal(part.frames, video.frames[10:25])
    with pytest.raises(Exception, match="ends before frame 99"):
        read_part(folder / "frames", ClipRange(99, None))


def test_track_part_is_timed_from_the_clip_start(clip, tmp_path):
    video, folder = clip
    kp = video.keypoints_at(12)
    kp_path = tmp_path / "kp.json"
    kp.to_json(kp_path)
    out = tmp_path / "out"
    code = main(["-q", "track", str(folder / "frames"), "-o", str(out), "--init", str(kp_path),
                 "--start", "10", "--end", "1s", "--no-overlay"])
    assert code == 0
    d = out / "frames"
    s = AngleSeries.from_csv(d / "angles.csv")
    assert s.n_frames == 20 and s.start_frame == 10  # frames 10..29, time from the clip's start
    doc = json.loads((d / "track.json").read_text())
    assert doc["info"]["clip_range"] == {"start_frame": 10, "end_frame": 30}
    assert doc["info"]["init_frame"] == 2  # frame 12 of the clip, the 3rd of the part
    err = np.degrees(s.values[2:] - video.truth.values[12:30])
    assert np.sqrt(np.nanmean(err[:, [2, 3, 6, 7]] ** 2)) < 2.0  # legs, lossless frames


def test_init_outside_the_part_is_an_error(clip, tmp_path, capsys):
    video, folder = clip
    kp_path = tmp_path / "kp.json"
    video.keypoints_at(0).to_json(kp_path)
    code = main(["-q", "track", str(folder / "frames"), "-o", str(tmp_path / "o"), "--init", str(kp_path),
                 "--start", "10", "--no-overlay"])
    assert code == 1
    assert "outside the tracked frames 10..39" in capsys.readouterr().err
