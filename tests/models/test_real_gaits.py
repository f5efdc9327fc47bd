"""Every model kind on a real mocap walk (skipped when the shared data or the importer is absent)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.evaluate import stride_frequency
from vid2gait.models import MODEL_KINDS, longest_finite_run

MOCAP = Path(__file__).absolute().parents[3] / "shared" / "data" / "mocap"  # ../shared of the project
WALK = MOCAP / "cmu" / "subject12" / "12_01.amc"


@pytest.fixture(scope="module")
def walk():
    if not WALK.is_file():
        pytest.skip(f"{WALK} is absent")
    mocap = pytest.importorskip("vid2gait.mocap")
    return longest_finite_run(mocap.load_mocap(WALK))  # 131 frames at 30 Hz


@pytest.mark.parametrize("kind", ["ar-gauss", "ar-ica", "lds", "lds-ica"])
def test_models_are_stable_on_a_real_walk(walk, kind):
    m = MODEL_KINDS[kind]().fit(walk, rng=0)
    assert m.spectral_radius_ < 1
    sims = [m.simulate(walk.n_frames, rng=r) for r in range(5)]
    assert all(np.isfinite(s.values).all() for s in sims)
    f_real = stride_frequency(walk).frequency_hz
    err = np.median([abs(stride_frequency(s).frequency_hz - f_real) for s in sims])
    # bench_models.py: median stride error on this walk 0.01-0.05 Hz for these models; allow 0.15 Hz
    assert err < 0.15
    # one-step prediction within 3 degrees RMS (bench: 2.0-2.4 degrees on this series, in-sample lower)
    assert m.score(walk)["residual_rms_deg"] < 3.0
