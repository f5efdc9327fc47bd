"""``vid2gait fit`` and ``vid2gait synth`` in-process: files written, NaN gaps, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.cli import main
from vid2gait.models import MODEL_KINDS, load
from vid2gait.synthetic import walk_angles


@pytest.fixture
def angles_csv(tmp_path):
    s = walk_angles(150, rng=0)
    s.to_csv(tmp_path / "angles.csv")
    return tmp_path / "angles.csv"


@pytest.mark.parametrize("kind", ["ar-ica", "ar-gauss", "lds", "lds-ica"])
def test_fit_then_synth(tmp_path, angles_csv, kind):
    model_dir = tmp_path / "model"
    assert main(["fit", str(angles_csv), "-o", str(model_dir), "--model", kind, "--seed", "1"]) == 0
    doc = json.loads((model_dir / "fit.json").read_text())
    assert doc["model_kind"] == kind and doc["model"]["stable"] is True
    assert doc["model"]["spectral_radius"] < 1 and doc["model"]["eigenvalues"]
    assert set(doc["scores"][0]) >= {"residual_rms_deg", "kl", "prediction_rms_deg"}
    # a 5 s walk at 30 Hz: every model predicts one frame ahead within 3 degrees RMS
    assert doc["scores"][0]["residual_rms_deg"] < 3.0
    out = tmp_path / "synth"
    assert main(["synth", str(model_dir), "-n", "90", "--seed", "3", "-o", str(out)]) == 0
    syn = AngleSeries.from_csv(out / "angles.csv")
    assert syn.n_frames == 90 and syn.fps == pytest.approx(30.0)
    # same seed, same file
    assert main(["synth", str(model_dir), "-n", "90", "--seed", "3", "-o", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "angles.csv").read_text() == (out / "angles.csv").read_text()


def test_fit_segments_at_gaps_and_order(tmp_path, caplog):
    v = walk_angles(160, rng=1).values.copy()
    v[30, 2] = np.nan  # gap: runs of 30 and 129 frames; the first is shorter than --min-segment
    AngleSeries(v, fps=30).to_csv(tmp_path / "gappy.csv")
    assert main(["fit", str(tmp_path / "gappy.csv"), "-o", str(tmp_path / "m"), "--model", "ar-gauss",
                 "--order", "2", "--gaps", "segments", "--min-segment", "31"]) == 0
    doc = json.loads((tmp_path / "m" / "fit.json").read_text())
    assert doc["inputs"][0]["frames_used"] == 129 and doc["inputs"][0]["first_frame"] == 31
    assert doc["model"]["order"] == 2 and load(tmp_path / "m").order_ == 2
    assert "31 of 160 frames are in no complete segment" in caplog.text


def test_fit_fails_clearly(tmp_path, caplog):
    walk_angles(20, rng=0).to_csv(tmp_path / "short.csv")
    assert main(["fit", str(tmp_path / "short.csv"), "-o", str(tmp_path / "m"), "--model", "lds"]) == 1
    assert "needs at least 51 frames; got 20" in caplog.text
    assert not (tmp_path / "m").exists()
    assert main(["fit", str(tmp_path / "short.csv"), "-o", str(tmp_path / "m"), "--model", "nope"]) == 2
    assert main(["fit", str(tmp_path / "short.csv"), "-o", str(tmp_path / "m"), "--order", "0"]) == 2
    assert main(["synth", str(tmp_path / "missing"), "-n", "10", "-o", str(tmp_path / "o")]) == 1
    assert "is not a model directory" in caplog.text


def test_model_kinds_are_one_mapping():
    assert {"ar-ica", "ar-gauss", "lds", "lds-ica"} <= set(MODEL_KINDS)


def test_fit_on_several_files(tmp_path):
    for i in range(2):
        walk_angles(100, rng=10 + i).to_csv(tmp_path / f"walk{i}.csv")
    files = [str(tmp_path / f"walk{i}.csv") for i in range(2)]
    assert main(["fit", *files, "-o", str(tmp_path / "m"), "--model", "ar-gauss"]) == 0
    doc = json.loads((tmp_path / "m" / "fit.json").read_text())
    assert len(doc["inputs"]) == 2 and len(doc["scores"]) == 2
