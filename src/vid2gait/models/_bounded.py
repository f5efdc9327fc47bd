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

__all__ = ["UnboundedModelError", "stationary_output_sd", "sd_ratio", "bound_system", "BOUND_RADII"]

logger = logging.getLogger(__name__)

#: Radius caps tried, largest first, when a model's stationary spread is too wide: each pulls the
#: eigenvalues above it onto its circle; below 0.9 the stride mode (about 0.2 rad per frame) decays to
#: a tenth within a stride, and the model no longer holds a limit cycle.
BOUND_RADII = (0.99, 0.98, 0.96, 0.93, 0.9)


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


def bound_system(model: Any, ys: list[np.ndarray], items: list[AngleSeries], limit: float) -> None:
    """Keep ``model``'s system, or identify it again (same order) at the largest radius cap of
    ``BOUND_RADII`` whose stationary output sd is within ``limit`` times the data's on every joint.

    Raises ``UnboundedModelError`` (the ratios and the series' length in the message) if none is.
    """
    from ._subspace_id import ssi_stochastic

    data_sd = np.vstack([s.values for s in items]).std(axis=0)
    worst = [sd_ratio(model, data_sd)]
    raw, basis, mean = model.raw_spectral_radius_, model.components_, model.mean_
    i, p = model.horizon_, model.past_
    for radius in (r for r in BOUND_RADII if r < model.spectral_radius_):
        if worst[-1] <= limit:
            break
        res = ssi_stochastic(ys, horizon=i, past=p, order=model.order_, max_radius=radius)
        model._set_system(res, basis, mean, items, i, p)
        model.raw_spectral_radius_ = raw
        worst.append(sd_ratio(model, data_sd))
        logger.info("SubspaceLDS: stationary sd %.2f x the data's; radius capped at %.2f", worst[-2], radius)
    if worst[-1] > limit:
        raise UnboundedModelError(
            f"{model._who()} cannot keep its syntheses within the data's spread on series of "
            f"{[s.n_frames for s in items]} frames: its stationary output sd is {worst[0]:.2f} times "
            f"the data's (allowed {limit:g}), still {worst[-1]:.2f} with every eigenvalue pulled to "
            f"radius {model.spectral_radius_:.3g}; identified from so few frames, the system's noise "
            "gain is larger than the gait it should drive (give a longer series, or max_sd_ratio=None)")
