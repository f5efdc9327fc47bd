"""Keypoints as CSV and TRC markers (issue 15, item 7): the values read back, OpenSim's header layout."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.errors import InputShapeError
from vid2gait.mocap import write_keypoints_csv, write_trc


def _keypoints(n: int = 6) -> np.ndarray:
    rng = np.random.default_rng(0)
    kp = rng.uniform(0, 200, size=(n, len(KEYPOINT_NAMES), 2)).round(2)
    kp[2] = np.nan  # a lost frame
    return kp


def test_keypoints_csv_reads_back_to_the_pixels(tmp_path):
    kp = _keypoints()
    write_keypoints_csv(kp, tmp_path / "k.csv", fps=25.0, start_frame=10)
    rows = list(csv.reader((tmp_path / "k.csv").read_text().splitlines()))
    assert rows[0][:4] == ["frame", "time_s", "head_x_px", "head_y_px"] and len(rows[0]) == 2 + 30
    assert rows[1][:2] == ["10", "0.400000"] and all(c == "" for c in rows[3][2:])
    back = np.array([[float(c) if c else np.nan for c in r[2:]] for r in rows[1:]]).reshape(kp.shape)
    np.testing.assert_allclose(back, kp, atol=0.005)  # two decimals of a pixel
    with pytest.raises(InputShapeError, match=r"must have shape \(n_frames, 15, 2\); got \(6, 14, 2\)"):
        write_keypoints_csv(kp[:, :14], tmp_path / "bad.csv", fps=25.0)


def test_trc_has_opensim_header_and_y_up_markers(tmp_path):
    kp = _keypoints()
    write_trc(kp, tmp_path / "k.trc", fps=30.0, frame_height=240)
    lines = (tmp_path / "k.trc").read_text().splitlines()
    assert lines[0].split("\t")[:3] == ["PathFileType", "4", "(X/Y/Z)"]
    meta = dict(zip(lines[1].split("\t"), lines[2].split("\t")))
    assert meta["NumFrames"] == "6" and meta["NumMarkers"] == "15" and meta["Units"] == "px"
    assert lines[3].split("\t")[2] == "head" and lines[4].split("\t")[2:5] == ["X1", "Y1", "Z1"]
    data = [line.split("\t") for line in lines[6:]]
    assert [r[0] for r in data] == ["1", "2", "3", "4", "5", "6"]
    first = np.array([float(c) for c in data[0][2:]]).reshape(15, 3)
    np.testing.assert_allclose(first[:, 0], kp[0, :, 0], atol=0.005)
    np.testing.assert_allclose(first[:, 1], 240 - kp[0, :, 1], atol=0.005)  # y up
    assert (first[:, 2] == 0).all() and all(c == "" for c in data[2][2:])
