"""The batch distance matrix as files (CSV, PNG, HTML fragment) and the series preparation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.errors import InputShapeError
from vid2gait.recognize import batch_distances, prepare_series, write_matrix_csv
from vid2gait.series import AngleSeries
from vid2gait.synthetic import run_angles, walk_angles


def test_batch_distances_gives_matrix_fragment_and_png(tmp_path: Path) -> None:
    items = {"walk <a>": walk_angles(200, rng=1), "walk b": walk_angles(200, rng=2, fps=60.0),
             "run": run_angles(200, rng=3)}
    res = batch_distances(items, out_png=tmp_path / "d.png")
    assert res.names == ("walk <a>", "walk b", "run") and res.matrix.shape == (3, 3)
    assert res.matrix[0, 1] < min(res.matrix[0, 2], res.matrix[1, 2])  # the walks are nearest
    assert res.png is not None and res.png.stat().st_size > 1000
    assert '<img src="d.png"' in res.html and "walk &lt;a&gt;" in res.html and res.html.count("<tr>") == 4
    with pytest.raises(ValueError, match="at least two gaits; got 1"):
        batch_distances({"one": items["run"]})


def test_matrix_csv_quotes_names(tmp_path: Path) -> None:
    path = write_matrix_csv(tmp_path / "m.csv", ("a,b", "c"), np.array([[0.0, 1.5], [1.5, 0.0]]))
    assert path.read_text().splitlines() == ['name,"a,b",c', '"a,b",0,1.5', "c,1.5,0"]


def test_prepare_drops_unobserved_joints_and_names_an_empty_series() -> None:
    v = np.random.default_rng(0).normal(size=(100, 3))
    v[:70, 1] = np.nan  # observed in 30 % of frames: dropped
    v[50, 0] = np.nan  # one gap: the longest run is kept
    s = AngleSeries(v, fps=60.0, joint_names=("left_hip", "left_knee", "right_hip"))
    p = prepare_series(s, fps=30.0)
    assert p.joint_names == ("left_hip", "right_hip") and p.fps == 30.0
    assert np.isfinite(p.values).all() and p.n_frames >= 24
    with pytest.raises(InputShapeError, match="walk.csv: no joint is observed in at least 50%"):
        prepare_series(s.with_values(np.full_like(v, np.nan)), name="walk.csv")
