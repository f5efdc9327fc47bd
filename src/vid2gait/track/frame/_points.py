"""Template points on the body model, image sampling and per-point visibility.

Convention
----------
Template points are fixed in the rest (body) frame: a grid over each segment's capsule in its own
sagittal plane (axis direction and the in-plane normal), ``spacing`` units apart, kept ``margin`` units
inside the rim so that they carry the limb's own texture, not its edge. The chain moves them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TemplatePoints", "make_points", "sample", "visible", "Pyramid"]


@dataclass(frozen=True, eq=False)
class TemplatePoints:
    """Points of the body model, in the rest frame."""

    segments: np.ndarray  # (n,) int
    rest: np.ndarray  # (n, 3)
    coarse: np.ndarray  # (n,) int: the finest pyramid level the point is used at is 0; coarser levels use
    # the points with coarse >= level


def make_points(skeleton, *, spacing: float, margin: float, levels: int) -> TemplatePoints:
    """Grid points over every segment (see module convention).

    Parameters
    ----------
    skeleton : Skeleton
    spacing : float
        Grid step, units (about one working pixel).
    margin : float
        Distance kept from the rim, units.
    levels : int
        Pyramid levels; a point used at level ``l`` lies on the grid of step ``spacing * 2**l``.
    """
    segs, pts, coarse = [], [], []
    for k, ((A, B), r) in enumerate(zip(skeleton.capsule_ends, skeleton.capsule_radii)):
        axis = B - A
        L = float(np.linalg.norm(axis))
        rr = r - margin
        if rr <= 0:
            rr = 0.5 * r
        if L < 1e-9:  # disc (head) in the x-y plane
            u, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
            ts = np.arange(-rr, rr + 1e-9, spacing)
            T, D = np.meshgrid(ts, ts, indexing="ij")
            keep = T ** 2 + D ** 2 <= rr ** 2
            ti, di = np.meshgrid(np.arange(len(ts)), np.arange(len(ts)), indexing="ij")
        else:
            u = axis / L
            n = np.cross([0.0, 0.0, 1.0], u)
            n /= np.linalg.norm(n)
            ts = np.arange(0.0, L + 1e-9, spacing)
            ds = np.arange(-rr, rr + 1e-9, spacing)
            T, D = np.meshgrid(ts, ds, indexing="ij")
            keep = np.ones_like(T, dtype=bool)
            ti, di = np.meshgrid(np.arange(len(ts)), np.arange(len(ds)), indexing="ij")
        P = A + T[keep, None] * u + D[keep, None] * n
        lv = np.zeros(P.shape[0], dtype=int)
        for lev in range(1, levels):
            step = 2 ** lev
            on = (ti[keep] % step == 0) & (di[keep] % step == 0)
            lv[on] = lev
        segs.append(np.full(len(P), k))
        pts.append(P)
        coarse.append(lv)
    return TemplatePoints(segments=np.concatenate(segs), rest=np.concatenate(pts),
                          coarse=np.concatenate(coarse))


def sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples of a float32 image (H, W[, C]) at points ``uv`` (n, 2), replicating the border."""
    import cv2

    n = len(uv)
    width = 4096  # remap maps must stay under SHRT_MAX columns
    rows = max(1, -(-n // width))
    m = np.zeros((rows * min(width, max(n, 1)), 2), dtype=np.float32)
    m[:n] = uv
    m = m.reshape(rows, -1, 2)  # type: ignore[assignment]
    out = cv2.remap(image, m, None, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(-1, image.shape[2])[:n] if image.ndim == 3 else out.reshape(-1)[:n]


def visible(labels: np.ndarray, uv: np.ndarray, segments: np.ndarray, *, ring: float = 1.0) -> np.ndarray:
    """Whether each point is the nearest surface at its pixel and at four pixels ``ring`` away.

    The ring keeps points off the borders of occluding limbs (antialiased edges, small pose errors).
    """
    H, W = labels.shape
    ok = np.ones(len(uv), dtype=bool)
    for dx, dy in ((0.0, 0.0), (ring, 0.0), (-ring, 0.0), (0.0, ring), (0.0, -ring)):
        x = np.rint(uv[:, 0] + dx).astype(np.int64)
        y = np.rint(uv[:, 1] + dy).astype(np.int64)
        inside = (x >= 0) & (x < W) & (y >= 0) & (y < H)
        lab = np.full(len(uv), -2, dtype=np.int64)
        lab[inside] = labels[y[inside], x[inside]]
        ok &= lab == segments
    return ok


class Pyramid:
    """Gaussian pyramid of one grey frame with its gradients, stacked (I, I_x, I_y) per level.

    ``reuse``: a pyramid of the same frame size and levels that is no longer needed; its buffers are
    overwritten (and it must not be used afterwards). The values are the same; the frame-sized
    allocations (page faults, cold caches) are what it saves.
    """

    def __init__(self, grey: np.ndarray, levels: int, *, presmooth: float = 0.8,
                 reuse: Pyramid | None = None) -> None:
        import cv2

        key: tuple[object, ...] = (grey.shape, levels, presmooth)
        bufs: dict[object, np.ndarray] | None = (
            reuse._bufs if (reuse is not None and reuse._key == key) else None)
        self._key: tuple[object, ...] = key
        if bufs is None:
            bufs = {}
        self._bufs: dict[object, np.ndarray] = bufs
        if "in" not in bufs:
            bufs["in"] = np.empty(grey.shape, dtype=np.float32)
        img: np.ndarray = bufs["in"]
        np.copyto(img, grey)
        if presmooth > 0:
            img = cv2.GaussianBlur(img, (0, 0), presmooth, dst=bufs.get("blur"))
            bufs["blur"] = img
        self.levels: list[np.ndarray] = []
        self.grey: list[np.ndarray] = []  # the intensity plane of each level, contiguous (for sampling)
        for lev in range(levels):
            if lev > 0:
                img = cv2.pyrDown(img, dst=bufs.get(("down", lev)))
                bufs[("down", lev)] = img
            gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, dst=bufs.get(("gx", lev)))
            gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, dst=bufs.get(("gy", lev)))
            bufs[("gx", lev)], bufs[("gy", lev)] = gx, gy
            stack = cv2.merge([img, gx, gy], dst=bufs.get(("stack", lev)))
            bufs[("stack", lev)] = stack
            self.levels.append(stack)
            self.grey.append(img)

    def shape(self, level: int) -> tuple[int, int]:
        return self.levels[level].shape[:2]
