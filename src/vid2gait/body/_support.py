"""Support maps: per-pixel segment label, depth and 3-D surface point of the posed capsule model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import compiled
from ..errors import InputShapeError

__all__ = ["SupportMap", "render_support"]


@dataclass(frozen=True, eq=False)
class SupportMap:
    """The capsule model rendered into an image grid, nearest surface per pixel.

    Parameters
    ----------
    labels : ndarray of int16, shape (H, W)
        Segment index of the nearest surface (``Skeleton.segment_names`` order); -1 for background.
    depth : ndarray of float32, shape (H, W)
        Camera-frame Z of that surface (scene units; smaller is nearer); +inf for background.
    points : ndarray of float32, shape (H, W, 3)
        Camera-frame 3-D surface point (X, Y, Z), scene units, with the pelvis at the origin; NaN for
        background.
    level_scale : float
        Image scale of this map relative to the pose's pixels (0.5 = one pyramid level down).
    """

    labels: np.ndarray
    depth: np.ndarray
    points: np.ndarray
    level_scale: float = 1.0


def render_support(skeleton, pose, shape: tuple[int, int], *, level_scale: float = 1.0,
                   with_points: bool = True) -> SupportMap:
    """Render the depth-ordered support map of ``skeleton`` at ``pose``.

    Convention
    ----------
    Pixel centres are at integer coordinates; a pixel belongs to a capsule when its centre lies within the
    projected radius of the capsule's axis. Depth is the front (camera-side) surface of the capsule; where
    capsules overlap, the nearer surface wins (self-occlusion of near and far limbs).

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose
    shape : (H, W)
        Grid size at ``level_scale``.
    level_scale : float, default 1.0
        Multiply the pose's pixel coordinates by this (pyramid level ``l`` has ``0.5 ** l``).
    with_points : bool, default True
        Also fill ``points`` (otherwise it is an empty array).

    Returns
    -------
    SupportMap
    """
    H, W = (int(v) for v in shape)
    if H <= 0 or W <= 0:
        raise InputShapeError(f"support map shape must be positive (H, W); got {shape!r}")
    s = float(pose.scale) * level_scale
    c = np.asarray(pose.position, dtype=float) * level_scale
    labels, sub_depth, box = rasterise(skeleton, pose, (H, W), level_scale=level_scale)
    depth = np.full((H, W), np.inf, dtype=np.float32)
    x0, y0, x1, y1 = box
    depth[y0:y1, x0:x1] = sub_depth
    if with_points:
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        sx = np.float32(s)
        pts = np.stack([(xx - np.float32(c[0])) / sx, (yy - np.float32(c[1])) / sx, depth], axis=-1)
        pts[labels < 0] = np.nan
    else:
        pts = np.empty((0, 0, 3), dtype=np.float32)
    return SupportMap(labels=labels, depth=depth, points=pts, level_scale=level_scale)


def rasterise(skeleton, pose, shape: tuple[int, int], *, level_scale: float = 1.0
              ) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
    """The labels of :func:`render_support` (int16, (H, W)), with the depth only on the box that holds
    the figure: ``depth`` (float32) is ``[y0:y1, x0:x1]`` of the full map for ``box = (x0, y0, x1, y1)``;
    every pixel outside the box is background (an empty box when no capsule is in view)."""
    H, W = (int(v) for v in shape)
    G = skeleton.segment_poses(pose)
    s = float(pose.scale) * level_scale
    c = np.asarray(pose.position, dtype=float) * level_scale
    ends = np.einsum("kij,kej->kei", G[:, :3, :3], skeleton.capsule_ends) + G[:, None, :3, 3]
    radii = np.asarray(skeleton.capsule_radii, dtype=float)
    kernel = compiled(_rasterise_jit)
    if kernel is not None:
        labels = np.empty((H, W), dtype=np.int16)
        depth_box, box = kernel(ends, radii, s, float(c[0]), float(c[1]), labels)
        return labels, depth_box, box
    labels = np.full((H, W), -1, dtype=np.int16)
    ends2 = ends[:, :, :2] * s + c
    lo = np.floor(ends2.min(axis=1) - (radii * s)[:, None]).astype(int)
    hi = np.ceil(ends2.max(axis=1) + (radii * s)[:, None]).astype(int) + 1
    np.maximum(lo, 0, out=lo)
    np.minimum(hi, (W, H), out=hi)
    inside = np.flatnonzero(np.all(hi > lo, axis=1))
    if len(inside) == 0:
        return labels, np.empty((0, 0), dtype=np.float32), (0, 0, 0, 0)
    bx0, by0 = (int(v) for v in lo[inside].min(axis=0))
    bx1, by1 = (int(v) for v in hi[inside].max(axis=0))
    depth = np.full((by1 - by0, bx1 - bx0), np.inf, dtype=np.float32)
    # per-capsule scalars in one go, float32 as the pixel grids
    a_all = ends2[:, 0].astype(np.float32)
    ab_all = (ends2[:, 1] - ends2[:, 0]).astype(np.float32)
    L2_all = (ab_all * ab_all).sum(axis=1)
    long_ = L2_all > 1e-12
    inv_all = np.zeros_like(L2_all)
    inv_all[long_] = np.float32(1.0) / L2_all[long_]
    c_all = ab_all * inv_all[:, None]
    params = np.empty((len(radii), 10), dtype=np.float32)
    params[:, 0:2] = a_all
    params[:, 2:4] = ab_all
    params[:, 4:6] = c_all
    params[:, 6] = ends[:, 0, 2]
    params[:, 7] = ends[:, 1, 2] - ends[:, 0, 2]
    params[:, 8] = (radii * radii).astype(np.float32)
    params[:, 9] = ((radii * s) ** 2).astype(np.float32)
    inv_s2 = np.float32(1.0 / (s * s))
    _draw_capsules(labels, depth, bx0, by0, lo, hi, inside, params, long_, inv_s2)
    return labels, depth, (bx0, by0, bx1, by1)


def _draw_capsules(labels: np.ndarray, depth: np.ndarray, bx0: int, by0: int, lo: np.ndarray, hi: np.ndarray,
                   inside: np.ndarray, params: np.ndarray, long_: np.ndarray, inv_s2: np.float32) -> None:
    """Draw the capsules ``inside`` into ``labels`` (full map) and ``depth`` (the box at ``bx0, by0``),
    nearest front surface per pixel centre: NumPy, capsule by capsule over its bounding window.

    ``params`` (n, 10) float32 per capsule: end A (x, y, px), A to B (x, y), (A to B) / |A to B|^2, Z at A,
    Z from A to B, radius^2 (scene units), radius^2 (px). :func:`_rasterise_jit` is the same
    arithmetic, pixel by pixel (the same maps, bit for bit).
    """
    H, W = labels.shape
    xs = np.arange(W, dtype=np.float32)
    ys = np.arange(H, dtype=np.float32)[:, None]
    lo_l, hi_l, long_l = lo.tolist(), hi.tolist(), long_.tolist()
    # per-capsule values as NumPy float32 scalars (an operation takes a Python float holding a float32
    # value to the same arithmetic, with more call overhead)
    a0, a1, ab0_l, ab1_l, c0_l, c1_l, zA, zAB, r3sq, rsq = (list(col) for col in params.T)
    for k in inside.tolist():
        x0, y0 = lo_l[k]
        x1, y1 = hi_l[k]
        px = xs[x0:x1] - a0[k]  # (w,)
        py = ys[y0:y1] - a1[k]  # (h, 1)
        if long_l[k]:
            ab0, ab1 = ab0_l[k], ab1_l[k]
            t = px * c0_l[k] + py * c1_l[k]
            np.maximum(t, _ZERO, out=t)  # (ufuncs: np.clip has more call overhead)
            np.minimum(t, _ONE, out=t)
            dx = t * ab0
            np.subtract(px, dx, out=dx)
            dy = t * ab1
            np.subtract(py, dy, out=dy)
        else:  # a disc (the head)
            t = np.zeros((y1 - y0, x1 - x0), dtype=np.float32)  # type: ignore[assignment]
            dx, dy = px + t, py + t  # type: ignore[assignment]
        d2 = np.multiply(dx, dx, out=dx)
        d2 += np.multiply(dy, dy, out=dy)
        # front surface of the capsule, then the depth test on the window (pixels off the capsule lose)
        q = d2 * inv_s2
        np.subtract(r3sq[k], q, out=q)
        np.maximum(q, _ZERO, out=q)
        np.sqrt(q, out=q)
        z = np.multiply(t, zAB[k], out=t)
        z += zA[k]
        z -= q
        sub_d = depth[y0 - by0:y1 - by0, x0 - bx0:x1 - bx0]
        win = z < sub_d
        win &= d2 < rsq[k]
        np.copyto(sub_d, z, where=win)
        np.copyto(labels[y0:y1, x0:x1], _LABELS[k] if k < len(_LABELS) else np.int16(k), where=win)


def _rasterise_jit(ends, radii, s, cx, cy, labels):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`rasterise` from the capsules' camera-frame ends (n, 2, 3), compiled by Numba: the same
    windows, float32 parameters and arithmetic as the NumPy path, pixel by pixel (the same maps bit for
    bit; tested). Fills ``labels`` (H, W); returns the depth on the box and the box."""
    H, W = labels.shape
    labels[:] = -1
    n = ends.shape[0]
    lo = np.empty((n, 2), dtype=np.int64)
    hi = np.empty((n, 2), dtype=np.int64)
    inside = np.zeros(n, dtype=np.bool_)
    bx0, by0, bx1, by1 = W, H, 0, 0
    for k in range(n):
        rs = radii[k] * s
        for d in range(2):
            e0 = ends[k, 0, d] * s + (cx if d == 0 else cy)
            e1 = ends[k, 1, d] * s + (cx if d == 0 else cy)
            lo[k, d] = max(int(np.floor(min(e0, e1) - rs)), 0)
            hi[k, d] = min(int(np.ceil(max(e0, e1) + rs)) + 1, W if d == 0 else H)
        if hi[k, 0] > lo[k, 0] and hi[k, 1] > lo[k, 1]:
            inside[k] = True
            bx0, by0 = min(bx0, lo[k, 0]), min(by0, lo[k, 1])
            bx1, by1 = max(bx1, hi[k, 0]), max(by1, hi[k, 1])
    if bx1 <= bx0:
        return np.empty((0, 0), dtype=np.float32), (0, 0, 0, 0)
    depth = np.full((by1 - by0, bx1 - bx0), np.inf, dtype=np.float32)
    zero = np.float32(0.0)
    one = np.float32(1.0)
    inv_s2 = np.float32(1.0 / (s * s))
    for k in range(n):
        if not inside[k]:
            continue
        ax, ay = ends[k, 0, 0] * s + cx, ends[k, 0, 1] * s + cy
        a0, a1 = np.float32(ax), np.float32(ay)
        ab0 = np.float32(ends[k, 1, 0] * s + cx - ax)
        ab1 = np.float32(ends[k, 1, 1] * s + cy - ay)
        L2 = ab0 * ab0 + ab1 * ab1
        long_ = L2 > 1e-12
        inv = one / L2 if long_ else zero
        c0, c1 = ab0 * inv, ab1 * inv
        zA = np.float32(ends[k, 0, 2])
        zAB = np.float32(ends[k, 1, 2] - ends[k, 0, 2])
        r3sq = np.float32(radii[k] * radii[k])
        rsq = np.float32((radii[k] * s) ** 2)
        lab = np.int16(k)
        for y in range(lo[k, 1], hi[k, 1]):
            py = np.float32(y) - a1
            for x in range(lo[k, 0], hi[k, 0]):
                px = np.float32(x) - a0
                if long_:
                    t = px * c0 + py * c1
                    t = max(t, zero)
                    t = min(t, one)
                    dx = px - t * ab0
                    dy = py - t * ab1
                else:
                    t = zero
                    dx = px + t
                    dy = py + t
                d2 = dx * dx + dy * dy
                if not d2 < rsq:
                    continue
                q = r3sq - d2 * inv_s2
                q = np.float32(np.sqrt(max(q, zero)))
                z = t * zAB + zA - q
                if z < depth[y - by0, x - bx0]:
                    depth[y - by0, x - bx0] = z
                    labels[y, x] = lab
    return depth, (bx0, by0, bx1, by1)


#: segment labels as 0-d int16 arrays (``np.copyto`` broadcasts them with less overhead than scalars)
_LABELS = [np.array(k, dtype=np.int16) for k in range(64)]
_ZERO, _ONE = np.array(0.0, dtype=np.float32), np.array(1.0, dtype=np.float32)  # (the same, as above)
