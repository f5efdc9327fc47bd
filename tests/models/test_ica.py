"""fit_ica: separation at gait lengths (Amari index), sub- and super-Gaussian sources, warnings."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.errors import ConvergenceWarning, InputShapeError
from vid2gait.evaluate import amari_index
from vid2gait.models import fit_ica
from vid2gait.models._ica_refine import ml_loss, ml_refine


def _mixture(seed: int, n: int):
    rng = np.random.default_rng(seed)
    s = np.column_stack([rng.laplace(size=n), rng.uniform(-1, 1, n), rng.laplace(size=n),
                         rng.uniform(-1, 1, n)])
    a = rng.normal(size=(4, 4))
    return s @ a.T, a


def test_separates_sub_and_super_gaussian_sources_at_300_samples():
    scores = []
    for seed in range(5):
        x, a = _mixture(seed, 300)
        res = fit_ica(x, rng=seed)
        assert res.converged
        scores.append(amari_index(res.unmixing, a))
        np.testing.assert_allclose(res.sources.std(axis=0), 1.0, atol=1e-9)
        np.testing.assert_allclose(res.sources @ res.mixing.T + res.mean, x, atol=1e-8)
    # 300 samples: Amari index ~0.034 (scripts/bench_models.py, 50 seeds); median of 5 below 0.07;
    # and no warning was raised (pytest turns warnings into errors)
    assert np.median(scores) < 0.07


def test_separation_improves_with_length():
    x, a = _mixture(9, 2000)
    res = fit_ica(x, rng=0)
    # 2000 samples: well separated (Amari < 0.05)
    assert amari_index(res.unmixing, a) < 0.05


def test_ml_refinement_lowers_the_amari_index_at_300_samples():
    refined, plain = [], []
    for seed in range(10):
        x, a = _mixture(seed, 300)
        res = fit_ica(x, rng=seed)
        assert res.refined and res.method.endswith("+ml")
        refined.append(amari_index(res.unmixing, a))
        plain.append(amari_index(fit_ica(x, refine=False, rng=seed).unmixing, a))
    # measured over these 10 seeds: 0.039 refined vs 0.054 without (50 seeds in bench_models.py part b:
    # 0.034 vs 0.051); bounds leave ~0.006 of margin for BLAS / library differences. Issue 4's goal
    # is <= 0.05.
    assert np.mean(refined) < 0.045
    assert np.mean(refined) < np.mean(plain) - 0.008


def test_ml_refinement_fits_the_source_shapes_and_never_raises_the_loss():
    x, a = _mixture(3, 2000)
    res = fit_ica(x, rng=0)
    order = np.argmax(np.abs(res.unmixing @ a), axis=1)  # true source behind each estimate
    shapes = res.shapes[np.argsort(order)]
    # sources 0, 2 Laplace (shape 1), 1, 3 uniform (shape -> infinity, grid capped at 40):
    # at 2000 samples the fitted shapes are within 0.3 of 1 and above 8 for the uniform ones
    np.testing.assert_allclose(shapes[[0, 2]], 1.0, atol=0.3)
    assert np.all(shapes[[1, 3]] > 8)
    # from a poor start (no unmixing at all) the refinement lowers the profile likelihood loss
    x0 = x - x.mean(axis=0)
    w0 = np.diag(1 / x0.std(axis=0))
    w, l0, l1, _ = ml_refine(w0, x0, max_iter=5)
    assert l1 < l0 and np.isclose(l0, ml_loss(w0, x0)) and np.isclose(l1, ml_loss(w, x0))
    # on Gaussian data (nothing to gain) it never returns a higher loss than its start
    g = np.random.default_rng(1).normal(size=(200, 3))
    g0 = fit_ica(g, refine=False, rng=0)
    _, l0, l1, _ = ml_refine(g0.unmixing, g - g.mean(axis=0))
    assert l1 <= l0


def test_no_convergence_warns_once_with_a_vid2gait_warning():
    x, _ = _mixture(0, 100)
    msg = r"ICA did not converge in any of 3 runs on 100 samples x 4 features"
    with pytest.warns(ConvergenceWarning, match=msg):
        fit_ica(x, n_restarts=2, max_iter=1, tol=1e-12, rng=0)


def test_bad_shapes():
    with pytest.raises(InputShapeError, match="needs at least 6 samples; got 5"):
        fit_ica(np.random.default_rng(0).normal(size=(5, 4)))
