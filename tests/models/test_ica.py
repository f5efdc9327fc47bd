"""fit_ica: separation at gait lengths (Amari index), sub- and super-Gaussian sources, warnings."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.errors import ConvergenceWarning, InputShapeError
from vid2gait.evaluate import amari_index
from vid2gait.models import fit_ica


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
    # 300 samples: Amari index ~0.05 (scripts/bench_models.py, 50 seeds); median of 5 below 0.07;
    # and no warning was raised (pytest turns warnings into errors)
    assert np.median(scores) < 0.07


def test_separation_improves_with_length():
    x, a = _mixture(9, 2000)
    res = fit_ica(x, rng=0)
    # 2000 samples: well separated (Amari < 0.05)
    assert amari_index(res.unmixing, a) < 0.05


def test_no_convergence_warns_once_with_a_vid2gait_warning():
    x, _ = _mixture(0, 100)
    msg = r"ICA did not converge in any of 3 runs on 100 samples x 4 features"
    with pytest.warns(ConvergenceWarning, match=msg):
        fit_ica(x, n_restarts=2, max_iter=1, tol=1e-12, rng=0)


def test_bad_shapes():
    with pytest.raises(InputShapeError, match="needs at least 6 samples; got 5"):
        fit_ica(np.random.default_rng(0).normal(size=(5, 4)))
