"""The parameters of :meth:`ParticleLDS.from_params <vid2gait.models.ParticleLDS.from_params>`: checks
and the fitted attributes they give (split from ``_particle.py`` to keep it small)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputShapeError
from ._linear import spectral_radius
from ._smc_density import InputDensity

if TYPE_CHECKING:
    from ._particle import ParticleLDS

__all__ = ["checked_params", "set_params"]


def _sym(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + m.T)


def checked_params(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, R: np.ndarray, density: str | InputDensity
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, InputDensity]:
    """``A, B, C, R`` as 2-D float arrays whose shapes chain, ``R`` positive definite, and the density.

    Raises
    ------
    InputShapeError
        If the shapes do not chain.
    ValueError
        If ``R`` is not positive definite or the density kind is unknown.
    """
    A, B, C, R = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, R))
    d = A.shape[0]
    if A.shape != (d, d) or B.shape[0] != d or C.shape[1] != d or R.shape != (C.shape[0],) * 2:
        raise InputShapeError(
            f"from_params expects A (n, n), B (n, m), C (p, n), R (p, p); got A {A.shape}, "
            f"B {B.shape}, C {C.shape}, R {R.shape}")
    try:
        np.linalg.cholesky(_sym(R))
    except np.linalg.LinAlgError:
        raise ValueError("from_params: R must be positive definite; got eigenvalues "
                         f"{np.round(np.linalg.eigvalsh(_sym(R)), 6).tolist()}") from None
    if isinstance(density, InputDensity):
        return A, B, C, R, density
    kind = str(density)
    if kind not in ("gaussian", "laplace"):
        raise ValueError(f"from_params density must be 'gaussian', 'laplace' or an InputDensity; "
                         f"got {density!r}")
    return A, B, C, R, InputDensity(kind, B.shape[1])


def set_params(
    model: ParticleLDS, A: np.ndarray, B: np.ndarray, C: np.ndarray, R: np.ndarray, dens: InputDensity, *,
    x0_mean: np.ndarray | None, x0_cov: np.ndarray | None, mean: np.ndarray | None, fps: float,
    joint_names: Sequence[str] | None, rng: np.random.Generator | int | None,
) -> None:
    """Set the fitted attributes of ``model`` (a ``ParticleLDS``) from checked parameters.

    The initial state covariance defaults to the stationary one when ``A`` is stable, else the identity.
    """
    d = A.shape[0]
    model.A_, model.B_, model.C_, model.R_ = A, B, C, _sym(R)
    if x0_cov is None:
        if spectral_radius(A) < 1:
            import scipy.linalg as sla

            x0_cov = sla.solve_discrete_lyapunov(A, B @ B.T)
        else:
            x0_cov = np.eye(d)
    model.x0_mean_ = np.zeros(d) if x0_mean is None else np.asarray(x0_mean, dtype=float)
    model.x0_cov_ = _sym(np.asarray(x0_cov, dtype=float))
    model.mean_ = np.zeros(C.shape[0]) if mean is None else np.asarray(mean, dtype=float)
    model.density_ = dens
    model.fps_ = float(fps)
    model.joint_names_ = tuple(joint_names) if joint_names is not None else tuple(
        f"y{i}" for i in range(C.shape[0]))
    model.sources_ = np.zeros((0, B.shape[1]))
    model.log_likelihoods_ = []
    model.gaussian_params_ = {}
    model._rng = np.random.default_rng(rng)
