"""Simulated systems with known answers for the model tests."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import block_diag

from vid2gait import AngleSeries


def rotation_block(modulus: float, angle: float) -> np.ndarray:
    c, s = modulus * np.cos(angle), modulus * np.sin(angle)
    return np.array([[c, -s], [s, c]])


def simulate_ar(a_lags: list[np.ndarray], b: np.ndarray, v: np.ndarray, *, burn: int = 200) -> np.ndarray:
    """y(t) = sum_i A_i y(t-i) + B v(t); returns rows after the burn-in."""
    dim = b.shape[0]
    p = len(a_lags)
    y = np.zeros((v.shape[0], dim))
    for t in range(p, v.shape[0]):
        y[t] = sum(a_lags[i] @ y[t - 1 - i] for i in range(p)) + b @ v[t]
    return y[burn:]


def as_series(y: np.ndarray, fps: float = 30.0) -> AngleSeries:
    return AngleSeries(values=y, fps=fps, joint_names=[f"j{i}" for i in range(y.shape[1])])


@pytest.fixture
def ar1_system():
    """A 4-dim AR(1) with eigenvalues 0.95 e^(+-0.4 i), 0.7, -0.5 and a random similarity."""
    rng = np.random.default_rng(7)
    t = rng.normal(size=(4, 4))
    a = t @ block_diag(rotation_block(0.95, 0.4), np.diag([0.7, -0.5])) @ np.linalg.inv(t)
    lam = np.array([0.95 * np.exp(0.4j), 0.95 * np.exp(-0.4j), 0.7, -0.5])
    return a, lam


def match_error(est: np.ndarray, true: np.ndarray) -> float:
    """Largest distance between matched eigenvalues (optimal assignment)."""
    from scipy.optimize import linear_sum_assignment

    d = np.abs(np.asarray(est)[:, None] - np.asarray(true)[None, :])
    r, c = linear_sum_assignment(d)
    return float(d[r, c].max())


@pytest.fixture
def sysid():
    """The helpers above, for test modules (conftest is not importable under --import-mode=importlib)."""
    from types import SimpleNamespace

    return SimpleNamespace(rotation_block=rotation_block, simulate_ar=simulate_ar, as_series=as_series,
                           match_error=match_error)
