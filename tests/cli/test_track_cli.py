"""``vid2gait track``: files per video, one bad video does not stop the others."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vid2gait.cli import main

synthetic = pytest.importorskip("vid2gait.synthetic")


def test_track_writes_outputs_and_skips_a_bad_video(tmp_path):
    video = synthetic.render_gait("walk", 12, rng=3, size=(160, 120))
    clip = video.save(tmp_path / "walk")
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"junk")
    out = tmp_path / "out"
    code = main(["-q", "track", str(clip / "video.mp4"), str(bad), "-o", str(out), "--init",
                 str(clip / "keypoints.json")])
    assert code == 1  # the bad video failed, the good one was written
    d = out / "video"
    assert (d / "angles.csv").is_file() and (d / "track.json").is_file() and (d / "tracked.mp4").is_file()
    assert (d / "keypoints.csv").is_file() and (d / "keypoints.trc").is_file()  # for other tools
    assert "left_knee_deg: left knee angle, degrees" in (d / "angles.columns.txt").read_text()
    doc = json.loads((d / "track.json").read_text())
    assert doc["n_frames"] == 12 and doc["info"]["init"] == "keypoints"
    from vid2gait import AngleSeries

    s = AngleSeries.from_csv(d / "angles.csv")
    # mp4 compression changes the pixels a little; 12 frames of a walk at 160x120 stay within 3 deg
    err = np.degrees(s.values - video.truth.values)
    assert np.sqrt(np.nanmean(err[:, [2, 3, 6, 7]] ** 2)) < 3.0


def doc_frames(out) -> int:
    return json.loads((out / "video" / "track.json").read_text())["n_frames"]


def test_track_no_overlay(tmp_path):
    video = synthetic.render_gait("walk", 6, rng=4, size=(160, 120))
    clip = video.save(tmp_path / "w")
    out = tmp_path / "o"
    argv = ["-q", "track", str(clip / "video.mp4"), "-o", str(out), "--init", str(clip / "keypoints.json"),
            "--no-overlay"]
    assert main(argv) == 0
    assert (out / "video" / "angles.csv").is_file() and not (out / "video" / "tracked.mp4").exists()
    # --thickness goes to the tracker
    argv = ["-q", "track", str(clip / "video.mp4"), "-o", str(tmp_path / "t"), "--init",
            str(clip / "keypoints.json"), "--no-overlay", "--thickness", "1.4"]
    assert main(argv) == 0
    assert json.loads((tmp_path / "t" / "video" / "track.json").read_text())["info"]["thickness"] == 1.4
    # --fps: the frame rate of the input (frame folders store none)
    argv = ["-q", "track", str(clip / "video.mp4"), "-o", str(tmp_path / "f"), "--init",
            str(clip / "keypoints.json"), "--no-overlay", "--fps", "25"]
    assert main(argv) == 0
    assert json.loads((tmp_path / "f" / "video" / "track.json").read_text())["fps"] == 25.0
    # --min-person-height too: asking for a person taller than it is tracks taller frames (at most
    # twice the input's 120 rows)
    argv = ["-q", "track", str(clip / "video.mp4"), "-o", str(tmp_path / "m"), "--init",
            str(clip / "keypoints.json"), "--no-overlay", "--working-height", "100",
            "--min-person-height", "1000", "--deinterlace", "--no-silhouette-check"]
    assert main(argv) == 0
    info = json.loads((tmp_path / "m" / "video" / "track.json").read_text())["info"]
    assert info["working_height"] == 240
    assert info["interlaced"]["fields"] == 2 * doc_frames(tmp_path / "m")  # --deinterlace: forced
    # the silhouette check: on by default, off with --no-silhouette-check
    assert "silhouette_check" not in info
    assert "silhouette_check" in json.loads((out / "video" / "track.json").read_text())["info"]


def test_track_refine_init_flag(tmp_path):
    # automatic initialisation: self-calibrated by default (its passes recorded), not with the flag off
    video = synthetic.render_gait("walk", 45, rng=5, size=(160, 120))
    clip = video.save(tmp_path / "w")
    infos = {}
    for flag in ("--refine-init", "--no-refine-init"):
        out = tmp_path / flag
        assert main(["-q", "track", str(clip / "video.mp4"), "-o", str(out), "--no-overlay", flag]) == 0
        infos[flag] = json.loads((out / "video" / "track.json").read_text())["info"]
    assert infos["--refine-init"]["init"] == infos["--no-refine-init"]["init"] == "auto"
    assert len(infos["--refine-init"]["init_refinement"]) >= 1
    assert "init_refinement" not in infos["--no-refine-init"]
