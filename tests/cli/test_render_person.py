"""``vid2gait render-person``, in-process."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vid2gait import AngleSeries
from vid2gait.cli import main
from vid2gait.conventions import JOINT_NAMES
from vid2gait.video import read_video

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"
RUN = FIX / "subject09" / "09_06.amc"


def test_render_person_writes_what_render_stick_writes(tmp_path):
    out = tmp_path / "run"
    argv = [
        "-q",
        "render-person",
        str(out),
        "--motion",
        str(RUN),
        "--asf",
        str(FIX / "subject09" / "09.asf"),
        "--frames",
        "12",
        "--size",
        "160x120",
        "--seed",
        "1",
        "--facing",
        "left",
        "--yaw",
        "10",
        "--second-person",
        "--no-shade",
        "--noise",
        "1.5",
        "--gait",
        "run",
    ]
    assert main(argv) == 0
    video = read_video(out / "video.mp4")
    assert video.frames.shape == (12, 120, 160, 3)
    truth = AngleSeries.from_csv(out / "angles.csv")
    assert truth.n_frames == 12 and truth.joint_names == JOINT_NAMES
    doc = json.loads((out / "keypoints.json").read_text())
    assert doc["frame"] == 0 and doc["facing"] == "left" and len(doc["keypoints"]) == 15
    frames = json.loads((out / "keypoints_frames.json").read_text())
    assert len(frames) == 12 and frames[5]["frame"] == 5
    again = tmp_path / "again"
    assert main([*argv[:2], str(again), *argv[3:]]) == 0
    np.testing.assert_array_equal(read_video(again / "video.mp4").frames, video.frames)


def test_usage_errors_exit_2_and_bad_files_exit_1(tmp_path):
    assert main(["-q", "render-person", str(tmp_path / "a"), "--motion", str(RUN), "--frames", "999"]) == 2
    assert main(["-q", "render-person", str(tmp_path / "b"), "--motion", str(tmp_path / "none.bvh")]) == 1
    assert main(["-q", "render-person", str(tmp_path / "c")]) == 2  # --motion is required
