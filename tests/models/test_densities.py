"""Input densities: histogram (Freedman-Diaconis, inverse-CDF sampling), KDE, and the KL estimator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from vid2gait.evaluate import kl_divergence
from vid2gait.models import GaussianDensity, HistogramDensity, KDEDensity


@pytest.mark.parametrize("cls", [HistogramDensity, KDEDensity])
def test_samples_follow_the_fitted_density(cls):
    rng = np.random.default_rng(0)
    x = rng.laplace(size=2000)
    d = cls.fit(x)
    grid = np.linspace(x.min() - 3, x.max() + 3, 4001)
    # the pdf integrates to 1 (Riemann sum on a fine grid, error < 1e-3)
    assert abs(np.sum(d.pdf(grid)) * (grid[1] - grid[0]) - 1) < 1e-3
    assert np.all(np.diff(d.cdf(grid)) >= 0)
    y = d.sample(4000, rng=1)
    # two-sample KS between data and samples: statistic below 0.05 (the 1 % critical value is ~0.04)
    assert stats.ks_2samp(x, y).statistic < 0.05
    assert d.var() == pytest.approx(x.var(), rel=0.1)


def test_histogram_sampling_never_fills_empty_bins():
    # two clusters with empty bins between them, as heavy-tailed ICA sources at gait lengths have
    x = np.concatenate([np.linspace(-1, -0.9, 40), np.linspace(0.9, 1.0, 40), [5.0]])
    d = HistogramDensity.fit(x, n_bins=60)
    assert (d.probs == 0).sum() > 40
    y = d.sample(20000, rng=0)
    # every sample lies in an occupied bin; the sample variance is the density's within 5 % (the lone
    # far bin holds 1/81 of the mass: its count varies by ~6 %, i.e. ~1.5 % of the variance per sd)
    assert np.all(d.pdf(y) > 0)
    assert y.var() == pytest.approx(d.var(), rel=0.05)


def test_histogram_uses_freedman_diaconis_bins_or_n_bins():
    x = np.random.default_rng(1).normal(size=1000)
    iqr = np.subtract(*np.percentile(x, [75, 25]))
    d = HistogramDensity.fit(x)
    expected = int(np.ceil((x.max() - x.min()) / (2 * iqr / 1000 ** (1 / 3))))
    assert d.probs.size == expected
    assert HistogramDensity.fit(x, n_bins=7).probs.size == 7
    assert d.probs.sum() == pytest.approx(1.0)


def test_kl_estimator_is_small_for_the_true_density_and_large_for_a_wrong_one():
    x = np.random.default_rng(2).normal(size=5000)
    # 5000 samples, ~30 bins: bias (bins - 1) / (2 n) ~ 0.003; allow 0.02
    assert kl_divergence(x, GaussianDensity()) < 0.02
    assert kl_divergence(x, stats.norm()) < 0.02
    # against a unit-variance uniform the divergence is large (> 0.1 nats)
    assert kl_divergence(x, stats.uniform(-np.sqrt(3), 2 * np.sqrt(3))) > 0.1
