"""Least-squares refinement of the capsule model (:mod:`._capsules`) against target masks.

Private helper of :mod:`._posefit`. Two kinds of residual, in pixels:

- *cover*: a pixel of a target mask must lie inside one of the capsules allowed to explain it; the
  residual is its distance outside the nearest of them;
- *inside*: points sampled inside a capsule must lie on pixels of a mask where that capsule may be seen;
  the residual is the distance transform of the mask's complement there (bilinear).

With the whole silhouette as the only target this is a symmetric chamfer fit; with the silhouette split
into colour classes (trunk, near limbs, far limbs) each class constrains its own segments, which pins the
internal structure that the outline alone leaves ambiguous. The Jacobian is analytic in the distances and
numerical (cheap) in the capsule ends. The cover terms are compiled where Numba is (:mod:`vid2gait._jit`:
:func:`_cover_residuals_jit`, :func:`_cover_jacobian_jit`, the NumPy operations in the same order, so the
same values to the last bit).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import least_squares

from ..._jit import compiled
from . import _capsules as cap

# Bounds of the refinement (radians), per parameter.
_LOW = np.array([-np.inf, -np.inf, -0.6, -np.inf] + [-1.2, -0.2] * 2 + [-1.8, -0.2] * 2)
_HIGH = np.array([np.inf, np.inf, 0.6, np.inf] + [1.4, 2.2] * 2 + [1.8, 2.5] * 2)
_FLEX = [5, 7, 9, 11]  # knees and elbows: flexion is positive
_REF_COUNT = 300  # every group weighs as if it had this many residuals
_FLEX_PENALTY = 100.0  # residual per radian of a knee or elbow bent backwards
_FD_STEP = 1e-6  # finite-difference step of the capsule ends in the parameters
#: Default ``edge_pad`` (pixels): a low threshold on an anti-aliased edge keeps a fraction of its outer
#: pixel. Chosen on 24 rendered clips (pads of -0.4 to 0.8 px tried): 0.2 gave the lowest angle errors.
EDGE_PAD = 0.2


def _sample(mask: np.ndarray, box: tuple[int, int, int, int], n_max: int) -> np.ndarray:
    x0, y0, x1, y1 = box
    ys, xs = np.nonzero(mask[y0:y1, x0:x1])
    stride = max(1, len(xs) // n_max)
    return np.stack([xs[::stride] + x0, ys[::stride] + y0], 1).astype(float)


def bilinear_gradient(img: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact gradient of the bilinear interpolant of ``img`` at pixels ``pts`` (n, 2), as (gx, gy)."""
    h, w = img.shape
    ok = (pts[:, 0] >= 0) & (pts[:, 0] <= w - 1.001) & (pts[:, 1] >= 0) & (pts[:, 1] <= h - 1.001)
    x = np.clip(pts[:, 0], 0, w - 1.001)
    y = np.clip(pts[:, 1], 0, h - 1.001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    a, b = img[y0, x0], img[y0, x0 + 1]
    c, d = img[y0 + 1, x0], img[y0 + 1, x0 + 1]
    return ((1 - fy) * (b - a) + fy * (d - c)) * ok, ((1 - fx) * (c - a) + fx * (d - b)) * ok


def refine(
    p: np.ndarray,
    facing: int,
    box: tuple[int, int, int, int],
    cover: list[tuple[np.ndarray, list[int]]],
    inside: list[tuple[list[int], np.ndarray]],
    *,
    max_nfev: int = 60,
    edge_pad: float = EDGE_PAD,
) -> tuple[np.ndarray, float]:
    """Refine the 12 parameters ``p`` (robust least squares, soft L1 at 2 pixels); return them and the
    final robust cost.

    Parameters
    ----------
    p : ndarray of shape (12,)
        Start.
    facing : {+1, -1}
    box : (x0, y0, x1, y1)
        Region of the target pixels.
    cover : list of (mask, segments)
        Boolean masks (h, w) and the segment indices (of :data:`._capsules.SEGMENTS`) that may cover them.
    inside : list of (segments, mask)
        Segment indices and the boolean mask (h, w) their inside points must fall on.
    edge_pad : float
        Pixels added to every radius: a foreground mask thresholded on an anti-aliased or slightly
        blurred edge reaches a little beyond the true outline.
    """
    def segs_of(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ends, radii = cap.segments(q, facing)
        return ends, radii + edge_pad

    groups_c = []
    for mask, segs in cover:
        pix = _sample(mask, box, 500)
        if len(pix):
            groups_c.append((pix, np.asarray(segs), np.sqrt(_REF_COUNT / len(pix))))
    groups_i = []
    for seg_list, mask in inside:
        dt = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
        idx = np.asarray(seg_list)
        n = len(cap.axis_samples(*(a[idx] for a in cap.segments(p, facing))))
        groups_i.append((idx, dt, np.sqrt(_REF_COUNT / n)))

    def residuals(q: np.ndarray) -> np.ndarray:
        ends, radii = segs_of(q)
        out = []
        for pix, segs, w in groups_c:
            out.append(_cover_residuals(pix, segs, w, ends, radii))
        for segs, dt, w in groups_i:
            pts = cap.axis_samples(ends[segs], radii[segs])
            out.append(w * map_coordinates(dt, [pts[:, 1], pts[:, 0]], order=1, mode="nearest"))
        out.append(np.maximum(-q[_FLEX], 0.0) * _FLEX_PENALTY)
        return np.concatenate(out)

    def jacobian(q: np.ndarray) -> np.ndarray:
        ends, radii = segs_of(q)
        d_ends, d_radii = _end_derivatives(segs_of, q, ends, radii)
        blocks = [_cover_jacobian(pix, segs, w, ends, radii, d_ends, d_radii) for pix, segs, w in groups_c]
        blocks += [_inside_jacobian(segs, dt, w, ends, radii, d_ends, d_radii) for segs, dt, w in groups_i]
        jp = np.zeros((cap.N_PARAMS, len(_FLEX)))
        jp[_FLEX, np.arange(len(_FLEX))] = np.where(q[_FLEX] < 0, -_FLEX_PENALTY, 0.0)
        blocks.append(jp)
        return np.concatenate(blocks, axis=1).T

    lo, hi = _LOW.copy(), _HIGH.copy()
    lo[[0, 1, 3]] = p[[0, 1, 3]] - [40.0, 40.0, 0.3]
    hi[[0, 1, 3]] = p[[0, 1, 3]] + [40.0, 40.0, 0.3]
    start = np.clip(p, lo + 1e-6, hi - 1e-6)
    res = least_squares(residuals, start, jac=jacobian, bounds=(lo, hi), loss="soft_l1", f_scale=2.0,
                        x_scale=np.r_[1.0, 1.0, 0.02, 0.01, [0.05] * 8], max_nfev=max_nfev)
    return res.x, float(res.cost)


def _end_derivatives(segs_of, q: np.ndarray, ends: np.ndarray, radii: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives of the capsule ends and radii in each parameter (finite differences: cheap)."""
    h = _FD_STEP
    d_ends = np.empty((cap.N_PARAMS,) + ends.shape)
    d_radii = np.empty((cap.N_PARAMS,) + radii.shape)
    for k in range(cap.N_PARAMS):
        qk = q.copy()
        qk[k] += h
        e, r = segs_of(qk)
        d_ends[k], d_radii[k] = (e - ends) / h, (r - radii) / h
    return d_ends, d_radii


def _cover_residuals(pix: np.ndarray, segs: np.ndarray, w: float, ends: np.ndarray, radii: np.ndarray
                     ) -> np.ndarray:
    """The cover residuals of one group: each pixel's distance outside the nearest allowed capsule, times
    the group's weight."""
    kernel = compiled(_cover_residuals_jit)
    if kernel is None:
        return w * np.maximum(cap.distances(ends[segs], radii[segs], pix).min(axis=0), 0.0)
    out = np.empty(len(pix))
    kernel(pix, np.ascontiguousarray(ends[segs]), np.ascontiguousarray(radii[segs]), float(w), out)
    return out


def _cover_jacobian(pix: np.ndarray, segs: np.ndarray, w: float, ends: np.ndarray, radii: np.ndarray,
                    d_ends: np.ndarray, d_radii: np.ndarray) -> np.ndarray:
    """Jacobian block (n_params, n_pix) of the cover residuals: analytic in the distance to the nearest
    allowed capsule."""
    kernel = compiled(_cover_jacobian_jit)
    if kernel is not None:
        out = np.empty((d_ends.shape[0], len(pix)))
        kernel(pix, segs.astype(np.int64), float(w), ends, radii, d_ends, d_radii, out)
        return out
    a, b = ends[segs, 0, None, :], ends[segs, 1, None, :]
    d = b - a
    t = np.clip(((pix[None] - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0.0, 1.0)
    diff = pix[None] - (a + t[..., None] * d)
    dist = np.sqrt((diff**2).sum(-1))
    k_best = np.argmin(dist - radii[segs, None], axis=0)
    cols = np.arange(len(pix))
    tb = t[k_best, cols]
    nrm = diff[k_best, cols] / np.maximum(dist[k_best, cols], 1e-9)[:, None]
    active = (dist[k_best, cols] - radii[segs][k_best]) > 0
    sk = segs[k_best]
    j = -((1 - tb)[None, :, None] * d_ends[:, sk, 0, :] + tb[None, :, None] * d_ends[:, sk, 1, :])
    j = (j * nrm[None]).sum(-1) - d_radii[:, sk]
    return j * (active[None] * w)


def _inside_jacobian(segs: np.ndarray, dt: np.ndarray, w: float, ends: np.ndarray, radii: np.ndarray,
                     d_ends: np.ndarray, d_radii: np.ndarray) -> np.ndarray:
    """Jacobian block of the inside residuals: the distance transform's gradient at the moved samples."""
    h = _FD_STEP
    pts = cap.axis_samples(ends[segs], radii[segs])
    gx, gy = bilinear_gradient(dt, pts)
    moved = cap.axis_samples(ends[segs][None] + h * d_ends[:, segs], radii[segs][None] + h * d_radii[:, segs])
    dp = (moved - pts[None]) / h
    return (dp[..., 0] * gx + dp[..., 1] * gy) * w


def _cover_residuals_jit(pix, ends, radii, w, out):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`_cover_residuals` point by point (``ends``, ``radii``: the allowed capsules'), with
    :func:`._capsules.distances`' operations (a NaN distance wins the minimum, as in ``np.min``)."""
    for i in range(pix.shape[0]):
        px, py = pix[i, 0], pix[i, 1]
        m = np.inf
        for s in range(ends.shape[0]):
            ax, ay = ends[s, 0, 0], ends[s, 0, 1]
            dx, dy = ends[s, 1, 0] - ax, ends[s, 1, 1] - ay
            dd = dx * dx + dy * dy
            if dd < 1e-12:
                dd = 1e-12
            t = ((px - ax) * dx + (py - ay) * dy) / dd
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            ex, ey = px - (ax + t * dx), py - (ay + t * dy)
            v = np.sqrt(ex * ex + ey * ey) - radii[s]
            if v != v:
                m = v
                break
            if v < m:
                m = v
        out[i] = w * (m if m >= 0.0 or m != m else 0.0)


def _cover_jacobian_jit(pix, segs, w, ends, radii, d_ends, d_radii, out):  # pragma: no cover - compiled
    """:func:`_cover_jacobian` point by point into ``out`` (n_params, n_pix): the nearest allowed capsule
    (the first of a tie, a NaN distance first, as ``np.argmin``) and its derivatives."""
    for i in range(pix.shape[0]):
        px, py = pix[i, 0], pix[i, 1]
        kb, best, nan_seen = 0, np.inf, False
        tb, exb, eyb, distb = 0.0, 0.0, 0.0, 0.0
        for k in range(segs.shape[0]):
            s = segs[k]
            ax, ay = ends[s, 0, 0], ends[s, 0, 1]
            dx, dy = ends[s, 1, 0] - ax, ends[s, 1, 1] - ay
            dd = dx * dx + dy * dy
            if dd < 1e-12:
                dd = 1e-12
            t = ((px - ax) * dx + (py - ay) * dy) / dd
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            ex, ey = px - (ax + t * dx), py - (ay + t * dy)
            dist = np.sqrt(ex * ex + ey * ey)
            v = dist - radii[s]
            if not nan_seen and (v != v or v < best):
                kb, best, tb, exb, eyb, distb, nan_seen = k, v, t, ex, ey, dist, v != v
        den = distb if distb >= 1e-9 else 1e-9
        nx, ny = exb / den, eyb / den
        s = segs[kb]
        aw = w if distb - radii[s] > 0 else 0.0
        u = 1 - tb
        for p in range(d_ends.shape[0]):
            jx = -(u * d_ends[p, s, 0, 0] + tb * d_ends[p, s, 1, 0])
            jy = -(u * d_ends[p, s, 0, 1] + tb * d_ends[p, s, 1, 1])
            out[p, i] = ((jx * nx + jy * ny) - d_radii[p, s]) * aw
