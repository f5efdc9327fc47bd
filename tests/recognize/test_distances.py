"""Model distances: known answers, invariances (state basis, ICA order and sign), symmetry, metric
properties, the two observability computations against each other, and bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vid2gait.errors import InputShapeError
from vid2gait.recognize import (
    LinearView,
    binet_cauchy_kernel,
    distance_matrix,
    input_distance,
    martin_distance,
    mean_distance,
    subspace_angles,
)
from vid2gait.recognize._matrix import DistanceOptions

JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")


def random_view(rng: np.random.Generator, n_states: int = 4, radius: float = 0.9,
                joints: tuple[str, ...] = JOINTS) -> LinearView:
    """A random stable system (eigenvalues inside ``radius``) with Laplace sources."""
    q, _ = np.linalg.qr(rng.normal(size=(n_states, n_states)))
    lam = radius * rng.uniform(0.3, 1.0, n_states)
    a = q @ np.diag(lam) @ q.T + 0.1 * rng.normal(size=(n_states, n_states))
    a *= radius / max(radius, np.max(np.abs(np.linalg.eigvals(a))) + 1e-3)
    c = rng.normal(size=(len(joints), n_states))
    g = rng.normal(size=(n_states, n_states))
    src = rng.laplace(size=(300, n_states))
    src[:, 0] = rng.exponential(size=300) - 1.0  # a skewed source
    return LinearView(a, c, g, rng.normal(size=len(joints)), src, joints, 30.0, "test")


def similar(view: LinearView, rng: np.random.Generator) -> LinearView:
    """The same system in a random state basis: A -> T A T^-1, C -> C T^-1, G -> T G."""
    t = rng.normal(size=view.A.shape) + 3 * np.eye(view.n_states)
    ti = np.linalg.inv(t)
    return replace(view, A=t @ view.A @ ti, C=view.C @ ti, G=t @ view.G)


def test_scalar_systems_have_the_known_angle() -> None:
    # O = [1, a, a^2, ...]: cos = sqrt((1 - a^2)(1 - b^2)) / (1 - a b) for an infinite horizon
    a, b = 0.8, 0.3
    va = LinearView(np.array([[a]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros(1), np.zeros((5, 1)),
                    ("left_knee",), 30.0, "test")
    vb = replace(va, A=np.array([[b]]))
    cos = np.sqrt((1 - a**2) * (1 - b**2)) / (1 - a * b)
    assert subspace_angles(va, vb, horizon=None)[0] == pytest.approx(np.arccos(cos), abs=1e-12)
    assert martin_distance(va, vb, horizon=None) == pytest.approx(np.sqrt(-2 * np.log(cos)), abs=1e-12)
    # finite horizon h: <O_a, O_b> = (1 - (ab)^h) / (1 - ab)
    h = 7
    cos_h = ((1 - (a * b) ** h) / (1 - a * b)) / np.sqrt((1 - a ** (2 * h)) / (1 - a**2)
                                                         * (1 - b ** (2 * h)) / (1 - b**2))
    assert subspace_angles(va, vb, horizon=h)[0] == pytest.approx(np.arccos(cos_h), abs=1e-7)


@pytest.mark.parametrize("horizon", [60, None])
def test_distance_to_itself_is_zero_and_basis_change_is_invisible(horizon: int | None) -> None:
    rng = np.random.default_rng(0)
    va, vb = random_view(rng), random_view(rng)
    va2 = similar(va, rng)
    # sqrt(-sum log cos^2) of cosines 1 - 1e-16 is ~1e-8: the self-distance is that rounding
    assert martin_distance(va, va2, horizon=horizon) < 1e-6
    assert np.max(subspace_angles(va, va2, horizon=horizon)) < 1e-6
    assert binet_cauchy_kernel(va, va2, horizon=horizon) == pytest.approx(1.0, abs=1e-12)
    d = martin_distance(va, vb, horizon=horizon)
    assert d > 0.1
    assert martin_distance(va2, vb, horizon=horizon) == pytest.approx(d, abs=1e-8)
    np.testing.assert_allclose(subspace_angles(va2, similar(vb, rng), horizon=horizon),
                               subspace_angles(va, vb, horizon=horizon), atol=1e-8)
    assert binet_cauchy_kernel(va2, vb, horizon=horizon) == pytest.approx(
        binet_cauchy_kernel(va, vb, horizon=horizon), abs=1e-8)
    assert input_distance(va2, vb) == pytest.approx(input_distance(va, vb), abs=1e-12)


def test_amplitude_and_input_scale_are_invisible() -> None:
    rng = np.random.default_rng(1)
    va, vb = random_view(rng), random_view(rng)
    louder = replace(va, C=3.0 * va.C, G=0.2 * va.G)
    assert martin_distance(louder, vb) == pytest.approx(martin_distance(va, vb), abs=1e-8)
    assert input_distance(replace(va, sources=5 * va.sources), vb) == pytest.approx(
        input_distance(va, vb), abs=1e-8)


def test_input_distance_ignores_order_and_sign_of_sources() -> None:
    rng = np.random.default_rng(2)
    va, vb = random_view(rng), random_view(rng)
    perm, signs = np.array([2, 0, 3, 1]), np.array([-1.0, 1.0, -1.0, -1.0])
    shuffled = replace(va, sources=va.sources[:, perm] * signs, G=va.G[:, perm] * signs)
    assert input_distance(va, shuffled) < 1e-8
    assert input_distance(shuffled, vb) == pytest.approx(input_distance(va, vb), abs=1e-8)
    # a Gaussian input is far from a skewed/Laplace one, and a fresh Laplace draw is near
    gauss = replace(va, sources=rng.normal(size=(300, 4)))
    fresh = replace(va, sources=np.column_stack([rng.exponential(size=300) - 1,
                                                 rng.laplace(size=(300, 3))]))
    assert input_distance(va, fresh) < 0.6 * input_distance(va, gauss)


def test_symmetric_and_metric_where_it_holds() -> None:
    rng = np.random.default_rng(3)
    views = [random_view(rng) for _ in range(6)]
    opts = DistanceOptions()
    for metric in ("martin", "subspace", "binet-cauchy", "input", "mean", "combined"):
        d = distance_matrix(views, metric=metric, options=opts)
        np.testing.assert_allclose(d, d.T, atol=1e-12)
        assert np.all(np.diag(d) == 0) and np.all(d[~np.eye(6, dtype=bool)] > 0)
    # geodesic distance on equal-rank subspaces and the kernel distance are metrics
    for metric in ("subspace", "binet-cauchy", "mean"):
        d = distance_matrix(views, metric=metric)
        for i in range(6):
            for j in range(6):
                assert np.all(d[i, j] <= d[i] + d[:, j] + 1e-9), metric


def test_matrix_agrees_with_pairwise_and_probe_rows() -> None:
    rng = np.random.default_rng(4)
    views = [random_view(rng, n_states=n) for n in (3, 4, 4, 5)]
    d = distance_matrix(views, metric="martin")
    for i in range(4):
        for j in range(4):
            # the matrix sets its diagonal to 0; a pairwise self-distance is rounding (~1e-8)
            tol = 1e-7 if i == j else 1e-9
            assert d[i, j] == pytest.approx(martin_distance(views[i], views[j]), abs=tol)
    rows = distance_matrix(views[:1], views, metric="martin")
    np.testing.assert_allclose(rows[0], d[0], atol=1e-7)
    rms = np.sqrt(np.mean((views[0].mean - views[1].mean) ** 2))
    assert mean_distance(views[0], views[1]) == pytest.approx(rms, abs=1e-15)


def test_finite_horizon_converges_to_the_infinite_one() -> None:
    rng = np.random.default_rng(5)
    va, vb = random_view(rng, radius=0.8), random_view(rng, radius=0.8)
    assert martin_distance(va, vb, horizon=400) == pytest.approx(martin_distance(va, vb, horizon=None),
                                                                 abs=1e-7)


def test_common_joints_are_compared_and_bad_input_is_named() -> None:
    rng = np.random.default_rng(6)
    va = random_view(rng)
    vb = random_view(rng, joints=("left_hip", "left_knee", "right_elbow", "right_shoulder"))
    assert martin_distance(va, vb) == pytest.approx(
        martin_distance(va.select(["left_hip", "left_knee"]), vb.select(["left_hip", "left_knee"])))
    other = random_view(rng, joints=("left_elbow", "right_elbow", "left_shoulder", "right_shoulder"))
    with pytest.raises(InputShapeError, match="share no joint"):
        martin_distance(va, other)
    with pytest.raises(ValueError, match="different frame rates .30 and 60 fps"):
        martin_distance(va, replace(vb, fps=60.0))
    unstable = replace(va, A=1.02 * np.eye(4))
    with pytest.raises(ValueError, match="spectral radius 1.020000"):
        martin_distance(unstable, va, horizon=None)
    assert np.isfinite(martin_distance(unstable, va, horizon=60))
    with pytest.raises(ValueError, match="1-frame horizon on 4 joints spans 4 dimensions"):
        martin_distance(va, va, horizon=1)  # C of rank 4: the whole output space at once
    with pytest.raises(ValueError, match="unknown metric 'gap'"):
        distance_matrix([va, va], metric="gap")
