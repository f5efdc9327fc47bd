"""Simulated AR systems with known ``A``, ``B`` and source densities, and the figures that score a fit.

Used by the ``ar-ml`` tests and ``scripts/bench_ar_ml.py`` to measure a fitted model against the truth:
eigenvalue error (optimal matching), Amari index of ``B`` and the KL divergence of each fitted source
density from the true one (by quadrature, after matching sources by the unmixing-mixing product).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import laplace, norm, uniform

from ..series import AngleSeries

__all__ = ["KnownSystem", "known_system", "fit_figures", "SOURCE_KINDS", "LIMIT_CYCLE", "limit_cycle_gait",
           "wandering_gait"]

#: Unit-variance source densities: heavy-tailed, flat (sub-Gaussian) and two-peaked.
SOURCE_KINDS = ("laplace", "uniform", "bimodal")

#: Bimodal source: peaks at +-BIMODAL_PEAK, each of sd sqrt(1 - peak^2) (unit variance overall).
BIMODAL_PEAK = 0.95

#: Quadrature grid of the density KL (unit-variance sources: +-6 sd holds all but 1e-4 of the mass)
#: and the floor of a fitted density on it (a histogram is zero outside its training range).
KL_GRID = np.linspace(-6.0, 6.0, 4801)
KL_FLOOR = 1e-6

_BURN = 200


class _Bimodal:
    def __init__(self) -> None:
        self.sd = float(np.sqrt(1 - BIMODAL_PEAK**2))

    def pdf(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(0.5 * (norm.pdf(x, BIMODAL_PEAK, self.sd)
                                 + norm.pdf(x, -BIMODAL_PEAK, self.sd)))

    def rvs(self, n: int, rng: np.random.Generator) -> np.ndarray:
        sign = np.where(rng.random(n) < 0.5, 1, -1)
        return np.asarray(sign * BIMODAL_PEAK + self.sd * rng.standard_normal(n))


def _source(kind: str) -> Any:
    if kind == "laplace":
        return laplace(scale=1 / np.sqrt(2))
    if kind == "uniform":
        return uniform(loc=-np.sqrt(3), scale=2 * np.sqrt(3))
    if kind == "bimodal":
        return _Bimodal()
    raise ValueError(f"source kind must be one of {SOURCE_KINDS}; got {kind!r}")


def _draw(dist: Any, n: int, rng: np.random.Generator) -> np.ndarray:
    return np.asarray(dist.rvs(n, rng) if isinstance(dist, _Bimodal) else dist.rvs(size=n, random_state=rng))


@dataclass(frozen=True)
class KnownSystem:
    """A simulated ``y(t) = A y(t-1) + B v(t)``: ``a``, ``b``, true ``eigenvalues``, source ``kinds``
    and the ``series`` (30 fps)."""

    a: np.ndarray
    b: np.ndarray
    eigenvalues: np.ndarray
    kinds: tuple[str, ...]
    series: AngleSeries


def known_system(n_frames: int, *, kinds: tuple[str, ...] = ("laplace", "uniform", "bimodal", "laplace"),
                 seed: int = 0, system_seed: int = 7) -> KnownSystem:
    """A stable AR(1) with eigenvalues ``0.95 e^(+-0.4i)`` (a gait-like oscillation), then ``0.7, -0.5,
    0.3 ...`` for the further sources, in a random basis; ``B`` random (``system_seed``); sources of
    ``kinds`` drawn with ``seed``; ``n_frames`` after a 200-frame burn-in."""
    d = len(kinds)
    if d < 2:
        raise ValueError(f"known_system needs at least 2 sources; got {d}")
    rs = np.random.default_rng(system_seed)
    lam = np.array([0.95 * np.exp(0.4j), 0.95 * np.exp(-0.4j), 0.7, -0.5, 0.3, -0.2, 0.1, 0.0][:d])
    block = np.zeros((d, d))
    block[:2, :2] = 0.95 * np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    block[2:, 2:] = np.diag(lam[2:].real)
    t = rs.normal(size=(d, d))
    a = t @ block @ np.linalg.inv(t)
    b = rs.normal(size=(d, d))
    rng = np.random.default_rng(seed)
    v = np.column_stack([_draw(_source(k), n_frames + _BURN, rng) for k in kinds])
    y = np.zeros((n_frames + _BURN, d))
    for i in range(1, y.shape[0]):
        y[i] = a @ y[i - 1] + b @ v[i]
    series = AngleSeries(values=y[_BURN:], fps=30.0, joint_names=tuple(f"j{i}" for i in range(d)))
    return KnownSystem(a=a, b=b, eigenvalues=lam, kinds=tuple(kinds), series=series)


def _eig_error(est: np.ndarray, true: np.ndarray) -> float:
    dist = np.abs(np.asarray(est)[:, None] - np.asarray(true)[None, :])
    r, c = linear_sum_assignment(dist)
    return float(dist[r, c].max())


def _density_kl(true_dist: Any, fitted: Any, sign: float) -> float:
    """``KL(p_true || q)`` by the trapezoid rule on ``KL_GRID``; ``q`` floored at ``KL_FLOOR``."""
    p = np.asarray(true_dist.pdf(KL_GRID), dtype=float)
    q = np.maximum(np.asarray(fitted.pdf(sign * KL_GRID), dtype=float), KL_FLOOR)
    f = np.where(p > 0, p * np.log(np.maximum(p, 1e-300) / q), 0.0)
    return float(np.trapezoid(f, KL_GRID))


def fit_figures(model: Any, system: KnownSystem) -> dict[str, float]:
    """``eig_error`` (largest matched eigenvalue distance), ``amari`` (of ``inv(B_) @ b``) and
    ``density_kl`` (mean over sources, nats) of a fitted AR(1) model (``A_``, ``B_``, ``densities_``)."""
    from ..evaluate._metrics import amari_index

    if model.A_.shape[0] != model.A_.shape[1]:
        raise ValueError(f"fit_figures scores AR(1) models; got A_ of shape {model.A_.shape}")
    w = np.linalg.inv(model.B_)
    prod = w @ system.b
    r, c = linear_sum_assignment(-np.abs(prod))  # estimated source r[i] is true source c[i]
    kls = [_density_kl(_source(system.kinds[j]), model.densities_[i], float(np.sign(prod[i, j])))
           for i, j in zip(r, c)]
    return {"eig_error": _eig_error(np.linalg.eigvals(model.A_), system.eigenvalues),
            "amari": amari_index(w, system.b), "density_kl": float(np.mean(kls))}


#: The simulated limit-cycle gait: joint -> (mean, [(harmonic, amplitude, phase), ...]), radians. Hip
#: and shoulder swing in opposition; the knee flexes twice per stride, unequally, 1.2 rad after the hip.
LIMIT_CYCLE: dict[str, tuple[float, list[tuple[int, float, float]]]] = {
    "right_shoulder": (0.0, [(1, 0.20, np.pi)]),
    "right_elbow": (0.3, [(1, 0.10, np.pi + 0.3), (2, 0.05, 0.5)]),
    "right_hip": (0.1, [(1, 0.35, 0.0), (2, 0.05, 1.0)]),
    "right_knee": (0.5, [(1, 0.30, 1.2), (2, 0.25, 2.0), (3, 0.05, 0.4)]),
}


def limit_cycle_gait(n_frames: int, *, frequency_hz: float = 0.9, fps: float = 30.0, seed: int = 0,
                     deviation_sd: float = 0.03, deviation_pole: float = 0.8) -> AngleSeries:
    """A gait on a known limit cycle: :data:`LIMIT_CYCLE` at ``frequency_hz`` (phase 0 at frame 0)
    plus per-joint AR(1) deviations (pole ``deviation_pole``, Laplace input, stationary sd
    ``deviation_sd`` radians)."""
    rng = np.random.default_rng(seed)
    phase = 2 * np.pi * frequency_hz / fps * np.arange(n_frames)
    cols = [mean + sum(a * np.cos(h * phase + ph) for h, a, ph in harm)
            for mean, harm in LIMIT_CYCLE.values()]
    y = np.column_stack(cols)
    e_sd = deviation_sd * np.sqrt(1 - deviation_pole**2)
    e = rng.laplace(scale=e_sd / np.sqrt(2), size=(n_frames + _BURN, y.shape[1]))
    d = np.zeros_like(e)
    for t in range(1, d.shape[0]):
        d[t] = deviation_pole * d[t - 1] + e[t]
    return AngleSeries(values=y + d[_BURN:], fps=fps, joint_names=tuple(LIMIT_CYCLE))


def wandering_gait(n_frames: int, *, frequency_hz: float = 0.9, fps: float = 30.0, seed: int = 0,
                   rate_pole: float = 0.98, rate_cv: float = 0.05, deviation_sd: float = 0.02
                   ) -> tuple[AngleSeries, np.ndarray]:
    """:data:`LIMIT_CYCLE` read at a wandering phase, and that phase (radians per frame).

    The rate is an AR(1) about ``2 pi frequency_hz / fps`` (pole ``rate_pole``, stationary sd
    ``rate_cv`` of the mean rate, Gaussian); the deviations as in :func:`limit_cycle_gait` (pole 0.8,
    Laplace input, stationary sd ``deviation_sd``).
    """
    rng = np.random.default_rng(seed)
    w0 = 2 * np.pi * frequency_hz / fps
    e = rng.standard_normal(n_frames + _BURN) * rate_cv * w0 * np.sqrt(1 - rate_pole**2)
    w = np.zeros_like(e)
    for t in range(1, w.size):
        w[t] = rate_pole * w[t - 1] + e[t]
    phase = np.concatenate([[0.0], np.cumsum(w0 + w[_BURN:-1])])
    cols = [mean + sum(a * np.cos(h * phase + ph) for h, a, ph in harm)
            for mean, harm in LIMIT_CYCLE.values()]
    dev = limit_cycle_gait(n_frames, frequency_hz=frequency_hz, fps=fps, seed=seed + 1,
                           deviation_sd=deviation_sd).values - limit_cycle_gait(
        n_frames, frequency_hz=frequency_hz, fps=fps, seed=seed + 1, deviation_sd=0.0).values
    return AngleSeries(values=np.column_stack(cols) + dev, fps=fps, joint_names=tuple(LIMIT_CYCLE)), phase
