"""``vid2gait fit`` on tracked angles: hidden joints left out, short gaps bridged, long ones split
(issue 15, item 1), and one-line errors for bad files with no partial model folder (item 3)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.cli import main
from vid2gait.errors import InputShapeError, NonFiniteError
from vid2gait.models import prepare_angles
from vid2gait.synthetic import walk_angles

ARM = ["right_shoulder", "right_elbow"]


def _tracked_like(n: int = 150) -> tuple[AngleSeries, AngleSeries]:
    """A walk as the tracker leaves it: the far arm seen only in frame 0, single empty cells scattered
    over the legs, one 3-frame gap and one 12-frame gap (frames 70..81) in the left hip."""
    truth = walk_angles(n, rng=0)
    v = truth.values.copy()
    names = list(truth.joint_names)
    v[1:, [names.index(j) for j in ARM]] = np.nan
    rng = np.random.default_rng(1)
    for t in rng.choice(np.arange(5, 60), size=8, replace=False):
        v[t, names.index("left_knee")] = np.nan
    v[100:103, names.index("left_hip")] = np.nan
    v[70:82, names.index("left_hip")] = np.nan
    return truth, truth.with_values(v)


def test_fit_on_tracked_angles_keeps_the_observed_joints_and_bridges_short_gaps(tmp_path, capsys, caplog):
    truth, tracked = _tracked_like()
    tracked.to_csv(tmp_path / "angles.csv")
    out = tmp_path / "m"
    assert main(["fit", str(tmp_path / "angles.csv"), "-o", str(out), "--model", "ar-gauss"]) == 0
    doc = json.loads((out / "fit.json").read_text())
    assert doc["joints"] == [j for j in truth.joint_names if j not in ARM]
    assert set(doc["dropped_joints"]) == set(ARM) and "right_shoulder (1%)" in caplog.text
    assert len(doc["gaps"]["bridged"]) == 9  # 8 single cells and the 3-frame gap; the 12-frame gap splits
    assert doc["inputs"][0]["segments"] == [[0, 69], [82, 149]] and doc["inputs"][0]["frames_used"] == 138
    # the model fitted on bridged segments predicts the walk one frame ahead within 3 degrees RMS
    assert doc["scores"][0]["residual_rms_deg"] < 3.0
    assert capsys.readouterr().out.startswith(f"wrote {out} (ar-gauss on 6 joints, 138 frames in 2 segments")


def test_bridged_cells_are_close_to_the_truth():
    truth, tracked = _tracked_like()
    data = prepare_angles(tracked)
    first = data.segments[0]
    err = np.degrees(first.values - truth.select(data.joints).crop(0, 70).values)
    # single-frame gaps of a walk at 30 fps: linear interpolation is within 2.5 degrees (measured max
    # over joints of 1-frame gaps: 2.5 degrees on the knee)
    assert np.abs(err).max() < 2.5
    seg = prepare_angles(tracked, gaps="segments", min_segment=10)
    assert not seg.bridged and all(np.isfinite(s.values).all() for s in seg.segments)


def test_joints_option_and_clear_errors(tmp_path, caplog):
    _, tracked = _tracked_like()
    tracked.to_csv(tmp_path / "angles.csv")
    argv = ["fit", str(tmp_path / "angles.csv"), "-o", str(tmp_path / "m"), "--model", "ar-gauss"]
    assert main([*argv, "--joints", "left_hip", "right_hip"]) == 0
    assert json.loads((tmp_path / "m" / "fit.json").read_text())["joints"] == ["left_hip", "right_hip"]
    assert main([*argv, "-o", str(tmp_path / "n"), "--joints", "tail"]) == 1
    assert "joints ['tail'] are not columns" in caplog.text and not (tmp_path / "n").exists()
    with pytest.raises(InputShapeError, match=r"joints \['right_elbow'\] are empty in every frame"):
        prepare_angles(tracked.crop(1), joints=["left_hip", "right_elbow"])
    with pytest.raises(ValueError, match="gaps must be one of"):
        prepare_angles(tracked, gaps="fill")


def test_a_corrupt_value_or_binary_file_is_one_line_and_leaves_no_model(tmp_path):
    _, tracked = _tracked_like()
    text = tracked.to_csv().splitlines()
    row = text[40].split(",")
    row[5] = "1e30"  # left_knee_deg
    text[40] = ",".join(row)
    (tmp_path / "big.csv").write_text("\n".join(text) + "\n")
    (tmp_path / "bin.csv").write_bytes(bytes(range(256)) * 8)
    for name, expected in (("big.csv", "1 angle(s) beyond +-360 degrees (first: frame 39, 'left_knee'"),
                           ("bin.csv", "is not text (byte 0x80 at offset 128")):
        res = subprocess.run([sys.executable, "-m", "vid2gait", "fit", str(tmp_path / name), "-o",
                              str(tmp_path / "m")], capture_output=True, text=True, timeout=120, check=False)
        assert res.returncode == 1
        assert res.stderr.count("\n") == 1 and expected in res.stderr, res.stderr  # one line, no traceback
        assert not (tmp_path / "m").exists() and not list(tmp_path.glob(".m.*"))
    v = tracked.values.copy()
    v[7, 2] = -1e30
    with pytest.raises(NonFiniteError, match="frame 7, 'left_hip' = -5.73e"):
        prepare_angles(tracked.with_values(v))
