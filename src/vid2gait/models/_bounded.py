"""A linear system's syntheses kept in the data's range: its stationary spread against the data's, and
the eigenvalue margin that brings the one within a bound of the other (``SubspaceLDS``, issue 17).

On the short CMU takes (36-46 frames, about one stride) subspace identification gives models whose
stationary output sd is 1.5-4.6 times the data's; their syntheses went 45 degrees past the data's range
on 4-5 of 16 series (docs/synthesis.md).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from ..errors import Vid2GaitError

__all__ = ["UnboundedModelError", "stationary_output_sd", "BOUND_RADII"]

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
