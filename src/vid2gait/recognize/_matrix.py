"""Distance matrices between many models, batched, and the paper's combination of distances.

``metric`` names: ``'martin'`` (dynamics, De Cock & De Moor), ``'subspace'`` (geodesic distance
``sqrt(sum theta_i^2)`` on the subspace angles: a metric on equal-rank subspaces), ``'binet-cauchy'``
(``sqrt(2 - 2 k)`` of the determinant kernel), ``'input'`` (input densities, sources matched up to
permutation and sign), ``'mean'`` (mean posture) and ``'combined'``: Bissacco, Chiuso & Soatto (2007)
compare non-Gaussian models by their dynamics and by their input densities together; here
``sqrt(sum_k w_k (d_k / s_k)^2)`` over ``weights`` (default :data:`COMBINED_WEIGHTS`), each distance
divided by its scale ``s_k`` (default: its median over the pairs of ``models``), so the weights are
unitless.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputShapeError
from ._distances import BC_DECAY, HORIZON, MIN_COSINE, Model
from ._inputs import input_distance_from_quantiles, source_quantiles
from ._observability import cross_blocks, observability_basis
from ._views import LinearView, common_joints, linear_view

__all__ = ["METRICS", "COMBINED_WEIGHTS", "DistanceOptions", "component_matrices", "combine",
           "distance_matrix"]

METRICS = ("martin", "subspace", "binet-cauchy", "input", "mean", "combined")

#: Weights of the combined distance (each term divided by its median, so unitless): the dynamics
#: (Martin) and the input densities equally, as the 2007 paper sums its two terms, plus the mean
#: posture, the static part of the model that the dynamics distances ignore by construction.
COMBINED_WEIGHTS: dict[str, float] = {"martin": 1.0, "input": 1.0, "mean": 1.0}


@dataclass(frozen=True)
class DistanceOptions:
    """Options of the model distances: observability ``horizon`` (frames, ``None`` infinite) and
    ``decay`` of the dynamics distances; ``bc_decay`` of the Binet-Cauchy kernel; ``weights`` of
    ``'combined'`` (``None``: :data:`COMBINED_WEIGHTS`)."""

    horizon: int | None = HORIZON
    decay: float = 0.0
    bc_decay: float = BC_DECAY
    weights: Mapping[str, float] | None = None


def _views_on_common_joints(models: Sequence[Model]) -> list[LinearView]:
    views = [linear_view(m) for m in models]
    joints = common_joints(views)
    views = [v.select(joints) for v in views]
    rates = sorted({round(v.fps, 6) for v in views})
    if len(rates) > 1:
        raise ValueError(f"the models run at different frame rates ({rates} fps); fit them on series "
                         "resampled to one rate (AngleSeries.resample)")
    return views


def _cosine_matrix(rows: list[LinearView], cols: list[LinearView] | None, horizon: int | None,
                   decay: float) -> list[list[np.ndarray]]:
    """Cosines of every row model against every column model (``cols=None``: rows, upper triangle
    computed and mirrored)."""
    rb = [observability_basis(v, horizon=horizon, decay=decay) for v in rows]
    if cols is not None:
        cb = [observability_basis(v, horizon=horizon, decay=decay) for v in cols]
        return [_singular_values(b) for b in cross_blocks(rb, cb)]
    out: list[list[np.ndarray]] = [[np.ones(0)] * len(rb) for _ in rb]
    for i, r in enumerate(rb):
        out[i][i] = np.ones(r.rank)
        if i + 1 < len(rb):
            for j, c in enumerate(_singular_values(cross_blocks([r], rb[i + 1:])[0]), start=i + 1):
                out[i][j] = out[j][i] = c
    return out


def _singular_values(blocks: list[np.ndarray]) -> list[np.ndarray]:
    """Singular values of each block, clipped to [0, 1]; batched when the shapes agree."""
    if blocks and len({b.shape for b in blocks}) == 1:
        return list(np.clip(np.linalg.svd(np.stack(blocks), compute_uv=False), 0.0, 1.0))
    return [np.clip(np.linalg.svd(b, compute_uv=False), 0.0, 1.0) for b in blocks]


def _input_matrix(rows: list[LinearView], cols: list[LinearView] | None) -> np.ndarray:
    qr = [source_quantiles(v.sources) for v in rows]
    if cols is not None:
        qc = [source_quantiles(v.sources) for v in cols]
        return np.array([[input_distance_from_quantiles(a, b) for b in qc] for a in qr])
    out = np.zeros((len(qr), len(qr)))
    for i in range(len(qr)):
        for j in range(i + 1, len(qr)):
            out[i, j] = out[j, i] = input_distance_from_quantiles(qr[i], qr[j])
    return out


def component_matrices(models: Sequence[Model], others: Sequence[Model] | None = None, *,
                       names: Sequence[str], options: DistanceOptions = DistanceOptions()
                       ) -> dict[str, np.ndarray]:
    """The named distance matrices (not ``'combined'``) between ``models`` (rows) and ``others``
    (columns; default ``models``), all on the joints every model observes."""
    unknown = [n for n in names if n not in METRICS[:-1]]
    if unknown:
        raise ValueError(f"unknown distance {unknown}; known: {list(METRICS)}")
    n_rows = len(models)
    views = _views_on_common_joints(list(models) + list(others or []))
    rows = views[:n_rows]
    cols = views[n_rows:] if others is not None else None
    out: dict[str, np.ndarray] = {}
    dyn = [n for n in names if n in ("martin", "subspace")]
    if dyn:
        cos = _cosine_matrix(rows, cols, options.horizon, options.decay)
        for n in dyn:
            out[n] = np.array([[_from_cos(c, n) for c in row] for row in cos])
    if "binet-cauchy" in names:
        cos = _cosine_matrix(rows, cols, options.horizon, options.bc_decay)
        out["binet-cauchy"] = np.array([[np.sqrt(max(2.0 - 2.0 * float(np.prod(c**2)), 0.0))
                                          for c in row] for row in cos])
    if "input" in names:
        out["input"] = _input_matrix(rows, cols)
    if "mean" in names:
        mr = np.array([v.mean for v in rows])
        mc = np.array([v.mean for v in (cols if cols is not None else rows)])
        out["mean"] = np.sqrt(np.mean((mr[:, None, :] - mc[None, :, :]) ** 2, axis=2))
    if others is None:
        for m in out.values():
            np.fill_diagonal(m, 0.0)
    return out


def _from_cos(c: np.ndarray, name: str) -> float:
    if name == "martin":
        return float(np.sqrt(max(-2.0 * float(np.sum(np.log(np.clip(c, MIN_COSINE, 1.0)))), 0.0)))
    return float(np.sqrt(np.sum(np.arccos(c) ** 2)))


def median_scales(components: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Each square component matrix's median off-diagonal entry (1 where that is 0 or undefined)."""
    scales = {}
    for name, m in components.items():
        off = m[~np.eye(m.shape[0], dtype=bool)] if m.shape[0] == m.shape[1] else m.ravel()
        med = float(np.median(off)) if off.size else 0.0
        scales[name] = med if med > 0 and np.isfinite(med) else 1.0
    return scales


def combine(components: Mapping[str, np.ndarray], weights: Mapping[str, float],
            scales: Mapping[str, float]) -> np.ndarray:
    """``sqrt(sum_k w_k (d_k / s_k)^2)`` over the weighted components."""
    total = np.zeros_like(next(iter(components.values())))
    for name, w in weights.items():
        total = total + float(w) * (components[name] / scales[name]) ** 2
    return np.sqrt(total)


def distance_matrix(models: Sequence[Model], others: Sequence[Model] | None = None, *,
                    metric: str = "martin", options: DistanceOptions = DistanceOptions(),
                    scales: Mapping[str, float] | None = None) -> np.ndarray:
    """Distances between fitted models, shape (len(models), len(others or models)).

    Parameters
    ----------
    models, others : sequence of fitted models or LinearView
        Compared on the joints all of them observe, at one frame rate.
    metric : str
        One of :data:`METRICS`.
    options : DistanceOptions
    scales : mapping, optional
        Per-component scales of ``'combined'`` (default: medians over the pairs of ``models``).

    Raises
    ------
    InputShapeError
        If the models share no joint.
    ValueError
        For an unknown metric, different frame rates, an unstable model with an infinite horizon, or
        ``'combined'`` with one model and no ``scales``.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; known: {list(METRICS)}")
    if not models:
        raise InputShapeError("distance_matrix needs at least one model; got none")
    if metric != "combined":
        return component_matrices(models, others, names=[metric], options=options)[metric]
    weights = dict(options.weights or COMBINED_WEIGHTS)
    comps = component_matrices(models, others, names=list(weights), options=options)
    if scales is None:
        if len(models) < 2:
            raise ValueError("'combined' scales each distance by its median over the models' pairs; "
                             "give at least two models or pass scales")
        own = comps if others is None else component_matrices(models, names=list(weights), options=options)
        scales = median_scales(own)
    return combine(comps, weights, scales)
