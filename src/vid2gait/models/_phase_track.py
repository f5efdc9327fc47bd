"""The gait's phase, its rate and its amplitude as they wander, read off a series on its mean cycle
(the states of :class:`~vid2gait.models.PhaseOscillatorModel`).

``track_phase`` fits a phase per frame, ``phi(t)``, to ``y(t) ~ M(phi(t))`` with a penalty on the
phase's second difference (a random-walk rate); ``local_gain`` the cycle's amplitude per frame;
``joint_offsets`` each joint's phase lead or lag about the common phase. ``AR1`` is the linear model of
each of these states (its mean, pole and innovation sd), fitted and simulated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solveh_banded

from ._phase_cycle import harmonic_basis

__all__ = ["AR1", "rate_from_phase", "track_phase", "cycle_and_slope", "local_gain", "joint_offsets",
           "POLE_MAX"]

#: Gauss-Newton steps of the phase fit: from the fixed-rate phase it settles in 4-6 on walks.
GN_STEPS = 8
#: Largest phase step (radians) of one Gauss-Newton iteration: half a harmonic period of the 4th
#: harmonic would let a frame jump to another branch of the cycle.
GN_MAX_STEP = 0.3
#: Pole of a state's AR(1) at most this: a state that never returns to its mean drifts without bound
#: in a long synthesis (the phase rate, the gain, a joint's offset).
POLE_MAX = 0.995


@dataclass(frozen=True)
class AR1:
    """``s(t+1) - mean = pole (s(t) - mean) + sd e(t)``, e standard normal."""

    mean: float
    pole: float
    sd: float

    @classmethod
    def fit(cls, runs: list[np.ndarray], *, mean: float | None = None) -> AR1:
        """Least squares on every run (each 1-D, at least 3 values) about ``mean`` (default: theirs)."""
        allv = np.concatenate(runs)
        mu = float(allv.mean()) if mean is None else float(mean)
        x = np.concatenate([r[:-1] - mu for r in runs])
        y = np.concatenate([r[1:] - mu for r in runs])
        den = float(x @ x)
        pole = float(np.clip(x @ y / den, 0.0, POLE_MAX)) if den > 0 else 0.0
        resid = y - pole * x
        return cls(mean=mu, pole=pole, sd=float(np.sqrt(np.mean(resid ** 2))))

    @classmethod
    def from_stationary(cls, mean: float, pole: float, stationary_sd: float) -> AR1:
        return cls(mean=float(mean), pole=float(pole), sd=float(stationary_sd * np.sqrt(1 - pole ** 2)))

    def stationary_sd(self) -> float:
        return self.sd / float(np.sqrt(1 - self.pole ** 2))

    def simulate(self, n: int, rng: np.random.Generator, start: float | None = None) -> np.ndarray:
        """``n`` values from ``start`` (default: the mean)."""
        out = np.empty(n)
        s = self.mean if start is None else float(start)
        e = rng.standard_normal(n)
        for t in range(n):
            out[t] = s
            s = self.mean + self.pole * (s - self.mean) + self.sd * e[t]
        return out


#: Poles of the rate's AR(1) tried by :func:`rate_from_phase` (0 to ``POLE_MAX``).
RATE_POLES = np.linspace(0.0, POLE_MAX, 200)


def _phase_variogram(pole: float, lags: np.ndarray) -> np.ndarray:
    """``Var(sum of L consecutive rates) / Var(rate)`` of an AR(1) rate, for each lag L."""
    out = np.empty(lags.size)
    for i, L in enumerate(lags):
        k = np.arange(1, L)
        out[i] = L + 2 * float(np.sum((L - k) * pole ** k))
    return out


def rate_from_phase(phases: list[np.ndarray], max_lag: int) -> AR1:
    """The rate's AR(1) from tracked phases, by the phase's variogram (its spread over lags 1 ..
    ``max_lag``), not from the tracked rate itself: the phase fit smooths the rate, which would make
    any rate look like a slow random walk. Model: ``V(L) = s^2 f_pole(L) + c``, ``c`` the tracking
    error's share (twice its variance); least squares in ``V / L`` for each pole of ``RATE_POLES``."""
    mean = float(np.mean(np.concatenate([np.diff(p) for p in phases])))
    lags = np.arange(1, max_lag + 1)
    v = np.array([np.mean(np.concatenate([(p[L:] - p[:-L] - L * mean) ** 2 for p in phases if p.size > L]))
                  for L in lags])
    best = (np.inf, 0.0, 0.0)
    for pole in RATE_POLES:
        x = np.column_stack([_phase_variogram(pole, lags), np.ones(lags.size)]) / lags[:, None]
        coef = np.maximum(np.linalg.lstsq(x, v / lags, rcond=None)[0], 0.0)
        sse = float(np.sum((x @ coef - v / lags) ** 2))
        if sse < best[0]:
            best = (sse, float(pole), float(coef[0]))
    return AR1.from_stationary(mean, best[1], np.sqrt(best[2]))


def cycle_and_slope(phase: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M(phase)`` and ``dM/dphase``, each (n, n_joints)."""
    h = (coef.shape[0] - 1) // 2
    basis = harmonic_basis(phase, h)
    k = np.arange(1, h + 1)
    dbasis = np.zeros_like(basis)
    dbasis[:, 1::2] = -k * basis[:, 2::2]
    dbasis[:, 2::2] = k * basis[:, 1::2]
    return basis @ coef, dbasis @ coef


def _second_difference_banded(n: int, lam: float, diag: np.ndarray) -> np.ndarray:
    """Upper banded form (3, n) of ``diag(diag) + lam D2' D2`` (D2: second differences)."""
    ab = np.zeros((3, n))
    main = np.full(n, 6.0)
    main[[0, -1]], main[[1, -2]] = 1.0, 5.0
    off1 = np.full(n - 1, -4.0)
    off1[[0, -1]] = -2.0
    ab[2] = diag + lam * main
    ab[1, 1:] = lam * off1
    ab[0, 2:] = lam
    return ab


def track_phase(values: np.ndarray, coef: np.ndarray, phase0: np.ndarray, *, smoothing: float,
                weights: np.ndarray) -> np.ndarray:
    """Phase per frame minimising ``sum_t |y(t) - M(phi(t))|_w^2 + smoothing sum_t (D2 phi)(t)^2``.

    Gauss-Newton from ``phase0`` (the fixed-rate phase), each step solved as a banded system;
    ``weights`` per joint (1 / the variance of the fixed-rate residual: every joint counts alike).
    ``smoothing`` is the ratio of the residual's variance (in weighted units) to the variance of the
    rate's change per frame.
    """
    phi = np.array(phase0, dtype=float)
    n = phi.size
    if n < 4:
        return phi
    d2 = np.diff(phi, 2)
    for _ in range(GN_STEPS):
        m, dm = cycle_and_slope(phi, coef)
        r = values - m
        grad_data = (dm * r * weights).sum(axis=1)
        hess = (dm * dm * weights).sum(axis=1) + 1e-9
        d2 = np.diff(phi, 2)
        pen_grad = np.zeros(n)  # D2' D2 phi
        pen_grad[:-2] += d2
        pen_grad[1:-1] -= 2 * d2
        pen_grad[2:] += d2
        step = solveh_banded(_second_difference_banded(n, smoothing, hess), grad_data - smoothing * pen_grad)
        step = np.clip(step, -GN_MAX_STEP, GN_MAX_STEP)
        phi = phi + step
        if np.max(np.abs(step)) < 1e-6:
            break
    return phi


def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Hann-weighted moving average of ``width`` frames (ends: the weights that fall inside)."""
    w = np.hanning(width + 2)[1:-1]
    num = np.convolve(x, w, mode="same")
    den = np.convolve(np.ones_like(x), w, mode="same")
    return np.asarray(num / den)


def local_gain(values: np.ndarray, cycle: np.ndarray, mean: np.ndarray, width: int) -> np.ndarray:
    """The cycle's amplitude per frame: least squares of ``y - c0`` on ``M - c0`` over a Hann window of
    ``width`` frames (a stride: the gain of whole cycles, not of a swing)."""
    a, b = values - mean, cycle - mean
    num = _smooth((a * b).sum(axis=1), width)
    den = _smooth((b * b).sum(axis=1), width)
    return np.asarray(num / np.maximum(den, 1e-12))


def joint_offsets(values: np.ndarray, cycle: np.ndarray, slope: np.ndarray, width: int) -> np.ndarray:
    """Each joint's phase about the common phase per frame, (n, n_joints): one linearised least-squares
    step of ``y_j ~ M_j(phi + psi_j)`` over a Hann window of ``width`` frames."""
    r = values - cycle
    num = np.column_stack([_smooth(slope[:, j] * r[:, j], width) for j in range(values.shape[1])])
    den = np.column_stack([_smooth(slope[:, j] ** 2, width) for j in range(values.shape[1])])
    return np.clip(num / np.maximum(den, 1e-12), -GN_MAX_STEP, GN_MAX_STEP)
