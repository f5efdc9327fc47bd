"""``vid2gait render-stick``, in-process."""

from __future__ import annotations

import json

import numpy as np

from vid2gait import AngleSeries
from vid2gait.cli import main
from vid2gait.conventions import JOINT_NAMES
from vid2gait.video import read_video


def test_render_stick_done_when(tmp_path):
    out = tmp_path / "walk"
    assert main(["-q", "render-stick", str(out), "--gait", "walk", "--frames", "90", "--size", "320x240",
                 "--seed", "1"]) == 0
    video = read_video(out / "video.mp4")
    assert video.frames.shape == (90, 240, 320, 3)
    header = (out / "angles.csv").read_text().splitlines()[0].split(",")
    assert [h for h in header if h.endswith("_deg") and h != "trunk_deg"] == [f"{j}_deg" for j in JOINT_NAMES]
    assert {"root_x_px", "root_y_px", "trunk_deg", "scale"} <= set(header)
    assert AngleSeries.from_csv(out / "angles.csv").n_frames == 90
    doc = json.loads((out / "keypoints.json").read_text())
    assert doc["frame"] == 0 and doc["facing"] == "right" and len(doc["keypoints"]) == 15

    again = tmp_path / "again"
    assert main(["-q", "render-stick", str(again), "--gait", "walk", "--frames", "90", "--size", "320x240",
                 "--seed", "1"]) == 0
    assert (again / "angles.csv").read_bytes() == (out / "angles.csv").read_bytes()
    np.testing.assert_array_equal(read_video(again / "video.mp4").frames, video.frames)


def test_all_options_and_frame_folder(tmp_path):
    out = tmp_path / "run"
    argv = ["-q", "render-stick", str(out), "--gait", "run", "--frames", "8", "--size", "160x120",
            "--seed", "2", "--facing", "left", "--yaw", "20", "--noise", "2", "--blur", "0.7",
            "--background", "clutter", "--texture", "plain", "--same-shade", "--in-place",
            "--frame-folder", "--thickness", "1.3"]
    assert main(argv) == 0
    assert read_video(out / "frames").frames.shape == (8, 120, 160, 3)
    assert json.loads((out / "keypoints.json").read_text())["facing"] == "left"


def test_usage_errors(tmp_path, capsys):
    assert main(["render-stick", str(tmp_path / "x"), "--size", "320by240"]) == 2
    assert "size must look like WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["render-stick", str(tmp_path / "y"), "--frames", "0"]) == 2
    assert not (tmp_path / "y").exists()
