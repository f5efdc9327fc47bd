"""DynamicICA: blind deconvolution against the two-stage ar-ica estimate on systems with known A, B."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.errors import ConvergenceWarning, NotFittedError, SequenceTooShortError
from vid2gait.models import load
from vid2gait.models._ar import ARModel
from vid2gait.models._deconv import (
    _lag_matrix,
    amari_index_lags,
    demixing_from_ar,
    global_system,
    impulse_response,
    lagged_dependence,
    natural_gradient_deconvolution,
)
from vid2gait.models._dynamic_ica import DynamicICA

NAMES = ["j0", "j1", "j2", "j3"]


def coloured_ar2(rng, n, *, sources="uniform", radii=(0.97, 0.95, 0.9, 0.85)):
    """Four mixed resonant AR(2) channels (strongly coloured outputs) driven by non-Gaussian input.

    Returns the series z (n, 4), the true ``A = [A_1, A_2]`` and ``B``.
    """
    dim = len(radii)
    om = rng.uniform(0.05, 0.4, dim)
    r = np.asarray(radii)
    M = rng.standard_normal((dim, dim))
    Mi = np.linalg.inv(M)
    A = np.hstack([M @ np.diag(2 * r * np.cos(om)) @ Mi, M @ np.diag(-(r**2)) @ Mi])
    burn = 200
    u = rng.uniform(-np.sqrt(3), np.sqrt(3), (n + burn, dim))
    lap = rng.laplace(0, 1 / np.sqrt(2), (n + burn, dim))
    v = {"uniform": u, "laplace": lap, "mixed": np.where(np.arange(dim) < dim // 2, u, lap)}[sources]
    z = np.zeros((n + burn, dim))
    for t in range(2, n + burn):
        z[t] = A[:, :dim] @ z[t - 1] + A[:, dim:] @ z[t - 2] + M @ v[t - 1]
    return z[burn:], A, M


def _fit_both(z, seed, **kw):
    s = AngleSeries(z, fps=30, joint_names=NAMES)
    ar = ARModel(order=2, input="ica").fit(s, rng=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        dy = DynamicICA(order=2, rng=seed, **kw).fit(s)
    return ar, dy


@pytest.mark.parametrize("sources", ["uniform", "mixed"])
def test_beats_two_stage_on_short_coloured_series(sources):
    # the biased case: 200 frames of strongly coloured outputs (poles at radius 0.85-0.97)
    a_ar, a_dy, d_ar, d_dy = [], [], [], []
    for seed in range(5):
        rng = np.random.default_rng(seed)
        z, A, B = coloured_ar2(rng, 200 + 600, sources=sources)
        ar, dy = _fit_both(z[:200], seed)
        H = impulse_response(A, B, 20)
        a_ar.append(amari_index_lags(global_system(demixing_from_ar(ar.A_, ar.B_), H)))
        a_dy.append(amari_index_lags(global_system(dy.demixing_filter_, H)))
        # independence of the inputs recovered from 600 fresh frames (no in-sample orthogonality)
        held = AngleSeries(z[200:], fps=30, joint_names=NAMES)
        d_ar.append(lagged_dependence(ar.input_.sources(_resid(ar, held)), 10))
        d_dy.append(dy.score(held)["dependence"])
    a_ar, a_dy = np.array(a_ar), np.array(a_dy)
    # measured: uniform 0.53 -> 0.30, mixed 0.67 -> 0.52 (mean over seeds); require a 10 % gain on
    # the mean and no seed worse than the two-stage estimate by more than 0.02 (seed noise)
    assert a_dy.mean() <= 0.9 * a_ar.mean(), (a_ar, a_dy)
    assert np.all(a_dy <= a_ar + 0.02), (a_ar, a_dy)
    # held-out dependence: noise floor ~0.8/sqrt(600) = 0.033; allow 0.002 for sampling noise
    assert np.mean(d_dy) <= np.mean(d_ar) + 0.002, (d_ar, d_dy)


def _resid(model, series):
    z = (series.values - model.mean_) @ model.components_
    p = model.order_
    phi = np.hstack([z[p - i:len(z) - i] for i in range(1, p + 1)])
    return z[p:] - phi @ model.A_.T


def test_shape_adapts_to_sub_and_super_gaussian_sources():
    rng = np.random.default_rng(11)
    z, _, _ = coloured_ar2(rng, 400, sources="mixed")
    _, dy = _fit_both(z, 0)
    beta = np.sort(dy.beta_)
    # two Laplace (super-Gaussian, beta ~ 1) and two uniform (sub-Gaussian, beta large) sources
    assert beta[1] < 2.0 < beta[2]


def test_natural_gradient_increases_likelihood_and_truth_is_stationary():
    rng = np.random.default_rng(4)
    z, A, B = coloured_ar2(rng, 3000, sources="laplace")
    zs = [z - z.mean(0)]
    W_true = demixing_from_ar(A, B)
    res = natural_gradient_deconvolution(zs, W_true, max_iter=40)
    # monotone by construction (backtracking on an ascent direction)
    assert np.all(np.diff(res.objective) >= -1e-12)
    # at 3000 frames the ML stays near the truth: measured 0.066; each of the 4 x 4 x 20 taps of the
    # global system carries a ~1/sqrt(3000) estimation error, and the L1 index sums them (floor ~0.05)
    assert amari_index_lags(global_system(res.W, impulse_response(A, B, 20))) < 0.1
    # the exact filter gives an identity global system
    assert amari_index_lags(global_system(W_true, impulse_response(A, B, 20))) < 1e-10


def test_measures_exact_cases():
    G = np.zeros((5, 3, 3))
    G[2] = np.array([[0, 2.0, 0], [0, 0, -1.0], [0.5, 0, 0]])
    assert amari_index_lags(G) == 0.0
    G[3, 0, 0] = 1.0  # energy leaking to another lag: row 0 and column 0 each add 0.5, / (2 * 3 * 2)
    assert amari_index_lags(G) == pytest.approx(1.0 / 12.0)
    u = np.random.default_rng(0).laplace(size=(20000, 3))
    assert lagged_dependence(u, 5) < 0.01  # ~0.8/sqrt(20000) = 0.006 for independent white input
    assert _lag_matrix([np.arange(10.0)[:, None]], 2).shape == (8, 3)


def test_save_load_simulate_score(tmp_path):
    rng = np.random.default_rng(2)
    z, _, _ = coloured_ar2(rng, 250, sources="uniform")
    s = AngleSeries(z, fps=30, joint_names=NAMES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = DynamicICA(order=2, n_lags=6, rng=0).fit(s)
    assert m.C_.shape == (4, 8) and m.mixing_filter_.shape == (6, 4, 4)
    np.testing.assert_allclose(m.mixing_filter_[0], m.B_)
    m.save(tmp_path / "d")
    m2 = load(tmp_path / "d")
    assert isinstance(m2, DynamicICA) and m2.n_lags == 6
    np.testing.assert_allclose(m2.A_, m.A_)
    np.testing.assert_allclose(m2.simulate(40, rng=3).values, m.simulate(40, rng=3).values)
    sc = m2.score(s)
    assert set(sc) >= {"residual_rms_deg", "kl", "prediction_rms_deg", "dependence"}
    assert m2.spectral_radius_ < 1


def test_errors():
    with pytest.raises(NotFittedError, match="not fitted"):
        DynamicICA().simulate(10)
    s = AngleSeries(np.random.default_rng(0).normal(size=(100, 4)), fps=30, joint_names=NAMES)
    with pytest.raises(ValueError, match="n_lags must be a positive int; got 0"):
        DynamicICA(n_lags=0).fit(s)
    with pytest.raises(ValueError, match="lr must be a positive number; got -1"):
        DynamicICA(lr=-1).fit(s)
    with pytest.raises(SequenceTooShortError, match=r"DynamicICA\(order=3\) on 4 joints needs at least"):
        DynamicICA(order=3).fit(AngleSeries(np.random.default_rng(0).normal(size=(10, 4)), fps=30,
                                            joint_names=NAMES))
    with pytest.warns(ConvergenceWarning, match="did not converge in max_iter=1"):
        DynamicICA(max_iter=1).fit(s)
