"""A linear system's syntheses kept in the data's range: its stationary spread against the data's, and
the eigenvalue margin that brings the one within a bound of the other (``SubspaceLDS``, issue 17).

On the short CMU takes (36-46 frames, about one stride) subspace identification gives models whose
stationary output sd is 1.9-3.3 times the data's; their syntheses went 45 degrees past the data's range
on 4-6 of 16 series (docs/synthesis.md).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from ..errors import Vid2GaitError
from ..series import AngleSeries

__all__ = ["UnboundedModelError", "stationary_output_sd", "sd_ratio", "bound_system", "BOUND_RADII",
           "ar_stationary_sd", "ar_mean_shift", "range_ratio", "EXCURSION_SD", "RANGE_MARGIN_RAD"]

logger = logging.getLogger(__name__)

#: Radius caps tried, largest first, when a model's stationary spread is too wide: each pulls the
#: eigenvalues above it onto its circle; below 0.9 the stride mode (about 0.2 rad per frame) decays to
#: a tenth within a stride, and the model no longer holds a limit cycle.
BOUND_RADII = (0.99, 0.98, 0.96, 0.93, 0.9)


#: Stationary sds a synthesis is allowed to reach: 600 frames of a gait span tens of stride-long
#: correlation times on 4 joints, whose Gaussian maximum is 3-4 sd (a sinusoid's peak is 1.4 sd); at 3
#: the LDS kinds still left it on 1-4 of the 17 short takes in 600-frame syntheses, at 4 on 0-1.
EXCURSION_SD = 4.0
#: How far past the data's range a synthesis may go: the issue's in-range criterion
#: (``evaluate.RANGE_MARGIN_DEG``, 45 degrees; the two are asserted equal in the tests).
RANGE_MARGIN_RAD = float(np.radians(45.0))


class UnboundedModelError(Vid2GaitError, ValueError):
    """The model cannot be made to keep its syntheses within the data's spread (the reason is given)."""


def stationary_output_sd(a: np.ndarray, c: np.ndarray, k: np.ndarray, innovation_cov: np.ndarray
                         ) -> np.ndarray:
    """Stationary sd of each output of ``x(t+1) = A x + K e``, ``y = C x + e`` (``cov e`` given); inf
    where ``A`` has an eigenvalue on or outside the unit circle."""
    if np.max(np.abs(np.linalg.eigvals(a))) >= 1:
        return np.full(c.shape[0], np.inf)
    p = solve_discrete_lyapunov(a, k @ innovation_cov @ k.T)
    return np.asarray(np.sqrt(np.maximum(np.diag(c @ p @ c.T + innovation_cov), 0.0)))


def sd_ratio(model: Any, data_sd: np.ndarray) -> float:
    """Largest stationary output sd of a fitted ``SubspaceLDS`` over the data's, the input drawn as its
    training innovations are (their covariance: what ``simulate`` draws, not the Riccati
    ``innovation_cov_``, which on short gaits is several times larger)."""
    r, basis = model.residuals_, model.components_
    cov = basis @ (r.T @ r / max(len(r), 1)) @ basis.T
    sd = stationary_output_sd(model.A_, model.C_, model.K_, cov)
    return float((sd / np.maximum(data_sd, 1e-12)).max())


def lds_range_ratio(model: Any, items: list[AngleSeries]) -> float:
    """:func:`range_ratio` of a fitted ``SubspaceLDS``, the input drawn as its training innovations."""
    r, basis = model.residuals_, model.components_
    cov = basis @ (r.T @ r / max(len(r), 1)) @ basis.T
    mu = basis @ r.mean(axis=0)  # an input drawn with the residuals' mean shifts y by the DC gain
    n = model.A_.shape[0]
    shift = model.C_ @ np.linalg.solve(np.eye(n) - model.A_, model.K_ @ mu) + mu
    return range_ratio(model.mean_ + shift, stationary_output_sd(model.A_, model.C_, model.K_, cov), items)


def bound_system(model: Any, ys: list[np.ndarray], items: list[AngleSeries], limit: float | None,
                 range_limit: float | None = None) -> None:
    """Keep ``model``'s system, or identify it again (same order) at the largest radius cap of
    ``BOUND_RADII`` whose stationary output sd is within ``limit`` times the data's on every joint
    and whose :func:`range_ratio` is within ``range_limit`` (either None: not checked).

    Raises ``UnboundedModelError`` (the ratios and the series' length in the message) if none is.
    """
    from ._subspace_id import ssi_stochastic

    data_sd = np.vstack([s.values for s in items]).std(axis=0)

    def ratios() -> tuple[float, float]:
        return (sd_ratio(model, data_sd) if limit is not None else 0.0,
                lds_range_ratio(model, items) if range_limit is not None else 0.0)

    def within(r: tuple[float, float]) -> bool:
        return (limit is None or r[0] <= limit) and (range_limit is None or r[1] <= range_limit)

    worst = [ratios()]
    raw, basis, mean = model.raw_spectral_radius_, model.components_, model.mean_
    i, p = model.horizon_, model.past_
    for radius in (r for r in BOUND_RADII if r < model.spectral_radius_):
        if within(worst[-1]):
            break
        res = ssi_stochastic(ys, horizon=i, past=p, order=model.order_, max_radius=radius)
        model._set_system(res, basis, mean, items, i, p)
        model.raw_spectral_radius_ = raw
        worst.append(ratios())
        logger.info("SubspaceLDS: sd ratio %.2f, range ratio %.2f; radius capped at %.2f", *worst[-2], radius)
    if within(worst[-1]):
        return
    if limit is not None and worst[-1][0] > limit:
        raise UnboundedModelError(
            f"{model._who()} cannot keep its syntheses within the data's spread on series of "
            f"{[s.n_frames for s in items]} frames: its stationary output sd is {worst[0][0]:.2f} times "
            f"the data's (allowed {limit:g}), still {worst[-1][0]:.2f} with every eigenvalue pulled to "
            f"radius {model.spectral_radius_:.3g}; identified from so few frames, the system's noise "
            "gain is larger than the gait it should drive (give a longer series, or max_sd_ratio=None)")
    raise _range_error(model._who(), items, worst[0][1], worst[-1][1], float(range_limit or 0.0),
                       model.spectral_radius_)


def ar_stationary_sd(a: np.ndarray, basis: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """Stationary sd of each joint of the AR model ``z(t) = sum_i A_i z(t-i) + e``, ``y = basis z``,
    ``e`` drawn with the training residuals' covariance; inf where the companion matrix is unstable."""
    from ._linear import companion

    dim = a.shape[0]
    comp = companion(a)
    if np.max(np.abs(np.linalg.eigvals(comp))) >= 1:
        return np.full(basis.shape[0], np.inf)
    q = np.zeros_like(comp)
    q[:dim, :dim] = residuals.T @ residuals / max(len(residuals), 1)
    p = solve_discrete_lyapunov(comp, q)[:dim, :dim]
    return np.asarray(np.sqrt(np.maximum(np.diag(basis @ p @ basis.T), 0.0)))


def ar_mean_shift(a: np.ndarray, basis: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """Stationary shift of each joint when the input is drawn with the residuals' mean (ICA input
    draws it; on 35 residuals of a 37-frame take it moved a near-unit mode's level by 40 degrees):
    ``basis (I - sum_i A_i)^-1 mean(e)``; no AR term fits an intercept, so it is not zero."""
    dim = a.shape[0]
    gain = np.eye(dim) - a.reshape(dim, -1, dim).sum(axis=1)
    return np.asarray(basis @ np.linalg.solve(gain, residuals.mean(axis=0)))


def range_ratio(mean: np.ndarray, sd: np.ndarray, items: list[AngleSeries]) -> float:
    """Largest over joints of the model's reach, ``|mean - centre| + EXCURSION_SD sd``, over the
    data's half range plus ``RANGE_MARGIN_RAD``: above 1, syntheses are expected to leave the
    range; it reads the range, not the sd, because a gait's range over a stride or two is narrow
    (a sinusoid spans +-1.4 sd) and the margin is in degrees, not sds."""
    vals = np.vstack([s.values for s in items])
    lo, hi = vals.min(axis=0), vals.max(axis=0)
    reach = np.abs(np.asarray(mean) - (lo + hi) / 2) + EXCURSION_SD * np.asarray(sd)
    return float(np.max(reach / ((hi - lo) / 2 + RANGE_MARGIN_RAD)))


def bound_ar_lags(a: np.ndarray, phi: np.ndarray, y: np.ndarray, mean: np.ndarray, basis: np.ndarray,
                  items: list[AngleSeries], limit: float, who: str) -> np.ndarray:
    """``a`` (AR lags ``[A_1 .. A_p]`` in the component space), or its lags scaled by ``c^i`` (every
    eigenvalue times ``c``, each mode's frequency kept) to the largest radius of ``BOUND_RADII`` whose
    :func:`range_ratio` is within ``limit``; the input is drawn as the residuals ``y - phi lags^T``
    of the lags kept (``phi``, ``y``: the stacked regression of every series).

    Raises ``UnboundedModelError`` (the ratios, the series' length and what would do) if none is.
    """
    from ._linear import companion, spectral_radius

    dim, p = a.shape[0], a.shape[1] // a.shape[0]

    def ratio(lags: np.ndarray) -> float:
        resid = y - phi @ lags.T
        return range_ratio(mean + ar_mean_shift(lags, basis, resid), ar_stationary_sd(lags, basis, resid),
                           items)

    radius = spectral_radius(companion(a))
    worst = [ratio(a)]
    out = a
    for cap in (r for r in BOUND_RADII if r < radius):
        if worst[-1] <= limit:
            break
        out = a.copy()
        for i in range(p):
            out[:, i * dim:(i + 1) * dim] *= (cap / radius) ** (i + 1)
        worst.append(ratio(out))
        logger.info("%s: range ratio %.2f; radius capped at %.2f", who, worst[-2], cap)
    if worst[-1] > limit:
        raise _range_error(who, items, worst[0], worst[-1], limit, spectral_radius(companion(out)))
    return out


def _range_error(who: str, items: list[AngleSeries], first: float, last: float, limit: float,
                 radius: float) -> UnboundedModelError:
    frames = [s.n_frames for s in items]
    seconds = sum(frames) / items[0].fps
    return UnboundedModelError(
        f"{who} cannot model series of {frames} frames ({seconds:.1f} s): its syntheses would leave "
        f"the data's range (their {EXCURSION_SD:g}-sd reach is {first:.2f} times the data's half range "
        f"+ {np.degrees(RANGE_MARGIN_RAD):.0f} degrees, allowed {limit:g}; still {last:.2f} with every "
        f"eigenvalue pulled to radius {radius:.3g}); identified from these frames, its noise gain is "
        "larger than the data's spread allows (on gaits: series of about a stride): it needs a longer "
        "series (or max_range_ratio=None)")


def bound_state_space(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray, mean: np.ndarray,
                      items: list[AngleSeries], limit: float, who: str) -> np.ndarray:
    """``a`` of ``x(t+1) = A x + B v``, ``y = mean + C x + w`` (``v`` unit-variance, ``cov w = R``), or
    ``a`` scaled (every eigenvalue times ``c``, frequencies kept; ``B, C, R`` kept) to the largest
    radius of ``BOUND_RADII`` whose :func:`range_ratio` is within ``limit``.

    Raises ``UnboundedModelError`` (the ratios, the series' length and what would do) if none is.
    """
    def ratio(m: np.ndarray) -> float:
        if np.max(np.abs(np.linalg.eigvals(m))) >= 1:
            return float("inf")
        p = solve_discrete_lyapunov(m, b @ b.T)
        return range_ratio(mean, np.sqrt(np.maximum(np.diag(c @ p @ c.T + r), 0.0)), items)

    radius = float(np.max(np.abs(np.linalg.eigvals(a))))
    worst, out = [ratio(a)], a
    for cap in (x for x in BOUND_RADII if x < radius):
        if worst[-1] <= limit:
            break
        out = a * (cap / radius)
        worst.append(ratio(out))
        logger.info("%s: range ratio %.2f; radius capped at %.2f", who, worst[-2], cap)
    if worst[-1] > limit:
        raise _range_error(who, items, worst[0], worst[-1], limit,
                           float(np.max(np.abs(np.linalg.eigvals(out)))))
    return out
