"""ARModel: known systems (eigenvalues, mixing), stability, order choice, simulate/predict, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.errors import ModelFormatError, NonFiniteError, NotFittedError, SequenceTooShortError
from vid2gait.evaluate import amari_index
from vid2gait.models import ARModel, load
from vid2gait.synthetic import walk_angles


def test_ar1_eigenvalues_match_the_simulated_system(ar1_system, sysid):
    a, lam = ar1_system
    rng = np.random.default_rng(0)
    y = sysid.simulate_ar([a], np.eye(4), rng.normal(size=(3200, 4)))
    m = ARModel(order=1, stable=False).fit(sysid.as_series(y))
    # 3000 samples: LS eigenvalue error ~ 1/sqrt(n) ~ 0.02; allow 0.03
    assert sysid.match_error(np.linalg.eigvals(m.A_), lam) < 0.03
    assert m.A_.shape == (4, 4)
    assert abs(m.spectral_radius_ - 0.95) < 0.03


def test_ar2_companion_eigenvalues_and_auto_order(sysid):
    rng = np.random.default_rng(1)
    a1 = np.diag([1.6, 0.5])
    a2 = np.diag([-0.9, 0.0])  # x: 1.6x - 0.9x: poles 0.8 +- 0.51i (|.|=0.949); y: AR(1) at 0.5
    y = sysid.simulate_ar([a1, a2], np.eye(2), rng.normal(size=(2200, 2)))
    m = ARModel(order="auto", stable=False).fit(sysid.as_series(y))
    assert m.order_ == 2  # BIC picks the true order at 2000 samples
    lam = np.array([0.8 + 0.5099j, 0.8 - 0.5099j, 0.5, 0.0])
    # eigenvalues of the companion matrix; 2000 samples: within 0.05
    assert sysid.match_error(np.linalg.eigvals(m.companion_), lam) < 0.05
    assert m.A_.shape == (2, 4)


@pytest.mark.parametrize("kind", ["laplace", "uniform"])
def test_ica_input_recovers_mixing_and_source_densities(kind, sysid):
    rng = np.random.default_rng(2)
    n = 3000
    if kind == "laplace":
        v = rng.laplace(size=(n + 200, 3)) / np.sqrt(2)
    else:
        v = rng.uniform(-np.sqrt(3), np.sqrt(3), size=(n + 200, 3))
    b = np.array([[1.0, 0.5, 0.2], [0.3, 1.0, -0.4], [-0.2, 0.6, 1.0]])
    a = 0.8 * np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    y = sysid.simulate_ar([a], b, v)
    m = ARModel(order=1, input="ica").fit(sysid.as_series(y), rng=0)
    # 3000 samples: Amari index of the estimated mixing vs the true one below 0.1 (issue 4)
    assert amari_index(np.linalg.inv(m.B_), b) < 0.1
    # recovered sources: unit variance, and their histogram density is close to the truth
    s = m.sources_
    np.testing.assert_allclose(s.std(axis=0), 1.0, atol=1e-6)
    from scipy import stats

    from vid2gait.evaluate import kl_divergence

    if kind == "laplace":
        truth = stats.laplace(scale=1 / np.sqrt(2))
    else:
        truth = stats.uniform(-np.sqrt(3), 2 * np.sqrt(3))
    # KL(sources || true density) < 0.05 nats: the estimator's bias at 3000 samples is ~0.005
    for i in range(3):
        assert kl_divergence(s[:, i], truth) < 0.05
    # the Gaussian model sees the same residuals as non-Gaussian: its KL is clearly larger for Laplace
    if kind == "laplace":
        g = ARModel(order=1).fit(sysid.as_series(y))
        assert g.score(sysid.as_series(y))["kl"] > 3 * m.score(sysid.as_series(y))["kl"]


def test_stable_fit_scales_eigenvalues_and_keeps_frequencies(sysid):
    rng = np.random.default_rng(3)
    a = sysid.rotation_block(1.02, 0.3)  # explosive oscillation
    y = sysid.simulate_ar([a], 0.01 * np.eye(2), rng.normal(size=(150, 2)), burn=0)
    y = y + 0.001 * rng.normal(size=y.shape)
    raw = ARModel(order=1, stable=False).fit(sysid.as_series(y))
    fixed = ARModel(order=1, max_radius=0.99).fit(sysid.as_series(y))
    assert raw.spectral_radius_ > 1.0
    assert fixed.spectral_radius_ == pytest.approx(0.99, abs=1e-9)
    # the scaling keeps each mode's frequency: angles of the eigenvalues agree to 1e-9
    ang = lambda m: np.sort(np.abs(np.angle(np.linalg.eigvals(m.companion_))))  # noqa: E731
    np.testing.assert_allclose(ang(fixed), ang(raw), atol=1e-9)
    sim = fixed.simulate(2000, rng=0).values
    assert np.isfinite(sim).all() and np.abs(sim).max() < 100 * np.abs(y).max()


def test_walk_model_is_stable_and_keeps_the_stride_frequency():
    s = walk_angles(150, rng=0, stride_hz=0.9)
    m = ARModel(order="auto").fit(s)
    assert m.spectral_radius_ < 1
    # the slowest oscillatory eigenvalue with the largest modulus sits at the stride frequency (+-0.1 Hz)
    ev = [e for e in m.summary()["eigenvalues"] if e["frequency_hz"] > 0.3]
    assert abs(ev[0]["frequency_hz"] - 0.9) < 0.1


def test_holdout_order_keeps_the_stride_of_a_walk():
    from vid2gait.evaluate import stride_frequency
    from vid2gait.models import MODEL_KINDS

    s = walk_angles(150, rng=4, stride_hz=0.9)
    m = MODEL_KINDS["ar-gauss"]().fit(s)
    assert m.order_ >= 2 and m.spectral_radius_ <= 0.999 + 1e-12
    f = [stride_frequency(m.simulate(150, rng=r)).frequency_hz for r in range(3)]
    # the synthesized walks keep the stride frequency within 0.1 Hz (real mocap: see bench_models.py)
    assert np.max(np.abs(np.array(f) - 0.9)) < 0.1
    with pytest.raises(ValueError, match="order_criterion must be 'bic' or 'holdout'; got 'aic'"):
        ARModel(order="auto", order_criterion="aic").fit(s)


def test_several_series_do_not_regress_across_boundaries():
    s = walk_angles(90, rng=1)
    one = ARModel(order=2).fit(s)
    two = ARModel(order=2).fit([s, s])
    # the same normal equations twice: identical A (a regression across the seam would differ)
    np.testing.assert_allclose(two.A_, one.A_, atol=1e-10)
    assert two.residuals_.shape[0] == 2 * one.residuals_.shape[0]


def test_simulate_and_predict_contracts():
    s = walk_angles(120, rng=2)
    m = ARModel(order=3).fit(s)
    sim = m.simulate(200, rng=5)
    assert sim.values.shape == (200, 8) and sim.fps == s.fps and sim.joint_names == s.joint_names
    np.testing.assert_array_equal(sim.values[:3], s.values[:3])  # starts from the training frames
    np.testing.assert_array_equal(m.simulate(200, rng=5).values, sim.values)  # same rng, same output
    assert not np.array_equal(m.simulate(200, rng=6).values, sim.values)
    init = s.values[50:53]
    np.testing.assert_array_equal(m.simulate(10, rng=0, initial=init).values[:3], init)
    p1 = m.predict(s, k=1)
    assert np.isnan(p1[:3]).all() and np.isfinite(p1[3:]).all()
    assert np.isnan(m.predict(s, k=5)[:7]).all() and np.isfinite(m.predict(s, k=5)[7:]).all()


def test_noise_free_ar_is_predicted_exactly(sysid):
    # a sustained rotation over whole periods: the sample mean is exactly the offset added below
    a = sysid.rotation_block(1.0, 2 * np.pi / 20)
    y = np.zeros((100, 2))
    y[0] = [1.0, 0.0]
    for t in range(1, 100):
        y[t] = a @ y[t - 1]
    y = y + 5.0  # a mean to remove and add back
    m = ARModel(order=1, stable=False).fit(sysid.as_series(y))
    for k in (1, 5):
        pred = m.predict(sysid.as_series(y), k=k)
        # exact system, no noise: k-step predictions reproduce the data to 1e-9 rad
        np.testing.assert_allclose(pred[k:], y[k:], atol=1e-9)


@pytest.mark.parametrize("params", [{}, {"input": "ica"}, {"input": "ica", "density": "kde"},
                                    {"order": "auto", "n_components": 0.99}])
def test_save_load_round_trip_is_exact(tmp_path, params):
    s = walk_angles(100, rng=3)
    m = ARModel(**params).fit(s, rng=0)
    m.save(tmp_path / "m")
    r = load(tmp_path / "m")
    assert isinstance(r, ARModel) and r.get_params() == m.get_params()
    np.testing.assert_array_equal(r.A_, m.A_)
    np.testing.assert_array_equal(r.B_, m.B_)
    np.testing.assert_array_equal(r.simulate(80, rng=4).values, m.simulate(80, rng=4).values)
    assert r.score(s) == m.score(s)


def test_load_refuses_another_format_version(tmp_path):
    ARModel().fit(walk_angles(60, rng=0)).save(tmp_path / "m")
    doc = json.loads((tmp_path / "m" / "model.json").read_text())
    doc["format_version"] = 99
    (tmp_path / "m" / "model.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFormatError, match="'ar' format version 99"):
        load(tmp_path / "m")
    doc["kind"] = "hmm"
    (tmp_path / "m" / "model.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFormatError, match="unknown kind 'hmm'"):
        load(tmp_path / "m")


def test_bad_input_errors():
    s = walk_angles(15, rng=0)
    msg = r"ARModel\(order=4\) on 8 joints needs at least 37 frames; got 15"
    with pytest.raises(SequenceTooShortError, match=msg):
        ARModel(order=4).fit(s)
    v = walk_angles(60, rng=0).values.copy()
    v[40, 3] = np.nan
    with pytest.raises(NonFiniteError, match=r"1 NaN values \(first: frame 40, 'left_knee'\)"):
        ARModel().fit(AngleSeries(v, fps=30))
    v = walk_angles(60, rng=0).values.copy()
    v[:, 1] = 0.3
    with pytest.raises(ValueError, match=r"joints \['left_elbow'\] are constant"):
        ARModel().fit(AngleSeries(v, fps=30))
    with pytest.raises(ValueError, match="input must be 'gaussian' or 'ica'; got 'laplace'"):
        ARModel(input="laplace").fit(walk_angles(60, rng=0))
    with pytest.raises(ValueError, match="order must be a positive int or 'auto'; got 0"):
        ARModel(order=0).fit(walk_angles(60, rng=0))


def test_not_fitted_errors(tmp_path):
    m = ARModel()
    for call in (lambda: m.simulate(10), lambda: m.score(walk_angles(30, rng=0)),
                 lambda: m.save(tmp_path / "x"), lambda: m.B_):
        with pytest.raises(NotFittedError, match="ARModel is not fitted yet"):
            call()
