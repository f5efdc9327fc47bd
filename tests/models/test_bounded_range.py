"""Every offered linear model kept in the data's range (issue 17, round 4): the stationary reach
(``|mean - centre| + EXCURSION_SD sd``, the input's mean included) against the data's half range plus
45 degrees, on the short CMU takes of ``fixtures/mocap`` (36 and 41 frames, about a stride) where the sd
bound alone let 600-frame syntheses leave the range; a model no radius cap can bound is refused with
the series' length."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.errors import ConvergenceWarning
from vid2gait.evaluate import leaves_range
from vid2gait.evaluate._gait_distances import RANGE_MARGIN_DEG
from vid2gait.mocap import load_mocap
from vid2gait.models import UnboundedModelError, longest_finite_run, make_model
from vid2gait.models._bounded import RANGE_MARGIN_RAD, ar_mean_shift, ar_stationary_sd, range_ratio

CMU = Path(__file__).absolute().parents[2] / "fixtures" / "mocap" / "cmu"
JOINTS = ["right_shoulder", "right_elbow", "right_hip", "right_knee"]
TAKES = {"09_06": CMU / "subject09" / "09_06.amc", "16_35": CMU / "subject16" / "16_35.amc"}
N_SYNTH, SYNTH_FRAMES, BURN = 20, 600, 60


@pytest.fixture(scope="module")
def takes() -> dict[str, AngleSeries]:
    return {k: longest_finite_run(load_mocap(str(p), fps=30.0).select(JOINTS)) for k, p in TAKES.items()}


def _fit(kind: str, series: AngleSeries, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return make_model(kind, random_state=0, **kw).fit(series)


def _share_leaving(model, series: AngleSeries) -> float:
    sims = [model.simulate(BURN + SYNTH_FRAMES, rng=k).crop(BURN) for k in range(N_SYNTH)]
    return float(np.mean([leaves_range(series, x) for x in sims]))


def test_the_margin_is_the_in_range_criterion_of_the_evaluation():
    assert RANGE_MARGIN_RAD == pytest.approx(np.radians(RANGE_MARGIN_DEG), abs=1e-12)


def test_reach_of_a_known_ar1_with_a_mean_input():
    # z(t) = 0.9 z(t-1) + e, e with mean 0.1 and sd 0.1: level 0.1 / (1 - 0.9) = 1, sd 0.1 / sqrt(0.19)
    rng = np.random.default_rng(0)
    e = 0.1 + 0.1 * rng.standard_normal((20000, 1))
    a, basis = np.array([[0.9]]), np.eye(1)
    assert ar_mean_shift(a, basis, e)[0] == pytest.approx(1.0, rel=0.02)
    sd = ar_stationary_sd(a, basis, e - e.mean(axis=0))[0]
    assert sd == pytest.approx(0.1 / np.sqrt(0.19), rel=0.02)
    # a sinusoid of amplitude 1 about 0: half range 1, sd 1/sqrt(2); its own reach 4/sqrt(2) = 2.83
    t = np.arange(300)
    s = AngleSeries(values=np.sin(2 * np.pi * t / 30)[:, None], fps=30.0, joint_names=("right_knee",))
    ratio = range_ratio(np.zeros(1), np.array([1 / np.sqrt(2)]), [s])
    assert ratio == pytest.approx(4 / np.sqrt(2) / (1 + RANGE_MARGIN_RAD), rel=0.01)


@pytest.mark.parametrize("take", sorted(TAKES))
def test_range_bound_keeps_600_frame_syntheses_in_range_where_the_sd_bound_did_not(takes, take):
    # measured (lds, seed 0; 20 syntheses of 600 frames): with the sd bound alone 16 (09_06) and 15
    # (16_35) of 20 leave the range 45 degrees past it; with the range bound none (radius 0.93, 0.90)
    s = takes[take]
    sd_only = _fit("lds", s, max_range_ratio=None)
    bounded = _fit("lds", s)
    assert _share_leaving(sd_only, s) >= 0.6
    assert _share_leaving(bounded, s) <= 0.05
    assert bounded.spectral_radius_ < sd_only.spectral_radius_ and bounded.order_ == sd_only.order_


@pytest.mark.parametrize("kind", ["ar-gauss", "lds-ica"])
def test_every_short_take_is_in_range_or_refused(takes, kind):
    # measured: ar-gauss 0 of 20 on both takes (radius 0.999 and 0.98), lds-ica 0 of 20 (0.93, 0.90)
    for s in takes.values():
        try:
            m = _fit(kind, s)
        except UnboundedModelError as exc:
            assert f"[{s.n_frames}] frames" in str(exc)
            continue
        assert _share_leaving(m, s) <= 0.05


@pytest.mark.parametrize("kind", ["lds", "ar-gauss"])
def test_a_model_no_cap_can_bring_in_range_is_refused_with_the_series_length(takes, kind):
    s = takes["16_35"]
    with pytest.raises(UnboundedModelError, match=r"cannot model series of \[41\] frames \(1\.4 s\).*"
                       r"allowed 0\.2.*needs a longer series"):
        _fit(kind, s, max_range_ratio=0.2)


@pytest.mark.slow
def test_ar_ml_bounds_its_maximum_likelihood_dynamics():
    # measured on 16_15 (118 frames): unbounded reach 0.82 at radius 0.999; with max_range_ratio=0.6
    # the ML lags are capped at radius 0.98 (reach 0.57) and B and the densities refitted with A held
    path = CMU / "subject16" / "16_15.amc"
    s = longest_finite_run(load_mocap(str(path), fps=30.0).select(JOINTS))
    m = _fit("ar-ml", s, max_range_ratio=0.6)
    shift = ar_mean_shift(m.A_, m.components_, m.residuals_)
    reach = range_ratio(m.mean_ + shift, ar_stationary_sd(m.A_, m.components_, m.residuals_), [s])
    assert reach <= 0.6 and m.spectral_radius_ <= 0.98 + 1e-9
    assert np.isfinite(m.loglik_) and _share_leaving(m, s) <= 0.05
