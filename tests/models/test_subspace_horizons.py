"""SubspaceLDS horizons (future/past block rows), the default horizon, and the doubling DARE."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.linalg import block_diag

from vid2gait.errors import SequenceTooShortError
from vid2gait.models import SubspaceLDS, load
from vid2gait.models._subspace_id import _dare_doubling, kalman_gain
from vid2gait.synthetic import walk_angles

LAM = np.array([0.95 * np.exp(0.3j), 0.95 * np.exp(-0.3j), 0.8 * np.exp(1.1j), 0.8 * np.exp(-1.1j), 0.6])


def _system(seed: int, n: int = 3000) -> np.ndarray:
    """x(t+1) = A x + w, y = C x + v: eigenvalues LAM, 3 outputs, w ~ N(0, 0.5 I), v ~ N(0, 0.2 I)."""
    rng = np.random.default_rng(seed)
    r1 = 0.95 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    r2 = 0.8 * np.array([[np.cos(1.1), -np.sin(1.1)], [np.sin(1.1), np.cos(1.1)]])
    a = block_diag(r1, r2, [[0.6]])
    c = rng.normal(size=(3, 5))
    x = np.zeros(5)
    y = np.empty((n + 300, 3))
    w = rng.normal(size=(n + 300, 5)) * np.sqrt(0.5)
    v = rng.normal(size=(n + 300, 3)) * np.sqrt(0.2)
    for t in range(n + 300):
        y[t] = c @ x + v[t]
        x = a @ x + w[t]
    return y[300:]


def test_past_longer_than_future_recovers_the_eigenvalues(sysid):
    s = sysid.as_series(_system(0))
    m = SubspaceLDS(order=5, horizon=4, past=8).fit(s)
    assert (m.horizon_, m.past_) == (4, 8)
    # 3000 samples: CVA eigenvalue error ~ 0.02 on average (0.021 worst of 5 measured); allow 0.08
    assert sysid.match_error(np.linalg.eigvals(m.A_), LAM) < 0.08
    # singular values: min(past, future) * outputs canonical correlations, in [0, 1], decreasing
    sv = m.singular_values_
    assert sv.shape == (12,) and np.all(np.diff(sv) <= 1e-12) and 0 <= sv[-1] and sv[0] <= 1 + 1e-9
    assert m.summary()["past"] == 8


def test_default_horizon_grows_with_length_up_to_five(sysid):
    assert SubspaceLDS().fit(sysid.as_series(_system(1, n=2000))).horizon_ == 5  # 2000 // 11 capped
    m = SubspaceLDS().fit(walk_angles(80, rng=0))  # 8 joints: 80 // 26 = 3
    assert (m.horizon_, m.past_) == (3, 3)


def test_past_round_trip_and_models_saved_without_it(tmp_path):
    s = walk_angles(150, rng=1)
    m = SubspaceLDS(horizon=3, past=4).fit(s, rng=0)
    m.save(tmp_path / "m")
    r = load(tmp_path / "m")
    assert r.past_ == 4 and r.get_params()["past"] == 4
    np.testing.assert_array_equal(r.predict(s, k=5), m.predict(s, k=5))
    # a model directory written before `past` existed: past_ falls back to horizon_
    doc = json.loads((tmp_path / "m" / "model.json").read_text())
    del doc["state"]["past_"], doc["hyperparameters"]["past"]
    (tmp_path / "m" / "model.json").write_text(json.dumps(doc))
    assert load(tmp_path / "m").past_ == 3


def test_past_errors():
    msg = r"SubspaceLDS\(horizon=2, past=6\) on 8 joints needs at least 103 frames; got 80"
    with pytest.raises(SequenceTooShortError, match=msg):  # 1.5 * 8 rows * 8 joints + 7
        SubspaceLDS(horizon=2, past=6).fit(walk_angles(80, rng=0))
    with pytest.raises(ValueError, match="SubspaceLDS past must be >= 1; got 0"):
        SubspaceLDS(horizon=2, past=0).fit(walk_angles(100, rng=0))


def test_doubling_dare_matches_scipy():
    rng = np.random.default_rng(0)
    for _ in range(40):
        n, m = int(rng.integers(1, 9)), int(rng.integers(1, 6))
        a = rng.normal(size=(n, n))
        a *= rng.uniform(0.3, 1.2) / np.max(np.abs(np.linalg.eigvals(a)))  # some unstable A too
        c = rng.normal(size=(m, n))
        z = rng.normal(size=(n + m, n + m + 3))
        cov = z @ z.T / (n + m + 3)  # [[Q, S], [S^T, R]] positive definite
        q, s, r = cov[:n, :n], cov[:n, n:], cov[n:, n:]
        p = _dare_doubling(a, c, q, r, s)
        ref = sla.solve_discrete_are(a.T, c.T, q, r, s=s)
        # both are the stabilizing solution: agreement to rounding (1e-9 relative)
        np.testing.assert_allclose(p, ref, rtol=0, atol=1e-9 * max(1.0, np.abs(ref).max()))
        k, lam = kalman_gain(a, c, q, r, s)
        assert np.max(np.abs(np.linalg.eigvals(a - k @ c))) < 1  # the predictor is stable
        np.testing.assert_allclose(lam, c @ ref @ c.T + r, atol=1e-9 * max(1.0, np.abs(lam).max()))
