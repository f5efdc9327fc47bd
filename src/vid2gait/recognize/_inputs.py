"""Distance between the input densities of two models, the sources matched up to permutation and sign.

ICA identifies the independent inputs of a model only up to order and sign (and scale, fixed here by
their unit variance), so two models of one gait give the same densities in another order, some
mirrored. Each source is summarised by its quantile function on a fixed grid; the cost of pairing
source ``i`` of one model with source ``j`` of the other is the squared 2-Wasserstein (optimal-transport)
distance of their densities, the smaller of ``p_j`` and its mirror ``p_j(-x)`` (in 1-D,
``W_2^2 = int_0^1 (Q_i(u) - Q_j(u))^2 du``, and mirroring maps ``Q(u)`` to ``-Q(1 - u)``); the pairing
is the assignment of least total cost (Bissacco, Chiuso & Soatto 2007 match the sources the same way).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import ndtri

__all__ = ["source_quantiles", "input_distance_from_quantiles", "input_distance_row"]

#: Quantile grid of each source density: 64 midpoints resolve the tails of a 200-sample source (its
#: extreme order statistics sit at 1/400 and 399/400) without adding noise to the bulk.
N_QUANTILES = 64


def source_quantiles(sources: np.ndarray, *, n_quantiles: int = N_QUANTILES) -> np.ndarray:
    """Quantiles of each (standardised) source at the midpoints ``(k + 1/2) / n``, shape (n_inputs, n).

    The grid is symmetric (``u_k = 1 - u_{n-1-k}``), so the quantiles of ``-s`` are exactly those of
    ``s`` reversed and negated: mirror matching is exact.
    """
    s = np.asarray(sources, dtype=float)
    s = (s - s.mean(axis=0)) / np.maximum(s.std(axis=0), 1e-12)
    u = (np.arange(n_quantiles) + 0.5) / n_quantiles
    lo = np.quantile(s, u[: (n_quantiles + 1) // 2], axis=0).T
    hi = -np.quantile(-s, u[: n_quantiles // 2], axis=0).T[:, ::-1]
    return np.hstack([lo, hi])


def _pair_costs(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Squared W2 distance of every source of ``qa`` to every one of ``qb`` or its mirror."""
    direct = np.mean((qa[:, None, :] - qb[None, :, :]) ** 2, axis=2)
    mirror = np.mean((qa[:, None, :] + qb[None, :, ::-1]) ** 2, axis=2)
    return np.minimum(direct, mirror)


def input_distance_from_quantiles(qa: np.ndarray, qb: np.ndarray) -> float:
    """RMS 2-Wasserstein distance of matched sources (unit-variance units).

    With different numbers of inputs, the sources left over in the larger model are compared with the
    standard normal (the density of an input that the smaller model does not distinguish from noise).
    """
    if qa.shape[0] < qb.shape[0]:
        qa, qb = qb, qa
    n = qa.shape[1]
    if qb.shape[0] < qa.shape[0]:
        gauss = ndtri((np.arange(n) + 0.5) / n)
        qb = np.vstack([qb, np.tile(gauss, (qa.shape[0] - qb.shape[0], 1))])
    cost = _pair_costs(qa, qb)
    rows, cols = linear_sum_assignment(cost)
    return float(np.sqrt(max(float(cost[rows, cols].mean()), 0.0)))


def input_distance_row(qa: np.ndarray, qbs: list[np.ndarray]) -> np.ndarray:
    """:func:`input_distance_from_quantiles` of ``qa`` against each of ``qbs``; the pair costs of
    models with as many sources as ``qa`` are computed in one batch (the same arithmetic)."""
    same = [i for i, qb in enumerate(qbs) if qb.shape == qa.shape]
    out = np.empty(len(qbs))
    if same:
        qb = np.stack([qbs[i] for i in same])  # (n, m, K)
        direct = np.mean((qa[None, :, None, :] - qb[:, None, :, :]) ** 2, axis=3)
        mirror = np.mean((qa[None, :, None, :] + qb[:, None, :, ::-1]) ** 2, axis=3)
        costs = np.minimum(direct, mirror)
        for i, cost in zip(same, costs, strict=True):
            rows, cols = linear_sum_assignment(cost)
            out[i] = np.sqrt(max(float(cost[rows, cols].mean()), 0.0))
    for i in set(range(len(qbs))) - set(same):
        out[i] = input_distance_from_quantiles(qa, qbs[i])
    return out
