"""``SubspaceLDS`` bounded by its stationary spread (issue 17): on a real series where the unbounded
``lds-ica`` left the data's range, the bounded one stays in it; where no radius cap can bound it, it
says so."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.errors import ConvergenceWarning
from vid2gait.evaluate import leaves_range
from vid2gait.mocap import load_mocap
from vid2gait.models import longest_finite_run, make_model
from vid2gait.models._bounded import UnboundedModelError, sd_ratio

RUN = Path(__file__).absolute().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_35.amc"
JOINTS = ["right_shoulder", "right_elbow", "right_hip", "right_knee"]


@pytest.fixture(scope="module")
def run():
    return longest_finite_run(load_mocap(str(RUN), fps=30.0).select(JOINTS))  # 41 frames, about a stride


def _fit(series, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return make_model("lds-ica", random_state=0, **kw).fit(series)


def _sd_ratio(m, series) -> float:
    return sd_ratio(m, series.values.std(axis=0))


def _excess_deg(series, sims) -> float:
    """Largest excursion of the syntheses beyond the series' range, degrees."""
    lo, hi = series.values.min(axis=0), series.values.max(axis=0)
    return float(np.degrees(max(max((x.values - hi).max(), (lo - x.values).max()) for x in sims)))


def test_bounded_synthesis_stays_in_range_where_the_unbounded_left_it(run):
    # the sd bound alone (the range bound, max_range_ratio, off: tests/models/test_bounded_range.py)
    old = _fit(run, max_sd_ratio=None, max_range_ratio=None)
    new = _fit(run, max_range_ratio=None)
    sims_old = [old.simulate(60 + run.n_frames, rng=r).crop(60) for r in range(3)]
    sims_new = [new.simulate(60 + run.n_frames, rng=r).crop(60) for r in range(3)]
    # measured: unbounded stationary sd 3.3 x the data's, 2 of 3 syntheses 45 degrees past the range
    # (worst 115); bounded: 1.50 x at radius 0.98, none past it (worst 39 degrees); with the stricter
    # max_sd_ratio=1.0: 0.77 x at radius 0.93, worst 14 degrees
    assert _sd_ratio(old, run) > 2.5 and _sd_ratio(new, run) <= 1.5
    assert sum(leaves_range(run, x) for x in sims_old) >= 2 and _excess_deg(run, sims_old) > 60
    assert not any(leaves_range(run, x) for x in sims_new) and _excess_deg(run, sims_new) < 45
    strict = _fit(run, max_sd_ratio=1.0, max_range_ratio=None)
    sims_strict = [strict.simulate(60 + run.n_frames, rng=r).crop(60) for r in range(3)]
    assert _sd_ratio(strict, run) <= 1.0 and _excess_deg(run, sims_strict) < 30
    assert new.spectral_radius_ < old.spectral_radius_ and new.order_ == old.order_


def test_a_model_no_cap_can_bound_is_refused_with_the_reason(run):
    msg = r"stationary output sd is 3\.\d+ times the data's \(allowed 0\.3\)"
    with pytest.raises(UnboundedModelError, match=msg):
        _fit(run, max_sd_ratio=0.3, max_range_ratio=None)
