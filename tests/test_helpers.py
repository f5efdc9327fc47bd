"""The package's small shared helpers: runs of a mask, the longest finite run, the JSON sanitiser and the
atomic writes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait._files import atomic_replace_dir, atomic_write_text
from vid2gait._jsonutil import to_jsonable
from vid2gait._runs import longest_finite_run, true_runs
from vid2gait.errors import SequenceTooShortError


def test_true_runs_are_the_exact_runs_of_a_mask():
    mask = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert true_runs(mask) == [(0, 2), (4, 5), (6, 9)]
    assert true_runs(np.zeros(5, dtype=bool)) == []
    assert true_runs(np.ones(3, dtype=bool)) == [(0, 3)]
    # every frame is in exactly one run or in none, for random masks
    rng = np.random.default_rng(0)
    for _ in range(20):
        m = rng.random(50) < 0.6
        back = np.zeros(50, dtype=bool)
        for a, b in true_runs(m):
            assert not back[a:b].any()
            back[a:b] = True
        assert np.array_equal(back, m)


def test_longest_finite_run_keeps_the_start_frame_and_fails_clearly():
    v = np.zeros((20, 2))
    v[[3, 12], 1] = np.nan  # runs: 0..2, 4..11 (8 frames), 13..19 (7 frames)
    s = AngleSeries(v, 30.0, joint_names=("a", "b"), start_frame=100)
    run = longest_finite_run(s)
    assert (run.start_frame, run.n_frames) == (104, 8)
    clean = AngleSeries(np.zeros((5, 2)), 30.0, joint_names=("a", "b"))
    assert longest_finite_run(clean) is clean
    with pytest.raises(SequenceTooShortError, match="every one of the 4 frames has a missing angle"):
        longest_finite_run(AngleSeries(np.full((4, 2), np.nan), 30.0, joint_names=("a", "b")))


def test_to_jsonable_writes_strict_json_or_keeps_nan_for_model_files():
    doc = {1: (np.float64(np.nan), np.int32(3)), "a": np.array([[1.5, np.inf]]), "p": Path("x") / "y",
           "flag": np.bool_(True)}
    strict = to_jsonable(doc)
    assert strict == {"1": [None, 3], "a": [[1.5, None]], "p": "x/y", "flag": True}
    json.dumps(strict, allow_nan=False)  # strict JSON: raises on any NaN left
    kept = to_jsonable(doc, nan_as_null=False)
    assert math.isnan(kept["1"][0]) and kept["a"] == [[1.5, math.inf]]
    assert type(kept["1"][1]) is int and type(kept["flag"]) is bool


def test_atomic_writes_replace_whole_files_and_folders(tmp_path):
    atomic_write_text(tmp_path / "sub" / "a.txt", "one")
    atomic_write_text(tmp_path / "sub" / "a.txt", "two")
    assert (tmp_path / "sub" / "a.txt").read_text() == "two"
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["a.txt"]  # no temporary left
    for content in ("old", "new"):
        tmp = tmp_path / f".d.{content}"
        tmp.mkdir()
        (tmp / "f").write_text(content)
        atomic_replace_dir(tmp, tmp_path / "d")
    assert (tmp_path / "d" / "f").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "sub"]


def test_the_columns_sidecar_describes_every_column(tmp_path):
    from vid2gait._columns import write_columns_sidecar
    from vid2gait.synthetic import walk_angles

    header = walk_angles(3, rng=0).to_csv().splitlines()[0].split(",") + ["extra"]
    text = write_columns_sidecar(header, tmp_path / "angles.columns.txt").read_text()
    described = [line.split(":")[0] for line in text.splitlines()[4:]]
    assert described == header
    assert "right_hip_deg: right hip angle, degrees; 0 with the thigh along the trunk's downward axis" in text
    assert "extra: (not a vid2gait column)" in text
