"""Both legs re-estimated over the whole clip from the person's foreground and a walking prior
(issue 14's hypotheses where the image is ambiguous; the post stage :class:`._legstage.FitLegs`).

Per frame, every pair of single-leg configurations of :mod:`._leghyp` is scored on the foreground below
the pelvis (root and trunk as tracked); the best few distinct pairs, each in both labellings, are the
frame's hypotheses. Over time a Viterbi picks one hypothesis per frame: the image score (nats per leg
area, times ``image_weight``) and, between consecutive frames, the gait prior of :mod:`._gaitprior` on
each leg's (hip, knee, hip velocity, knee velocity) (a leg does not jump, and a swing leg goes on
swinging through a crossing). The prior only picks among what the image offers; whether a leg is
*reported* is the image's alone: its **margin**, how much better (nats per leg area) the frame's
chosen pair explains the mask than the best pair whose leg is elsewhere (more than
:data:`DISTINCT_DEG` off in thigh or shank, with either labelling). A leg whose margin is below
``min_margin`` is unknown there: the image does not decide it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...body import Skeleton
from ._gaitprior import GaitPrior
from ._leghyp import (
    Crop,
    LegFrame,
    LegGrid,
    frame_masks,
    leg_area,
    leg_crop,
    leg_frames,
    leg_points,
    pair_scores,
)
from ._legswap import mirror_angles

__all__ = ["LegFitParams", "LegFit", "fit_legs", "leg_margins", "DISTINCT_DEG", "N_HYPOTHESES",
           "MIRROR_MARGIN"]

#: a leg more than this far (degrees, thigh or shank) from the chosen one is "elsewhere" for the margin:
#: under the 20-deg limit of a confidently wrong leg, over the grid's steps
DISTINCT_DEG = 15.0
#: hypotheses kept per frame (distinct pairs, each in both labellings): enough for the legs' few
#: look-alikes in a side view (crossed, mirrored, a shank folded behind the other)
N_HYPOTHESES = 24
#: single-leg configurations scored in pairs, per leg (the best distinct ones by their own score)
N_SINGLES = 30
#: the kept pairs are at least this far apart (degrees, as :data:`DISTINCT_DEG`): neighbours on the grid
#: are one hypothesis
_NMS_DEG = 8.0
#: the mirrored facing's legs are taken where they cost this much less over the clip (nats): the knees'
#: bend is seen in every frame, a clip's worth of evidence, not a frame's
MIRROR_MARGIN = 20.0
#: the coarse grid (the facing's and the root's choice) has this many times the fine grid's steps
COARSE = 2
#: root hypotheses, forward shifts of the hips (thigh lengths) and scales of the legs: the tracked pelvis
#: is a few px off the person and its scale drifts (render-person: the pelvis at the back of the body,
#: the legs 20 % too long)
ROOT_FORWARD = (-0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45)
ROOT_SCALE = (0.8, 0.9, 1.0, 1.1, 1.2)
#: the root hypothesis of a frame is the median of the best ones over this many frames
ROOT_SMOOTH = 5
#: the mirrored facing is tried on every this-many frames (a clip's decision: half the frames decide it
#: as well, at three quarters of the cost)
FACING_EVERY = 2
#: one leg's prior cost between two frames is capped here (nats): a misfit frame, not a forbidden path
_MAX_PRIOR_COST = 25.0


@dataclass(frozen=True)
class LegFitParams:
    """The stage's tuning (``PostOptions.legfit_*``): the image score's weight (nats per leg area of
    score), the prior's weight, the tracker's angle noise widening the prior (degrees), and the margin
    a leg needs to be reported (nats per leg area)."""

    image_weight: float
    prior_weight: float
    noise_deg: float
    min_margin: float


@dataclass(frozen=True, eq=False)
class LegFit:
    """The fit's result: each frame's chosen hip and knee flexions ``(n, 4)`` (left hip, knee, right
    hip, knee; NaN where not fitted), each leg's margin ``(n, 2)`` (NaN where not fitted), the frames
    fitted ``(n,)``, whether the legs are those of the mirrored facing, and what the mirror gains (nats
    over the clip; positive: the mirror fits better), and each frame's root hypothesis ``(n, 2)``
    (forward, scale; :func:`_best_root`) and the legs' hip, knee and ankle ``(n, 2, 3, 2)`` in input px
    (on the root hypothesis: the keypoints to report)."""

    legs: np.ndarray
    margin: np.ndarray
    fitted: np.ndarray
    mirrored: bool = False
    mirror_gain: float = 0.0
    moves: np.ndarray | None = None
    points: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class _Hyps:
    """One frame's hypotheses: the left and right configurations ``(k,)`` (indices into ``index``, the
    grid configurations ``(u,)`` that were scored) and their image scores ``(k,)`` (nats per leg area);
    the frame's pair scores ``(u, u)`` (left rows, right columns)."""

    left: np.ndarray
    right: np.ndarray
    score: np.ndarray
    pairs: np.ndarray
    index: np.ndarray


def _top_singles(scores: np.ndarray, dist: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` best single-leg configurations of ``scores`` ``(m,)``, each more than :data:`_NMS_DEG`
    from the better ones."""
    kept: list[int] = []
    for i in np.argsort(scores)[::-1]:
        if kept and dist[i, kept].min() <= _NMS_DEG:
            continue
        kept.append(int(i))
        if len(kept) >= k:
            break
    return np.array(kept)


def _scored_pairs(left: np.ndarray, right: np.ndarray, weight: np.ndarray, dist: np.ndarray, area: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The pair scores (nats per leg area) over the best single configurations of either leg (a leg's
    own score: the foreground it covers), and their grid indices: both legs of the true pose cover
    foreground alone, so they are among them."""
    w = weight.astype(np.float32)
    index = np.union1d(_top_singles(left @ w, dist, N_SINGLES), _top_singles(right @ w, dist, N_SINGLES))
    return pair_scores(left[index], right[index], weight) / max(area, 1.0), index


def _kept_pairs(scores: np.ndarray, dist: np.ndarray) -> list[tuple[int, int]]:
    """The best distinct (unordered) pairs of ``scores`` ``(u, u)``, greedily: a pair is kept where it
    is more than :data:`_NMS_DEG` from every kept one under either labelling (``dist`` ``(u, u)``)."""
    flat = np.argsort(scores, axis=None)[::-1]
    ii, jj = np.unravel_index(flat, scores.shape)
    kept: list[tuple[int, int]] = []
    ki, kj = np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    for i, j in zip(ii, jj):
        if len(kept):
            same = np.maximum(dist[i, ki], dist[j, kj])
            swap = np.maximum(dist[i, kj], dist[j, ki])
            if np.minimum(same, swap).min() <= _NMS_DEG:
                continue
        kept.append((int(i), int(j)))
        ki, kj = np.append(ki, i), np.append(kj, j)
        if len(kept) >= N_HYPOTHESES:
            break
    return kept


def _frame_hyps(scores: np.ndarray, index: np.ndarray, dist: np.ndarray) -> _Hyps:
    kept = _kept_pairs(scores, dist[np.ix_(index, index)])
    pairs = kept + [(j, i) for i, j in kept if i != j]
    left = np.array([p[0] for p in pairs])
    right = np.array([p[1] for p in pairs])
    return _Hyps(left, right, scores[left, right], scores, index)


def leg_margins(scores: np.ndarray, dist: np.ndarray, i: int, j: int) -> tuple[float, float]:
    """Each leg's margin at the pair (``i`` left, ``j`` right) of ``scores`` ``(m, m)``: its score less
    the best score of a pair whose left (right) leg is elsewhere (more than :data:`DISTINCT_DEG`) under
    the labelling that matches the pair best."""
    same = np.maximum(dist[:, i][:, None], dist[:, j][None, :])
    swap = np.maximum(dist[:, j][:, None], dist[:, i][None, :])
    use_same = same <= swap
    # the distance of each leg of every pair to its partner under the better labelling
    # (rows: the pair's left configuration a, columns: its right one b; swapped, b stands for the left leg)
    d_left = np.where(use_same, dist[:, i][:, None], dist[:, i][None, :])
    d_right = np.where(use_same, dist[:, j][None, :], dist[:, j][:, None])
    out = []
    for d in (d_left, d_right):
        other = scores[d > DISTINCT_DEG]
        out.append(float(scores[i, j] - other.max()) if other.size else math.inf)
    return out[0], out[1]


def _transition(prior: GaitPrior, grid: LegGrid, a: np.ndarray, b: np.ndarray, fps: float,
                noise: np.ndarray) -> np.ndarray:
    """``(len(a), len(b))``: one leg's prior cost (nats, capped) going from configuration ``a`` to
    ``b`` (grid indices) between consecutive frames."""
    ua, ia = np.unique(a, return_inverse=True)
    ub, ib = np.unique(b, return_inverse=True)
    hb, kb = grid.hip[ub][None, :], grid.knee[ub][None, :]
    vh = (hb - grid.hip[ua][:, None]) * fps
    vk = (kb - grid.knee[ua][:, None]) * fps
    states = np.stack(np.broadcast_arrays(hb, kb, vh, vk), axis=-1)
    cost = np.minimum(-prior.log_density(states, noise), _MAX_PRIOR_COST)
    return cost[np.ix_(ia, ib)]


def _viterbi(hyps: list[_Hyps], prior: GaitPrior, grid: LegGrid, fps: float, p: LegFitParams
             ) -> tuple[list[int], float]:
    """The chosen hypothesis of each frame of one run of consecutive frames, and its cost (nats)."""
    s = math.radians(p.noise_deg)
    noise = np.array([s, s, s * math.sqrt(2.0) * fps, s * math.sqrt(2.0) * fps])
    cost = -p.image_weight * hyps[0].score
    back = []
    for prev, cur in zip(hyps[:-1], hyps[1:]):
        step = p.prior_weight * (_transition(prior, grid, prev.left, cur.left, fps, noise)
                                 + _transition(prior, grid, prev.right, cur.right, fps, noise))
        total = cost[:, None] + step
        arg = np.argmin(total, axis=0)
        back.append(arg)
        cost = total[arg, np.arange(len(arg))] - p.image_weight * cur.score
    path = [int(np.argmin(cost))]
    for arg in reversed(back):
        path.append(int(arg[path[-1]]))
    return path[::-1], float(cost.min())


def _runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``[a, b)`` of consecutive True frames."""
    out, start = [], None
    for t, v in enumerate(ok):
        if v and start is None:
            start = t
        elif not v and start is not None:
            out.append((start, t))
            start = None
    if start is not None:
        out.append((start, len(ok)))
    return out


def _decode(hyps: list[_Hyps | None], prior: GaitPrior, grid: LegGrid, dist: np.ndarray, fps: float,
            p: LegFitParams) -> tuple[np.ndarray, np.ndarray, float]:
    """The Viterbi's legs ``(n, 4)`` and margins ``(n, 2)`` over every run of frames with hypotheses,
    and the total cost (nats)."""
    n = len(hyps)
    legs, margin = np.full((n, 4), np.nan), np.full((n, 2), np.nan)
    total = 0.0
    for a, b in _runs(np.array([h is not None for h in hyps])):
        run = [h for h in hyps[a:b] if h is not None]
        path, cost = _viterbi(run, prior, grid, fps, p)
        total += cost
        for t, k in zip(range(a, b), path):
            h = run[t - a]
            li, lj = int(h.left[k]), int(h.right[k])
            i, j = int(h.index[li]), int(h.index[lj])
            legs[t] = grid.hip[i], grid.knee[i], grid.hip[j], grid.knee[j]
            margin[t] = leg_margins(h.pairs, dist[np.ix_(h.index, h.index)], li, lj)
    return legs, margin, total


def _views(skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, idx: np.ndarray, facing: str, yaw: float,
           factor: float) -> list[list[LegFrame | None]]:
    """Each frame's legs under the facing as tracked and mirrored (:func:`._legswap.mirror_angles`: the
    same image, the knees bending the other way)."""
    mirrored_root = np.array(root, dtype=float)
    mirrored_root[:, 2] *= -1.0
    other = "left" if facing == "right" else "right"
    return [leg_frames(skeleton, angles, root, facing=facing, yaw=yaw, factor=factor, frames=idx),
            leg_frames(skeleton, mirror_angles(angles), mirrored_root, facing=other, yaw=yaw, factor=factor,
                       frames=idx)]


def _best_root(skeleton: Skeleton, coarse: LegGrid, cdist: np.ndarray, lf: LegFrame, crop: Crop,
               area: float) -> tuple[float, tuple[float, float]]:
    """The best score (nats per leg area) of the coarse grid's pairs over the root hypotheses, and
    the hypothesis (forward, scale) that gave it: the forward shift at the tracked scale, then the
    scale at that shift, then the shift again at that scale (a coordinate search over the grids of
    :data:`ROOT_FORWARD` and :data:`ROOT_SCALE`)."""
    seen: dict[tuple[float, float], float] = {}

    def score(move: tuple[float, float]) -> float:
        if move not in seen:
            left, right = frame_masks(skeleton, coarse, lf.moved(*move), crop)
            seen[move] = float(_scored_pairs(left, right, crop.weight, cdist, area)[0].max())
        return seen[move]

    fwd, sc = 0.0, 1.0
    fwd = max(ROOT_FORWARD, key=lambda f: score((f, sc)))
    sc = max(ROOT_SCALE, key=lambda s: score((fwd, s)))
    fwd = max(ROOT_FORWARD, key=lambda f: score((f, sc)))
    return score((fwd, sc)), (fwd, sc)


def _smoothed(values: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """``(n, 2)``: each frame's root hypothesis (forward, scale), the running median of the frames'
    best ones ``values`` over :data:`ROOT_SMOOTH` frames (a root moves smoothly; one frame's best may
    be a fluke)."""
    out = values.copy()
    half = ROOT_SMOOTH // 2
    for t in np.flatnonzero(ok):
        near = np.arange(max(int(t) - half, 0), min(int(t) + half + 1, len(ok)))
        out[t] = np.median(values[near[ok[near]]], axis=0)
    return out


def fit_legs(skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, use: np.ndarray, *, facing: str,
             yaw: float, factor: float, fps: float, foreground: Callable[[int], np.ndarray],
             box: Callable[[int], np.ndarray | None], prior: GaitPrior, params: LegFitParams) -> LegFit:
    """Both legs of the frames ``use`` ``(n,)`` fitted to ``foreground(t)`` (working size, shadows out;
    ``box(t)``: the person's box in working px or None), trunk as tracked (``angles`` ``(n, 8)``, ``root``
    ``(n, 4)`` input px; the skeleton as tracked), the hips and scale among the root hypotheses
    (:func:`_best_root`).

    The facing is the clip's: as tracked or mirrored, whichever the coarse grid's best pairs fit better
    over the clip by :data:`MIRROR_MARGIN`; then each frame's root hypothesis (smoothed), and on it the
    fine grid's hypotheses, the Viterbi and the margins."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):  # small products: threads cost more than they gain
        return _fit(skeleton, angles, root, use, facing, yaw, factor, fps, foreground, box, prior, params)


def _fit(skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, use: np.ndarray, facing: str, yaw: float,
         factor: float, fps: float, foreground: Callable[[int], np.ndarray],
         box: Callable[[int], np.ndarray | None], prior: GaitPrior, params: LegFitParams) -> LegFit:
    grid, coarse = LegGrid.default(), LegGrid.default(COARSE)
    dist, cdist = grid.distance_deg(), coarse.distance_deg()
    n = len(angles)
    idx = np.flatnonzero(use)
    views = _views(skeleton, angles, root, idx, facing, yaw, factor)
    g = skeleton.geometry
    crops: list[Crop | None] = [None] * n
    found = np.full((2, n), -math.inf)
    choice = np.zeros((2, n, 2))
    for t in idx:
        lf0 = views[0][t]
        if lf0 is None:
            continue
        legs_px = lf0.thigh_px * (g["thigh"] + g["shank"]) / g["thigh"] * max(ROOT_SCALE)
        crop = leg_crop(lf0, legs_px, foreground(int(t)), box(int(t)), lf0.thigh_px)
        if crop is None or not np.any(crop.weight > 0):
            continue
        crops[t] = crop
        area = leg_area(skeleton, lf0)
        for v in (0, 1) if len(crops) - crops.count(None) <= 1 or t % FACING_EVERY == 0 else (0,):
            lfv = views[v][t]
            assert lfv is not None  # (both views of a frame are known or neither)
            found[v, t], choice[v, t] = _best_root(skeleton, coarse, cdist, lfv, crop, area)
    ok = np.isfinite(found[0])
    both = ok & np.isfinite(found[1])
    gain = float(found[1, both].sum() - found[0, both].sum()) * params.image_weight
    v = int(gain > MIRROR_MARGIN)
    if v:  # (the root of the frames the mirror was not tried on)
        for t in np.flatnonzero(ok & ~both):
            lfv, crop, lf0 = views[1][t], crops[t], views[0][t]
            assert lfv is not None and crop is not None and lf0 is not None
            found[1, t], choice[1, t] = _best_root(skeleton, coarse, cdist, lfv, crop,
                                                   leg_area(skeleton, lf0))
    moves = _smoothed(choice[v], ok)
    hyps: list[_Hyps | None] = [None] * n
    for t in np.flatnonzero(ok):
        crop = crops[t]
        lf = views[v][t]
        assert crop is not None and lf is not None
        left, right = frame_masks(skeleton, grid, lf.moved(*moves[t]), crop)
        hyps[t] = _frame_hyps(*_scored_pairs(left, right, crop.weight, dist, leg_area(skeleton, lf)), dist)
    legs, margin, _ = _decode(hyps, prior, grid, dist, fps, params)
    points = np.full((n, 2, 3, 2), np.nan)
    for t in np.flatnonzero(ok & np.isfinite(legs).all(axis=1)):
        lf = views[v][t]
        assert lf is not None
        lf = lf.moved(*moves[t])
        for side in (0, 1):
            unit = leg_points(skeleton, legs[t, [2 * side]], legs[t, [2 * side + 1]])[0, :3]
            points[t, side] = lf.hips[side] + unit @ lf.maps[side].T
    return LegFit(legs, margin, ok, bool(v), gain, np.where(ok[:, None], moves, np.nan), points / factor)
