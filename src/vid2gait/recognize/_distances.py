"""Distances and kernels between fitted gait models.

Every function takes fitted models (``ARModel``, ``DynamicICA``, ``SubspaceLDS``, ``ParticleLDS``) or
their :class:`LinearView`, compares them on their common joints, and needs one frame rate.

Invariances (what each distance ignores):

========================  =============  ============  ===============  ===================
distance                  state basis    time offset   amplitude        ICA order and sign
========================  =============  ============  ===============  ===================
martin, subspace angles   yes            yes           yes (a common    n/a
                                                       scale of C;
                                                       any G)
binet-cauchy              yes            yes           yes              n/a
input                     yes            yes           yes (unit-       yes
                                                       variance inputs)
mean                      yes            yes           no (radians)     n/a
========================  =============  ============  ===============  ===================

The dynamics distances depend on ``(A, C)`` only: they see the modes' frequencies and damping and how
the joints share them (the gait's coordination), not how strongly the input drives them.
"""

from __future__ import annotations

import math

import numpy as np

from ..models import GaitModel
from ._inputs import N_QUANTILES, input_distance_from_quantiles, source_quantiles
from ._observability import _check_pair, cosines, observability_basis
from ._views import LinearView, common_joints, linear_view

__all__ = ["subspace_angles", "martin_distance", "binet_cauchy_kernel", "input_distance",
           "mean_distance", "martin_from_cosines"]

#: Cosines below this count as this: two exactly orthogonal directions would make the Martin distance
#: infinite; 1e-8 caps one angle's share of the squared distance at 2 ln(1e8) = 36.8.
MIN_COSINE = 1e-8
#: Default discount of the Binet-Cauchy kernel, per frame (Vishwanathan, Smola & Vidal's exp(-lambda)):
#: at 30 fps a weight of 1/e after 0.33 s of output, a third of a walking stride.
BC_DECAY = 0.1
#: Default observability horizon, frames: 0.5 s at 30 fps, half a walking stride. With one gallery
#: walk per style (Bandai Namco, AR(3)) the Martin distance is right on 94 % of probes at 15 frames,
#: 92 % at 30, 90 % at 60, and lower still for the infinite horizon, where the slowest modes (radius
#: 0.999, a weight of 500 frames) dominate (docs/recognize.md).
HORIZON = 15

Model = GaitModel | LinearView


def _aligned(a: Model, b: Model) -> tuple[LinearView, LinearView]:
    va, vb = linear_view(a), linear_view(b)
    joints = common_joints([va, vb])
    va, vb = va.select(joints), vb.select(joints)
    _check_pair(va, vb)
    return va, vb


def _cosines(a: Model, b: Model, horizon: int | None, decay: float) -> np.ndarray:
    va, vb = _aligned(a, b)
    return cosines(observability_basis(va, horizon=horizon, decay=decay),
                   observability_basis(vb, horizon=horizon, decay=decay))


def martin_from_cosines(cos: np.ndarray) -> float:
    """``sqrt(-sum log cos^2)`` of principal-angle cosines (each clipped at :data:`MIN_COSINE`)."""
    c = np.clip(np.asarray(cos, dtype=float), MIN_COSINE, 1.0)
    return float(math.sqrt(max(-2.0 * float(np.sum(np.log(c))), 0.0)))


def subspace_angles(model_a: Model, model_b: Model, *, horizon: int | None = HORIZON,
                    decay: float = 0.0) -> np.ndarray:
    """Principal angles between the extended observability subspaces of two models (De Cock & De Moor).

    Parameters
    ----------
    model_a, model_b : fitted model or LinearView
        Compared on their common joints; same frame rate.
    horizon : int or None, default :data:`HORIZON`
        Frames of output trajectory spanned (``None``: infinite, as De Cock & De Moor; needs stable,
        diagonalisable ``A``).
    decay : float, default 0
        Per-frame discount ``exp(-decay t)`` of the trajectories' squared norm.

    Returns
    -------
    ndarray of shape (min(rank_a, rank_b),)
        Radians, ascending. Invariant to the state basis, the initial state (time offset), a common
        scale of the outputs and any input matrix.

    Raises
    ------
    InputShapeError
        If the models share no joint.
    ValueError
        If their frame rates differ, or an infinite horizon meets an unstable model.

    References
    ----------
    K. De Cock and B. De Moor, "Subspace angles between ARMA models", Systems & Control Letters 46 (2002).
    """
    return np.sort(np.arccos(_cosines(model_a, model_b, horizon, decay)))


def martin_distance(model_a: Model, model_b: Model, *, horizon: int | None = HORIZON,
                    decay: float = 0.0) -> float:
    """Martin distance ``sqrt(-sum_i log cos^2 theta_i)`` over the subspace angles of the two models.

    Zero for models with one observability subspace (the same dynamics in another state basis),
    symmetric, invariant as :func:`subspace_angles`. Each cosine is clipped at :data:`MIN_COSINE`.

    References
    ----------
    R. J. Martin, "A metric for ARMA processes", IEEE Trans. Signal Processing 48 (2000);
    De Cock & De Moor (2002).
    """
    return martin_from_cosines(_cosines(model_a, model_b, horizon, decay))


def binet_cauchy_kernel(model_a: Model, model_b: Model, *, kind: str = "determinant",
                        horizon: int | None = HORIZON, decay: float = BC_DECAY) -> float:
    """Normalised Binet-Cauchy kernel between the models' discounted output-trajectory subspaces.

    With ``Q_a, Q_b`` orthonormal bases of the discounted observability subspaces (inner product
    ``sum_t exp(-decay t) y_a(t)^T y_b(t)``), the determinant kernel is ``det(Q_a^T Q_b)^2 =
    prod cos^2 theta_i`` and the trace kernel ``||Q_a^T Q_b||_F^2 / min(rank) = mean cos^2 theta_i``,
    both 1 for a model with itself. The induced distance ``sqrt(2 - 2 k)`` is what ``distance_matrix``
    uses for ``metric='binet-cauchy'``.

    References
    ----------
    S. V. N. Vishwanathan, A. J. Smola and R. Vidal, "Binet-Cauchy kernels on dynamical systems and
    their application to the analysis of dynamic scenes", IJCV 73 (2007); L. Wolf and A. Shashua,
    "Learning over sets using kernel principal angles", JMLR 4 (2003).
    """
    if kind not in ("determinant", "trace"):
        raise ValueError(f"kind must be 'determinant' or 'trace'; got {kind!r}")
    c = _cosines(model_a, model_b, horizon, decay)
    return kernel_from_cosines(c, kind)


def kernel_from_cosines(cos: np.ndarray, kind: str) -> float:
    """The determinant (``prod cos^2``) or trace (``mean cos^2``) Binet-Cauchy kernel of cosines."""
    c2 = np.asarray(cos, dtype=float) ** 2
    if c2.size == 0:
        return 0.0
    return float(np.prod(c2)) if kind == "determinant" else float(np.mean(c2))


def input_distance(model_a: Model, model_b: Model, *, n_quantiles: int = N_QUANTILES) -> float:
    """RMS 2-Wasserstein distance between the two models' input densities, sources matched up to
    permutation and sign (:mod:`vid2gait.recognize._inputs`).

    Zero for a model with itself; invariant to the state basis, the time offset, the order and signs of
    the sources, and the input amplitude (the sources have unit variance). Gaussian inputs compare as
    their (whitened) residuals, so this also tells a non-Gaussian input from a Gaussian one.
    """
    va, vb = linear_view(model_a), linear_view(model_b)
    return input_distance_from_quantiles(source_quantiles(va.sources, n_quantiles=n_quantiles),
                                         source_quantiles(vb.sources, n_quantiles=n_quantiles))


def mean_distance(model_a: Model, model_b: Model) -> float:
    """RMS difference of the mean postures on the common joints, radians (the static part of a gait)."""
    va, vb = linear_view(model_a), linear_view(model_b)
    joints = common_joints([va, vb])
    va, vb = va.select(joints), vb.select(joints)
    return float(np.sqrt(np.mean((va.mean - vb.mean) ** 2)))
