"""SubspaceLDS: a known 5-state system (eigenvalues, order, innovation covariance), gaits, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import block_diag

from vid2gait.errors import NotFittedError, SequenceTooShortError
from vid2gait.models import SubspaceLDS, load
from vid2gait.synthetic import walk_angles

LAM = np.array([0.95 * np.exp(0.3j), 0.95 * np.exp(-0.3j), 0.8 * np.exp(1.1j), 0.8 * np.exp(-1.1j), 0.6])


def _innovation_system(seed: int, n: int = 3000):
    """x(t+1) = A x + w, y = C x + v (w ~ N(0, 0.5 I), v ~ N(0, 0.2 I)); returns y and the true
    steady-state innovation covariance C P C^T + R from the Riccati equation."""
    from scipy.linalg import solve_discrete_are

    rng = np.random.default_rng(seed)
    r1 = 0.95 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    r2 = 0.8 * np.array([[np.cos(1.1), -np.sin(1.1)], [np.sin(1.1), np.cos(1.1)]])
    a = block_diag(r1, r2, [[0.6]])
    c = rng.normal(size=(3, 5))
    q, r = 0.5 * np.eye(5), 0.2 * np.eye(3)
    p = solve_discrete_are(a.T, c.T, q, r)
    lam = c @ p @ c.T + r
    x = np.zeros(5)
    y = np.empty((n + 300, 3))
    w = rng.normal(size=(n + 300, 5)) * np.sqrt(0.5)
    v = rng.normal(size=(n + 300, 3)) * np.sqrt(0.2)
    for t in range(n + 300):
        y[t] = c @ x + v[t]
        x = a @ x + w[t]
    return y[300:], lam


def test_known_system_eigenvalues_order_and_innovation_cov(sysid):
    y, lam = _innovation_system(0)
    m = SubspaceLDS(horizon=5).fit(sysid.as_series(y))
    assert m.order_ == 5  # order chosen from the canonical correlations
    # 3000 samples: eigenvalue error of CVA subspace ID ~ 0.02 on average; allow 0.08 on the worst one
    assert sysid.match_error(np.linalg.eigvals(m.A_), LAM) < 0.08
    # innovation covariance within 10 % of the Riccati truth (sampling error ~ sqrt(2/3000) ~ 3 %)
    np.testing.assert_allclose(m.innovation_cov_, lam, rtol=0.1, atol=0.1 * np.abs(lam).max())
    # one-step predictions leave residuals with the innovation variance (same 10 %)
    res = y[20:] - m.predict(sysid.as_series(y))[20:]
    np.testing.assert_allclose(res.var(axis=0), np.diag(lam), rtol=0.1)
    assert m.singular_values_.shape == (15,) and np.all(np.diff(m.singular_values_) <= 1e-12)


def test_given_order_and_ica_input(sysid):
    y, _ = _innovation_system(1, n=1500)
    m = SubspaceLDS(order=5, horizon=4, input="ica").fit(sysid.as_series(y), rng=0)
    assert m.A_.shape == (5, 5) and m.C_.shape == (3, 5) and m.K_.shape == (5, 3)
    assert m.B_.shape == (3, 3)
    np.testing.assert_allclose(m.sources_.std(axis=0), 1.0, atol=1e-6)


def test_walk_is_stable_and_periodic():
    s = walk_angles(200, rng=0, stride_hz=0.9)
    m = SubspaceLDS().fit(s)
    assert m.spectral_radius_ < 1
    ev = [e for e in m.summary()["eigenvalues"] if e["frequency_hz"] > 0.3]
    assert abs(ev[0]["frequency_hz"] - 0.9) < 0.1  # the leading oscillation is the stride (+-0.1 Hz)
    sim = m.simulate(600, rng=0)
    assert sim.values.shape == (600, 8) and np.isfinite(sim.values).all()
    np.testing.assert_array_equal(sim.values[: m.horizon_], s.values[: m.horizon_])
    # a stable simulation keeps the amplitude of the gait: per-joint std within a factor 2
    ratio = sim.values[100:].std(axis=0) / s.values.std(axis=0)
    assert np.all((ratio > 0.5) & (ratio < 2.0))


def test_principal_components_fit_short_runs():
    s = walk_angles(40, rng=3)  # 40 frames: too short for 8 joints, enough for 4 components
    m = SubspaceLDS(n_components=4).fit(s)
    assert m.components_.shape == (8, 4) and m.C_.shape == (8, m.order_) and m.B_.shape == (4, 4)
    assert m.spectral_radius_ < 1
    sim = m.simulate(120, rng=0)
    assert np.isfinite(sim.values).all() and sim.values.shape == (120, 8)
    # the innovation covariance has the rank of the component space
    assert np.linalg.matrix_rank(m.innovation_cov_, tol=1e-10) == 4
    msg = r"SubspaceLDS\(horizon=2\) on 4 principal components needs at least 27 frames"
    with pytest.raises(SequenceTooShortError, match=msg):
        SubspaceLDS(n_components=4).fit(walk_angles(20, rng=0))


@pytest.mark.parametrize("inp,k", [("gaussian", None), ("ica", None), ("ica", 0.99)])
def test_save_load_round_trip_is_exact(tmp_path, inp, k):
    s = walk_angles(120, rng=1)
    m = SubspaceLDS(input=inp, n_components=k).fit(s, rng=0)
    m.save(tmp_path / "m")
    r = load(tmp_path / "m")
    assert isinstance(r, SubspaceLDS)
    for name in ("A_", "C_", "K_", "innovation_cov_", "B_"):
        np.testing.assert_array_equal(getattr(r, name), getattr(m, name))
    np.testing.assert_array_equal(r.simulate(50, rng=2).values, m.simulate(50, rng=2).values)
    np.testing.assert_array_equal(r.predict(s, k=5), m.predict(s, k=5))


def test_errors():
    msg = r"SubspaceLDS\(horizon=2\) on 8 joints needs at least 51 frames; got 40"
    with pytest.raises(SequenceTooShortError, match=msg):
        SubspaceLDS().fit(walk_angles(40, rng=0))
    with pytest.raises(ValueError, match="order must be in 1..8 for horizon 2 on 8 joints; got 20"):
        SubspaceLDS(order=20, horizon=2).fit(walk_angles(100, rng=0))
    with pytest.raises(NotFittedError, match="SubspaceLDS is not fitted yet"):
        SubspaceLDS().simulate(10)
