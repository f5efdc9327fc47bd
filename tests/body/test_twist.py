from __future__ import annotations

import numpy as np
import pytest

from vid2gait.body import adjoint, exp, hat, log, revolute_twist, vee
from vid2gait.errors import InputShapeError


def _rand_twist(rng, angle):
    w = rng.normal(size=3)
    w = w / np.linalg.norm(w) * angle
    return np.concatenate([rng.normal(size=3), w])


def test_exp_zero_is_identity():
    # exactly the identity (no Taylor error at exactly zero)
    assert np.array_equal(exp(np.zeros(6)), np.eye(4))
    assert np.array_equal(log(np.eye(4)), np.zeros(6))


def test_hat_vee_round_trip():
    rng = np.random.default_rng(0)
    xi = rng.normal(size=(5, 6))
    np.testing.assert_array_equal(vee(hat(xi)), xi)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-3, 0.7, 2.5, np.pi - 1e-3, np.pi - 1e-6])
def test_exp_log_round_trip(angle):
    rng = np.random.default_rng(1)
    for _ in range(5):
        xi = _rand_twist(rng, angle)
        g = exp(xi)
        R = g[:3, :3]
        # rotation block orthonormal to double precision
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        back = log(g)
        # near pi the axis comes from the symmetric part: 1e-8 absolute is ~1e4 eps / sin(theta)
        tol = 1e-8 if angle > 3.0 else 1e-12
        np.testing.assert_allclose(back, xi, atol=tol, rtol=0)
        np.testing.assert_allclose(exp(back), g, atol=1e-12)


def test_exp_matches_series_and_revolute_form():
    from scipy.linalg import expm

    rng = np.random.default_rng(2)
    for angle in (1e-7, 0.3, 2.0):
        xi = _rand_twist(rng, angle)
        # matrix exponential by scipy as an independent reference, to 1e-12
        np.testing.assert_allclose(exp(xi), expm(hat(xi)), atol=1e-12)
    q = np.array([0.3, -1.0, 0.2])
    tw = revolute_twist([0, 0, 1], q)
    g = exp(tw, 0.8)
    # a revolute joint keeps its centre fixed
    np.testing.assert_allclose(g[:3, :3] @ q + g[:3, 3], q, atol=1e-14)


def test_batched_exp():
    rng = np.random.default_rng(3)
    xi = rng.normal(size=(4, 3, 6))
    G = exp(xi)
    assert G.shape == (4, 3, 4, 4)
    np.testing.assert_allclose(G[2, 1], exp(xi[2, 1]), atol=1e-15)
    np.testing.assert_allclose(log(G), np.stack([log(g) for g in G.reshape(-1, 4, 4)]).reshape(4, 3, 6),
                               atol=1e-15)


def test_adjoint_conjugation():
    rng = np.random.default_rng(4)
    g = exp(rng.normal(size=6))
    xi = rng.normal(size=6)
    np.testing.assert_allclose(hat(adjoint(g) @ xi), g @ hat(xi) @ np.linalg.inv(g), atol=1e-12)


def test_bad_shapes():
    with pytest.raises(InputShapeError, match=r"xi must have shape \(\.\.\., 6\); got \(5,\)"):
        exp(np.zeros(5))
    with pytest.raises(InputShapeError, match=r"non-zero 3-vector"):
        revolute_twist([0, 0, 0], [0, 0, 0])
