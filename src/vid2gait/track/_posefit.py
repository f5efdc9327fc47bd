"""Fit the 2-D capsule model of :mod:`._capsules` to one silhouette: principal axis, grid, refinement.

Private helper of :mod:`vid2gait.track._autoinit`; inputs are valid (a non-empty boolean mask).
"""

from __future__ import annotations

import logging

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import least_squares

from . import _capsules as cap

logger = logging.getLogger(__name__)

_DEG = np.pi / 180.0
# Grids of the coarse search (radians): hip/knee for legs, shoulder/elbow for arms.
_LEG_GRID = np.array([(h, k) for h in np.arange(-45, 61, 7.5) for k in np.arange(0, 111, 10)]) * _DEG
_ARM_GRID = np.array([(s, e) for s in np.arange(-70, 71, 10) for e in np.arange(0, 121, 15)]) * _DEG
# Bounds of the refinement (radians), per parameter.
_LOW = np.array([-np.inf, -np.inf, -0.6, -np.inf] + [-1.2, -0.2] * 2 + [-1.8, -0.2] * 2)
_HIGH = np.array([np.inf, np.inf, 0.6, np.inf] + [1.4, 2.2] * 2 + [1.8, 2.5] * 2)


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


def _draw(ends: np.ndarray, radii: np.ndarray, shape: tuple[int, int], origin: np.ndarray,
          step: float) -> np.ndarray:
    """Rasterise capsules (pixel ends and radii) on a grid of ``shape`` with the given origin and step."""
    canvas = np.zeros(shape, np.uint8)
    pts = np.round((ends - origin) / step * 16).astype(np.int64)
    for (a, b), r in zip(pts, radii):
        th = max(1, int(round(2 * r / step)))
        cv2.line(canvas, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, th, cv2.LINE_8, 4)
    return canvas.astype(bool)


def _masks(p: np.ndarray, facing: int, chain: str, grid: np.ndarray, shape: tuple[int, int],
           origin: np.ndarray, step: float) -> np.ndarray:
    """Boolean masks ``(len(grid), n_pix)`` of one limb chain over a grid of its two angles."""
    seg = cap.CHAIN_SEGMENTS[chain]
    i0 = {"leg_a": cap.LEG_A, "arm_a": cap.ARM_A}[chain]
    out = np.empty((len(grid), shape[0] * shape[1]), bool)
    q = p.copy()
    for g, (u, v) in enumerate(grid):
        q[i0[0]], q[i0[1]] = u, v
        ends, radii = cap.segments(q, facing)
        out[g] = _draw(ends[seg], radii[seg], shape, origin, step).ravel()
    return out


def _best_pair(masks: np.ndarray, rest: np.ndarray, target: np.ndarray) -> tuple[int, int]:
    """The two grid entries whose union with ``rest`` best overlaps ``target`` (IoU)."""
    m = (masks & ~rest).astype(np.float32)
    t = target.astype(np.float32)
    a = m.sum(1)
    at = m @ t
    both = m @ m.T
    both_t = (m * t) @ m.T
    r, rt = rest.sum(), (rest & target).sum()
    inter = rt + at[:, None] + at[None, :] - both_t
    union = r + a[:, None] + a[None, :] - both + t.sum() - inter
    iou = inter / np.maximum(union, 1.0)
    i, j = np.unravel_index(int(np.argmax(iou)), iou.shape)
    return int(i), int(j)


def grid_search(p: np.ndarray, facing: int, sil: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """Legs, then arms, by an exhaustive search over pairs of grid poses (IoU with the silhouette)."""
    x0, y0, x1, y1 = box
    step = 2.0
    yy, xx = np.mgrid[y0:y1:2, x0:x1:2]
    shape = yy.shape
    origin = np.array([x0, y0], float)
    target = sil[yy.ravel(), xx.ravel()]
    p = p.copy()
    ends, radii = cap.segments(p, facing)
    trunk = _draw(ends[:2], radii[:2], shape, origin, step).ravel()
    legs = _masks(p, facing, "leg_a", _LEG_GRID, shape, origin, step)
    i, j = _best_pair(legs, trunk, target)
    p[list(cap.LEG_A)], p[list(cap.LEG_B)] = _LEG_GRID[i], _LEG_GRID[j]
    rest = trunk | legs[i] | legs[j]
    arms = _masks(p, facing, "arm_a", _ARM_GRID, shape, origin, step)
    i, j = _best_pair(arms, rest, target)
    p[list(cap.ARM_A)], p[list(cap.ARM_B)] = _ARM_GRID[i], _ARM_GRID[j]
    return p


def refine(p: np.ndarray, facing: int, sil: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """Least-squares refinement of all 12 parameters: silhouette covered, model inside the silhouette.

    Residuals (pixels): for silhouette pixels, their distance outside the nearest capsule; for points
    sampled inside the capsules, their distance to the silhouette (a distance transform, bilinear); plus
    weak priors that keep knees and elbows from bending the wrong way.
    """
    x0, y0, x1, y1 = box
    ys, xs = np.nonzero(sil[y0:y1, x0:x1])
    stride = max(1, len(xs) // 1200)
    pix = np.stack([xs[::stride] + x0, ys[::stride] + y0], 1).astype(float)
    outside = cv2.distanceTransform((~sil).astype(np.uint8), cv2.DIST_L2, 3)
    w_cov = 1.0 / np.sqrt(len(pix))

    def residuals(q: np.ndarray) -> np.ndarray:
        ends, radii = cap.segments(q, facing)
        cover = np.maximum(cap.distances(ends, radii, pix).min(axis=0), 0.0)
        inside = cap.axis_samples(ends, radii)
        dt = map_coordinates(outside, [inside[:, 1], inside[:, 0]], order=1, mode="nearest")
        prior = np.maximum(-q[[5, 7, 9, 11]], 0.0) * 20.0
        return np.concatenate([w_cov * cover, dt / np.sqrt(len(dt)), prior])

    lo, hi = _LOW.copy(), _HIGH.copy()
    lo[[0, 1, 3]] = p[[0, 1, 3]] - [40.0, 40.0, 0.3]
    hi[[0, 1, 3]] = p[[0, 1, 3]] + [40.0, 40.0, 0.3]
    start = np.clip(p, lo + 1e-6, hi - 1e-6)
    res = least_squares(residuals, start, bounds=(lo, hi), loss="soft_l1", f_scale=0.05,
                        x_scale=np.r_[1.0, 1.0, 0.02, 0.01, [0.05] * 8], max_nfev=60)
    return res.x


def fit_silhouette(sil: np.ndarray, facing: int) -> np.ndarray:
    """Fit the capsule model to a boolean silhouette; returns the 12 parameters of :mod:`._capsules`."""
    ys, xs = np.nonzero(sil)
    h, w = sil.shape
    m = 0.3 * (ys.max() - ys.min())
    box = (max(0, int(xs.min() - m)), max(0, int(ys.min() - m)),
           min(w, int(xs.max() + m + 1)), min(h, int(ys.max() + m + 1)))
    p = initial_root(sil, facing)
    p = grid_search(p, facing, sil, box)
    return refine(p, facing, sil, box)
