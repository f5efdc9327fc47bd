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
from ._inputs import input_distance_row, source_quantiles
from ._observability import ObservabilityBasis, cross_blocks, observability_basis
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


@dataclass(frozen=True)
class PreparedModels:
    """Models on one joint set with what the named distances need precomputed: observability bases
    (dynamics and Binet-Cauchy), source quantiles and mean postures. Reused across probes."""

    views: list[LinearView]
    names: tuple[str, ...]
    dynamics: list[ObservabilityBasis] | None
    kernel: list[ObservabilityBasis] | None
    quantiles: list[np.ndarray] | None
    means: np.ndarray
    stacked: dict[str, np.ndarray]


def prepare_models(views: Sequence[LinearView], *, names: Sequence[str],
                   options: DistanceOptions = DistanceOptions()) -> PreparedModels:
    """Precompute, for views on one joint set and one frame rate, what ``names`` need."""
    unknown = [n for n in names if n not in METRICS[:-1]]
    if unknown:
        raise ValueError(f"unknown distance {unknown}; known: {list(METRICS)}")
    views = list(views)
    dyn = bc = q = None
    if any(n in ("martin", "subspace") for n in names):
        dyn = [observability_basis(v, horizon=options.horizon, decay=options.decay) for v in views]
    if "binet-cauchy" in names:
        bc = [observability_basis(v, horizon=options.horizon, decay=options.bc_decay) for v in views]
    if "input" in names:
        q = [source_quantiles(v.sources) for v in views]
    stacked = {key: np.hstack([b.Q for b in bases])  # type: ignore[misc]
               for key, bases in (("dynamics", dyn), ("kernel", bc))
               if bases and all(b.Q is not None for b in bases)}
    return PreparedModels(views, tuple(names), dyn, bc, q, np.array([v.mean for v in views]), stacked)


def _cosine_matrix(rb: list[ObservabilityBasis], cb: list[ObservabilityBasis] | None,
                   q_rows: np.ndarray | None = None, q_cols: np.ndarray | None = None
                   ) -> list[list[np.ndarray]]:
    """Cosines of every row basis against every column basis (``cb=None``: rows against rows, the
    upper triangle computed and mirrored). Finite horizons: one matrix product for every pair's
    ``Q_r^T Q_c``, then one batched SVD per pair of ranks. ``q_rows``, ``q_cols``: the bases already
    stacked side by side."""
    cols = rb if cb is None else cb
    if not all(b.Q is not None for b in rb + cols):
        return _cosine_matrix_infinite(rb, cb)
    if q_rows is None:
        q_rows = np.hstack([b.Q for b in rb])  # type: ignore[misc]
    if cb is not None and q_cols is None:
        q_cols = np.hstack([b.Q for b in cols])  # type: ignore[misc]
    gram = q_rows.T @ (q_rows if cb is None else q_cols)
    ro = np.cumsum([0] + [b.rank for b in rb])
    co = np.cumsum([0] + [b.rank for b in cols])
    out: list[list[np.ndarray]] = [[np.ones(0)] * len(cols) for _ in rb]
    if cb is None:
        for i, b in enumerate(rb):
            out[i][i] = np.ones(b.rank)
    groups: dict[tuple[int, int], list[tuple[int, int]]] = {}
    r_ranks, c_ranks = [b.rank for b in rb], [b.rank for b in cols]
    for i in range(len(rb)):
        for j in range(i + 1 if cb is None else 0, len(cols)):
            groups.setdefault((r_ranks[i], c_ranks[j]), []).append((i, j))
    for members in groups.values():
        blocks = np.stack([gram[ro[i]:ro[i + 1], co[j]:co[j + 1]] for i, j in members])
        if blocks.shape[1] > blocks.shape[2]:
            blocks = blocks.transpose(0, 2, 1)
        # cos^2 are the eigenvalues of M M^T (the smaller side): a symmetric solver, twice as fast
        # as the SVD; its absolute error 1e-16 in cos^2 is below MIN_COSINE^2
        sq = np.linalg.eigvalsh(blocks @ blocks.transpose(0, 2, 1))[:, ::-1]
        sv = np.sqrt(np.clip(sq, 0.0, 1.0))
        for (i, j), c in zip(members, sv, strict=True):
            out[i][j] = c
            if cb is None:
                out[j][i] = c
    return out


def _cosine_matrix_infinite(rb: list[ObservabilityBasis], cb: list[ObservabilityBasis] | None
                            ) -> list[list[np.ndarray]]:
    if cb is not None:
        return [_singular_values(b) for b in cross_blocks(rb, cb)]
    nested: list[list[np.ndarray]] = [[np.ones(0)] * len(rb) for _ in rb]
    for i, b in enumerate(rb):
        nested[i][i] = np.ones(b.rank)
        if i + 1 < len(rb):
            for j, c in enumerate(_singular_values(cross_blocks([b], rb[i + 1:])[0]), start=i + 1):
                nested[i][j] = nested[j][i] = c
    return nested


def _distances_from_cosines(cos: list[list[np.ndarray]], name: str) -> np.ndarray:
    """Martin (``sqrt(-sum log cos^2)``), geodesic subspace (``sqrt(sum theta^2)``) or Binet-Cauchy
    (``sqrt(2 - 2 prod cos^2)``) distances from each pair's cosines."""
    flat = [c for row in cos for c in row]
    sizes = np.array([c.size for c in flat], dtype=int)
    starts = np.cumsum(sizes) - sizes
    allc = np.concatenate(flat) if flat else np.zeros(0)

    def per_pair(values: np.ndarray) -> np.ndarray:
        if np.all(sizes > 0):
            return np.add.reduceat(values, starts)
        return np.array([values[a:a + n].sum() for a, n in zip(starts, sizes, strict=True)])

    if name == "martin":
        d = np.sqrt(np.maximum(-2.0 * per_pair(np.log(np.clip(allc, MIN_COSINE, 1.0))), 0.0))
    elif name == "subspace":
        d = np.sqrt(np.maximum(per_pair(np.arccos(allc) ** 2), 0.0))
    else:
        d = np.sqrt(np.maximum(2.0 - 2.0 * np.exp(per_pair(2.0 * np.log(np.maximum(allc, 1e-300)))), 0.0))
    return d.reshape(len(cos), -1)


def _singular_values(blocks: list[np.ndarray]) -> list[np.ndarray]:
    """Singular values of each block, clipped to [0, 1]; batched when the shapes agree."""
    if blocks and len({b.shape for b in blocks}) == 1:
        return list(np.clip(np.linalg.svd(np.stack(blocks), compute_uv=False), 0.0, 1.0))
    return [np.clip(np.linalg.svd(b, compute_uv=False), 0.0, 1.0) for b in blocks]


def _input_matrix(qr: list[np.ndarray], qc: list[np.ndarray] | None) -> np.ndarray:
    if qc is not None:
        return np.array([input_distance_row(a, qc) for a in qr])
    out = np.zeros((len(qr), len(qr)))
    for i in range(len(qr) - 1):
        out[i, i + 1:] = out[i + 1:, i] = input_distance_row(qr[i], qr[i + 1:])
    return out


def prepared_matrices(rows: PreparedModels, cols: PreparedModels | None = None) -> dict[str, np.ndarray]:
    """The distance matrices of ``rows.names`` between prepared rows and columns (default: rows)."""
    out: dict[str, np.ndarray] = {}
    names = rows.names
    if rows.dynamics is not None:
        col_b = None if cols is None else cols.dynamics
        col_q = None if cols is None else cols.stacked.get("dynamics")
        cos = _cosine_matrix(rows.dynamics, col_b, rows.stacked.get("dynamics"), col_q)
        for n in (n for n in names if n in ("martin", "subspace")):
            out[n] = _distances_from_cosines(cos, n)
    if rows.kernel is not None:
        out["binet-cauchy"] = _distances_from_cosines(
            _cosine_matrix(rows.kernel, None if cols is None else cols.kernel, rows.stacked.get("kernel"),
                           None if cols is None else cols.stacked.get("kernel")), "binet-cauchy")
    if rows.quantiles is not None:
        out["input"] = _input_matrix(rows.quantiles, None if cols is None else cols.quantiles)
    if "mean" in names:
        mc = rows.means if cols is None else cols.means
        out["mean"] = np.sqrt(np.mean((rows.means[:, None, :] - mc[None, :, :]) ** 2, axis=2))
    if cols is None:
        for m in out.values():
            np.fill_diagonal(m, 0.0)
    return {n: out[n] for n in names}


def component_matrices(models: Sequence[Model], others: Sequence[Model] | None = None, *,
                       names: Sequence[str], options: DistanceOptions = DistanceOptions()
                       ) -> dict[str, np.ndarray]:
    """The named distance matrices (not ``'combined'``) between ``models`` (rows) and ``others``
    (columns; default ``models``), all on the joints every model observes."""
    n_rows = len(models)
    views = _views_on_common_joints(list(models) + list(others or []))
    rows = prepare_models(views[:n_rows], names=names, options=options)
    cols = None if others is None else prepare_models(views[n_rows:], names=names, options=options)
    return prepared_matrices(rows, cols)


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
