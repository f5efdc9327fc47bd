"""Fit the 2-D capsule model of :mod:`._capsules` to one silhouette: principal axis, grid, refinement.

Private helper of :mod:`vid2gait.track.init._auto`; inputs are valid (a non-empty boolean mask).
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

from .._shared import _SUBPIXEL, draw_capsules
from . import _capsules as cap
from ._capsule_fit import refine

logger = logging.getLogger(__name__)

_DEG = np.pi / 180.0
# Grids of the coarse search (radians): hip/knee for legs, shoulder/elbow for arms.
_LEG_GRID = np.array([(h, k) for h in np.arange(-45, 61, 7.5) for k in np.arange(0, 111, 10)]) * _DEG
_ARM_GRID = np.array([(s, e) for s in np.arange(-70, 71, 10) for e in np.arange(0, 121, 15)]) * _DEG


def initial_root(sil: np.ndarray, facing: int) -> np.ndarray:
    """Pelvis, lean and scale from the silhouette's height and the trunk's principal axis.

    Returns a parameter vector (limbs straight down).
    """
    ys, xs = np.nonzero(sil)
    y_top, y_bot = ys.min(), ys.max() + 1
    s = (y_bot - y_top) / (cap.STANDING_HEIGHT - 0.1)  # in gait the figure stands ~0.1 unit lower
    neck_y = y_top + (cap.HEAD_R + cap.NECK_HEAD) * s
    pelvis_y = neck_y + cap.TRUNK * s
    rows = np.arange(int(neck_y + 0.2 * s), int(pelvis_y - 0.1 * s))
    centres, used = [], []
    for r in rows:
        run = _longest_run(sil[r])
        if run is not None:
            centres.append(run)
            used.append(r)
    if len(used) >= 3:
        b, a = np.polyfit(np.array(used, float), np.array(centres), 1)
        lean = float(np.arctan(-b * facing))
        px = a + b * pelvis_y
    else:
        lean, px = 0.0, float(np.median(xs))
    return np.array([px, pelvis_y, lean, np.log(s)] + [0.0] * 8)


def _longest_run(row: np.ndarray) -> float | None:
    idx = np.flatnonzero(row)
    if idx.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[0, breaks + 1]
    ends = np.r_[breaks, idx.size - 1]
    i = int(np.argmax(ends - starts))
    return 0.5 * (idx[starts[i]] + idx[ends[i]])


def _masks(p: np.ndarray, facing: int, chain: str, grid: np.ndarray, shape: tuple[int, int],
           origin: np.ndarray, step: float) -> np.ndarray:
    """Boolean masks ``(len(grid), n_pix)`` of one limb chain over a grid of its two angles: each entry's
    capsules as :func:`~vid2gait.track._shared.draw_capsules` draws them (the same rounding, line widths
    and OpenCV calls), into one canvas (the radii, so the widths, do not change along the grid)."""
    seg = cap.CHAIN_SEGMENTS[chain]
    i0 = {"leg_a": cap.LEG_A, "arm_a": cap.ARM_A}[chain]
    q = p.copy()
    ends = np.empty((len(grid), len(seg), 2, 2))
    for g, (u, v) in enumerate(grid):
        q[i0[0]], q[i0[1]] = u, v
        ends[g] = cap.segments(q, facing)[0][seg]
    radii = cap.segments(p, facing)[1][seg]
    widths = [max(1, int(round(2 * float(r) / step))) for r in radii]
    pts = np.round((ends - origin) / step * _SUBPIXEL).astype(np.int64)
    canvas = np.zeros((len(grid), *shape), np.uint8)
    for g in range(len(grid)):
        for (a, b), th in zip(pts[g], widths):
            cv2.line(canvas[g], (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, th, cv2.LINE_8, 4)
    return canvas.reshape(len(grid), -1).astype(bool)


def _best_pair(masks: np.ndarray, rest: np.ndarray, target: np.ndarray) -> tuple[int, int, float]:
    """The two grid entries whose union with ``rest`` best overlaps ``target`` (IoU)."""
    r, rt, t_all = rest.sum(), (rest & target).sum(), target.sum()
    m = masks & ~rest
    keep = m.any(axis=0)  # pixels no candidate reaches only add constants
    m = m[:, keep].astype(np.float32)
    t = target[keep].astype(np.float32)
    a = m.sum(1)
    at = m @ t
    both = m @ m.T
    both_t = (m * t) @ m.T
    inter = rt + at[:, None] + at[None, :] - both_t
    union = r + a[:, None] + a[None, :] - both + t_all - inter
    iou = inter / np.maximum(union, 1.0)
    i, j = np.unravel_index(int(np.argmax(iou)), iou.shape)
    return int(i), int(j), float(iou[i, j])


def grid_search(p: np.ndarray, facing: int, sil: np.ndarray, box: tuple[int, int, int, int], *,
                arms: bool = True, legs: tuple[int, int] | None = None
                ) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Legs, then arms, by an exhaustive search over pairs of grid poses; the pose, its IoU and the leg
    grid entries. ``legs``: the entries a search from the same root (pelvis, lean, scale) found: the leg
    search sees only the root, the trunk and the legs, so it would find them again and is not repeated."""
    x0, y0, x1, y1 = box
    step = float(max(1, round(np.exp(p[3]) / 15.0)))  # ~15 samples per unit length
    yy, xx = np.mgrid[y0:y1:step, x0:x1:step].astype(int)
    shape = yy.shape
    origin = np.array([x0, y0], float)
    target = sil[yy.ravel(), xx.ravel()]
    p = p.copy()
    ends, radii = cap.segments(p, facing)
    trunk = draw_capsules(ends[:2], radii[:2], shape, origin=origin, step=step).ravel()
    if legs is None:
        leg_masks = _masks(p, facing, "leg_a", _LEG_GRID, shape, origin, step)
        i, j, iou = _best_pair(leg_masks, trunk, target)
        leg_i, leg_j = leg_masks[i], leg_masks[j]
    else:
        (i, j), iou = legs, np.nan  # (the IoU of the legs alone is not asked for with the arms)
        leg_i, leg_j = _masks(p, facing, "leg_a", _LEG_GRID[[i, j]], shape, origin, step)
    p[list(cap.LEG_A)], p[list(cap.LEG_B)] = _LEG_GRID[i], _LEG_GRID[j]
    if not arms:
        return p, iou, (i, j)
    rest = trunk | leg_i | leg_j
    arm_masks = _masks(p, facing, "arm_a", _ARM_GRID, shape, origin, step)
    a, b, iou = _best_pair(arm_masks, rest, target)
    p[list(cap.ARM_A)], p[list(cap.ARM_B)] = _ARM_GRID[a], _ARM_GRID[b]
    return p, iou, (i, j)


def fit_silhouette(sil: np.ndarray, facing: int, *, image: np.ndarray | None = None) -> np.ndarray:
    """Fit the capsule model to a boolean silhouette; returns the 12 parameters of :mod:`._capsules`.

    The principal-axis root is uncertain where the thighs meet the trunk: the grid search runs from nine
    roots (pelvis shifted by ±0.1 unit along the walk, lean ±4 deg); the three best by IoU are refined
    against the silhouette. When ``image`` is given and the trunk has a colour of its own, each is then
    refined with it (:func:`fit_trunk_colour`) and the lowest final cost wins; else the lowest silhouette
    cost.
    """
    box = _box(sil)
    every = list(range(len(cap.SEGMENTS)))
    root = initial_root(sil, facing)
    s = np.exp(root[3])
    starts = []
    for dx in (-0.1 * s, 0.0, 0.1 * s):
        for dlean in (-4 * _DEG, 0.0, 4 * _DEG):
            start = root.copy()
            start[0] += dx * facing
            start[2] += dlean
            starts.append(grid_search(start, facing, sil, box, arms=False))
    starts.sort(key=lambda pi: -pi[1])
    best: tuple[np.ndarray, float] | None = None
    for p, _, legs in starts[:3]:
        p, _, _ = grid_search(p, facing, sil, box, legs=legs)
        p, cost = refine(p, facing, box, cover=[(sil, every)], inside=[(every, sil)], max_nfev=30)
        if image is not None:
            p, cost = fit_trunk_colour(p, facing, image, sil, silhouette_cost=cost)
        if best is None or cost < best[1]:
            best = (p, cost)
    assert best is not None  # three starts at least
    return best[0]


def _box(sil: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(sil)
    h, w = sil.shape
    m = 0.3 * (ys.max() - ys.min())
    return (max(0, int(xs.min() - m)), max(0, int(ys.min() - m)),
            min(w, int(xs.max() + m + 1)), min(h, int(ys.max() + m + 1)))


def _capsule_mask(p: np.ndarray, facing: int, segs: list[int], shape: tuple[int, int], *,
                  shrink: float = 1.0, grow: float = 0.0) -> np.ndarray:
    ends, radii = cap.segments(p, facing)
    return draw_capsules(ends[segs], radii[segs] * shrink + grow, shape)


#: Chromaticity distance (rgb / (r + g + b)) below which trunk and limbs are taken to share a colour.
_MIN_CHROMA_GAP = 0.06


def trunk_pixels(p: np.ndarray, facing: int, image: np.ndarray, sil: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """Silhouette pixels surely of the trunk's colour and surely not, or None when trunk and limbs do not
    differ in colour.

    The image is averaged over ~0.12 body unit inside the silhouette and turned into chromaticity (a
    texture or shading scales brightness, not hue); the reference colours are the medians over the inner
    part of the fitted trunk and over the limbs away from it; each pixel takes the nearer reference. The
    two must differ by :data:`_MIN_CHROMA_GAP` and by three robust spreads of the limb colours along
    the line joining them.
    """
    s = float(np.exp(p[3]))
    k = max(3, int(round(0.12 * s)) | 1)
    m = sil.astype(np.float32)
    num = cv2.boxFilter(image * m[..., None], -1, (k, k), normalize=False).reshape(image.shape)
    den = cv2.boxFilter(m, -1, (k, k), normalize=False)
    smooth = num / np.maximum(den, 1e-6)[..., None]
    if smooth.shape[-1] > 1:  # chromaticity: a limb texture scales brightness, not hue
        smooth = smooth / np.maximum(smooth.sum(-1, keepdims=True), 1.0)
    inner = _capsule_mask(p, facing, [0], sil.shape, shrink=0.6) & sil
    limbs = sil & ~_capsule_mask(p, facing, [0, 1], sil.shape, grow=2.0)
    if inner.sum() < 10 or limbs.sum() < 10:
        return None
    t_ref = np.median(smooth[inner], axis=0)
    l_ref = np.median(smooth[limbs], axis=0)
    axis = (t_ref - l_ref) / max(float(np.linalg.norm(t_ref - l_ref)), 1e-9)
    pl = (smooth[limbs] - l_ref) @ axis  # the trunk's own pixels are mixed with the near arm's: not used
    spread = 3.0 * 1.4826 * np.median(np.abs(pl - np.median(pl)))
    gap = float(np.linalg.norm(t_ref - l_ref))
    if gap < max(_MIN_CHROMA_GAP, spread):
        return None
    d_t = ((smooth - t_ref) ** 2).sum(-1)
    d_l = ((smooth - l_ref) ** 2).sum(-1)
    trunk = (sil & (d_t < d_l)).astype(np.uint8)
    # the averaging window smears colours over the border: leave a margin of its size unassigned
    kernel = np.ones((k, k), np.uint8)
    sure_trunk = cv2.erode(trunk, kernel).astype(bool)
    sure_other = sil & ~cv2.dilate(trunk, kernel).astype(bool)
    return sure_trunk, sure_other


def fit_trunk_colour(p: np.ndarray, facing: int, image: np.ndarray, sil: np.ndarray, *,
                     silhouette_cost: float = np.inf) -> tuple[np.ndarray, float]:
    """Refine ``p`` with the trunk's own colour: the outline alone leaves the pelvis free to slide where
    the thighs meet the trunk. Trunk-coloured pixels must be covered by the trunk, the other silhouette
    pixels by the head and limbs, and every capsule must lie on the silhouette. Returns the parameters and
    the final cost; ``p`` and ``silhouette_cost`` unchanged when the trunk has no colour of its own."""
    classes = trunk_pixels(p, facing, image, sil)
    if classes is None:
        return p, silhouette_cost
    trunk, other = classes
    every = list(range(len(cap.SEGMENTS)))
    return refine(p, facing, _box(sil), cover=[(trunk, [0]), (other, every[1:])], inside=[(every, sil)],
                  max_nfev=40)
