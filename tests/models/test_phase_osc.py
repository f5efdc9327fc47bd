"""``phase-osc``: a simulated gait whose phase wanders (known rate and rate noise) is recovered."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.evaluate import stride_frequency
from vid2gait.models import load, make_model
from vid2gait.models._known_systems import wandering_gait

F_TRUE, FPS = 0.9, 30.0


@pytest.fixture(scope="module")
def fitted():
    gait, phase = wandering_gait(600, seed=0)  # 20 s; rate AR(1) pole 0.98, sd 5 % of the mean rate
    return gait, phase, make_model("phase-osc").fit(gait)


def test_rate_and_its_noise_are_recovered(fitted):
    gait, phase, m = fitted
    rate = np.diff(phase)
    # measured: mean rate 0.1 % off the realised one; stationary sd 0.86 of the realised rate's sd
    # (the variogram fit over 3 strides), pole 0.980 (truth 0.98)
    assert m.rate_.mean == pytest.approx(rate.mean(), rel=0.005)
    assert 0.6 < m.rate_.stationary_sd() / rate.std() < 1.4
    assert 0.9 < m.rate_.pole < 1


def test_tracked_phase_follows_the_true_phase_where_a_fixed_rate_cannot(fitted):
    gait, phase, m = fitted
    tracked = m._states(gait.values, m.cycle_, m.phase_of(gait.values), m.weights_)["phase"]
    err = tracked - phase
    fixed = make_model("phase-ar").fit(gait)
    err_fixed = fixed.cycle_.phases(gait.n_frames, fixed.cycle_.offsets[0]) - phase
    # measured: RMS 0.028 rad about the mean offset; the fixed-rate phase of phase-ar 0.32 rad
    assert np.sqrt(np.mean((err - err.mean()) ** 2)) < 0.06
    assert np.sqrt(np.mean((err_fixed - err_fixed.mean()) ** 2)) > 0.2


def test_syntheses_keep_the_stride_and_reproduce_after_save_and_load(fitted, tmp_path):
    gait, phase, m = fitted
    realised = float(np.diff(phase).mean()) * FPS / (2 * np.pi)
    sims = [m.simulate(660, rng=r).crop(60) for r in range(3)]
    # measured: 0.866-0.882 Hz against the realised 0.884 (the rate wanders: 5 % sd); allow 4 %
    for s in sims:
        assert stride_frequency(s).frequency_hz == pytest.approx(realised, rel=0.04)
    loaded = load(m.save(tmp_path / "osc"))
    np.testing.assert_array_equal(loaded.simulate(200, rng=5).values, m.simulate(200, rng=5).values)
    again = make_model("phase-osc").fit(gait)
    np.testing.assert_array_equal(again.simulate(100, rng=1).values, m.simulate(100, rng=1).values)
