"""``ar-ml``: the AR gait model by joint maximum likelihood, against the two-stage ``ar-ica`` on known
systems, and on a real walk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.errors import SequenceTooShortError
from vid2gait.models import ARMLModel, ARModel, fit_many, innovation_loglik, load, make_model
from vid2gait.models._known_systems import fit_figures, known_system

FIXTURES = Path(__file__).absolute().parents[2] / "fixtures" / "mocap" / "cmu"
FAST = {"max_iter": 60}  # L-BFGS iterations: the figures below hold from about 30 on (bench_ar_ml.py)


@pytest.fixture(scope="module")
def figures():
    """ar-ica and ar-ml figures on 3 draws of a 4-source system (Laplace, uniform, bimodal, Laplace),
    500 frames each."""
    out = []
    for seed in range(3):
        ks = known_system(500, seed=seed)
        two = ARModel(1, input="ica").fit(ks.series, rng=0)
        ml = ARMLModel(1, random_state=0, **FAST).fit(ks.series)
        old = ARMLModel(1, random_state=0, sigma_prior=0.1, density_starts="quantiles", **FAST).fit(ks.series)
        out.append((fit_figures(two, ks), fit_figures(ml, ks), ml, fit_figures(old, ks)))
    return out


def _mean(figs, i, key):
    return float(np.mean([f[i][key] for f in figs]))


def test_ml_beats_two_stage_on_eigenvalues_and_densities(figures):
    # measured (3 draws): eigenvalue error 0.076 -> 0.046, density KL 0.133 -> 0.048 nats
    assert _mean(figures, 1, "eig_error") <= _mean(figures, 0, "eig_error")
    assert _mean(figures, 1, "eig_error") < 0.06
    assert _mean(figures, 1, "density_kl") < 0.5 * _mean(figures, 0, "density_kl")
    assert _mean(figures, 1, "density_kl") < 0.08


def test_ml_unmixing_is_as_good_as_ica(figures):
    # measured: Amari index 0.028 (ar-ica) and 0.023 (ar-ml; 0.029 before the scale start chosen by
    # held-out likelihood and the wider variance prior, SIGMA_PRIOR 0.1 -> 0.3): no worse than ar-ica
    assert _mean(figures, 1, "amari") <= _mean(figures, 0, "amari")
    assert _mean(figures, 1, "amari") < 0.03


def test_scale_start_and_wider_prior_lower_the_amari_index(figures):
    # the quantile start alone with the narrow prior (SIGMA_PRIOR 0.1; the registry's gait ar-ml):
    # Amari 0.029, above ar-ica's 0.028; the class's defaults 0.023 (24 draws: docs/ar_ml.md)
    assert _mean(figures, 1, "amari") < _mean(figures, 3, "amari") - 0.003
    assert _mean(figures, 3, "amari") > _mean(figures, 0, "amari")


def test_ml_raises_the_likelihood_it_maximises(figures):
    for _, _, ml, _ in figures:
        assert ml.ml_improved_ and ml.loglik_ > ml.loglik_start_
        assert ml.spectral_radius_ < 0.995
        # the training sources are scaled to unit variance; the zero-mean densities fit them: their
        # variance within 20 % of 1 (measured 0.96-1.00)
        assert np.allclose(np.sqrt(np.mean(ml.sources_**2, axis=0)), 1, atol=1e-9)
        assert all(abs(d.var() - 1) < 0.2 and abs(d.mean()) < 1e-9 for d in ml.densities_)
        # draws stay within the training sources' range, as a histogram's do
        for i, d in enumerate(ml.densities_):
            assert np.allclose([d.low, d.high], [ml.sources_[:, i].min(), ml.sources_[:, i].max()])
            x = d.sample(5000, rng=i)
            assert x.min() >= d.low and x.max() <= d.high


def test_same_data_and_seed_give_the_same_model_bit_for_bit(tmp_path):
    ks = known_system(300, seed=5)  # a known system, not a gait: no range bound (GAIT_RANGE)
    a = make_model("ar-ml", order=1, random_state=3, max_iter=40, max_range_ratio=None).fit(ks.series)
    b = make_model("ar-ml", order=1, random_state=3, max_iter=40, max_range_ratio=None).fit(ks.series)
    assert np.array_equal(a.A_, b.A_) and np.array_equal(a.B_, b.B_)
    assert all(np.array_equal(x.means, y.means) and np.array_equal(x.scales, y.scales)
               for x, y in zip(a.densities_, b.densities_))
    assert np.array_equal(a.simulate(100, rng=0).values, b.simulate(100, rng=0).values)
    # fit(rng=...) overrides random_state as the CLI's --seed does
    c = make_model("ar-ml", order=1, random_state=99, max_iter=40, max_range_ratio=None).fit(ks.series, rng=3)
    assert np.array_equal(a.A_, c.A_)


def test_save_and_load_round_trip(tmp_path):
    ks = known_system(300, seed=1)
    m = ARMLModel(2, random_state=0, max_iter=30).fit(ks.series)
    loaded = load(m.save(tmp_path / "m"))
    assert isinstance(loaded, ARMLModel) and loaded.get_params() == m.get_params()
    assert np.array_equal(loaded.simulate(50, rng=1).values, m.simulate(50, rng=1).values)
    assert loaded.score(ks.series) == m.score(ks.series)
    assert loaded.summary()["ml_improved"] == m.ml_improved_


def test_fit_many_batches_and_matches_each_fit():
    items = [known_system(n, seed=s).series for s, n in enumerate((300, 400, 350))]
    models = fit_many(items, random_state=0, order=1, max_iter=60)
    assert len(models) == 3 and all(m.ml_improved_ for m in models)
    # the same start as fit_many's second item (its ICA seeded by the second child of random_state)
    alone = ARMLModel(1, max_iter=60).fit(items[1], rng=np.random.default_rng(
        np.random.SeedSequence(0).spawn(3)[1]))
    # the batched L-BFGS (one line search for the summed objective) converges more slowly than the fit
    # alone: here 0.010 nats per frame below it (bench_ar_ml.py part b, 16 series: median 0.007, at most
    # 0.03); allow 0.03, and it must still have climbed above its start
    assert abs(models[1].loglik_ - alone.loglik_) < 0.03
    assert models[1].loglik_ > models[1].loglik_start_
    assert abs(innovation_loglik(models[1], items[1]) - models[1].loglik_) < 1e-9
    with pytest.raises(SequenceTooShortError, match="needs at least"):
        fit_many([items[0], items[0].crop(0, 3)], order=1)


def test_held_out_likelihood_on_a_real_walk_is_finite_and_not_below_ar_ica():
    from vid2gait.mocap import load_mocap

    walk = load_mocap(FIXTURES / "subject16" / "16_15.amc").select(
        ["right_shoulder", "right_elbow", "right_hip", "right_knee"])  # 118 frames at 30 Hz
    train, test = walk.crop(0, 85), walk.crop(85, walk.n_frames)
    ica = make_model("ar-ica", order=2).fit(train, rng=0)
    ml = make_model("ar-ml", order=2, max_iter=100).fit(train, rng=0)
    ll_ica, ll_ml = innovation_loglik(ica, test), innovation_loglik(ml, test)
    assert np.isfinite(ll_ml) and ml.ml_improved_
    # measured on the last 33 frames: 12.48 (ar-ml) against 6.41 (ar-ica) nats per frame; the smooth
    # mixtures do not lose on held-out frames where a histogram is floored outside its range
    assert ll_ml >= ll_ica


def test_bad_parameters_and_series_are_named():
    s = known_system(200, seed=0).series
    with pytest.raises(ValueError, match="n_mixture must be a positive int; got 0"):
        ARMLModel(n_mixture=0).fit(s)
    with pytest.raises(ValueError, match="max_iter must be an int >= 0"):
        ARMLModel(max_iter=-1).fit(s)
    with pytest.raises(ValueError, match="sigma_prior must be a positive number; got 0"):
        ARMLModel(sigma_prior=0).fit(s)
    with pytest.raises(ValueError, match="density_starts must be .*; got 'kde'"):
        ARMLModel(density_starts="kde").fit(s)
    short = AngleSeries(values=s.values[:4], fps=30.0, joint_names=s.joint_names)
    with pytest.raises(SequenceTooShortError, match=r"ARMLModel\(order=1\) on 4 joints needs at least"):
        ARMLModel(1).fit(short)
