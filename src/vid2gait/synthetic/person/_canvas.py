"""Supersampled drawing of textured polygons with a label per pixel (one person layer).

Convention
----------
Coordinates are image pixels of the output frame (x right, y down); the canvas draws at
``SUPERSAMPLE`` times that resolution and :meth:`Canvas.resolve` averages back down, so edges are
anti-aliased. The colour buffer is premultiplied by coverage (zero where nothing is drawn), so a layer
composites as ``under * (1 - alpha) + colour``. A patch's affine maps patch (column, row) to image
pixels.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Canvas", "SUPERSAMPLE", "axis_affine", "capsule_outline", "ellipse_outline"]

#: Drawing resolution over the output's, per axis: 2 keeps edges smooth at a quarter of the cost of 4.
SUPERSAMPLE = 2


def axis_affine(
    a: np.ndarray,
    b: np.ndarray,
    patch_shape: tuple[int, ...],
    res: float,
    scale: float,
) -> np.ndarray:
    """2x3 affine from a patch's (column, row) to the image: columns run from ``a`` to ``b``, rows across.

    ``res`` is the patch's pixels per thigh length across the limb, ``scale`` the image's.
    """
    rows, cols = patch_shape[:2]
    axis = np.asarray(b, float) - np.asarray(a, float)
    norm = float(np.hypot(*axis))
    unit = axis / norm if norm > 1e-9 else np.array([0.0, 1.0])
    normal = np.array([-unit[1], unit[0]])
    along = axis / max(cols - 1, 1) if norm > 1e-9 else unit * scale / res
    across = normal * scale / res
    origin = np.asarray(a, float) - across * (rows - 1) / 2.0
    return np.array([[along[0], across[0], origin[0]], [along[1], across[1], origin[1]]])


def _normals(centre: np.ndarray) -> np.ndarray:
    d = np.gradient(centre, axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)


def capsule_outline(
    centre: np.ndarray,
    half_left: np.ndarray,
    half_right: np.ndarray,
    *,
    caps: int = 5,
    cap_depth: tuple[float, float] = (1.0, 1.0),
) -> np.ndarray:
    """Polygon around a centre line ``(k, 2)`` with per-sample half-widths on each side, rounded ends.

    ``cap_depth`` (start, end) flattens each end cap: 1 a half disc, smaller a flatter half ellipse.
    """
    n = _normals(centre)
    left = centre + n * half_left[:, None]
    right = centre - n * half_right[:, None]
    theta = np.linspace(0.0, np.pi, caps + 2)[1:-1]
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    d_end = centre[-1] - centre[-2]
    d_end = d_end / max(float(np.hypot(*d_end)), 1e-9)
    d_start = centre[1] - centre[0]
    d_start = d_start / max(float(np.hypot(*d_start)), 1e-9)
    r_end = 0.5 * (half_left[-1] + half_right[-1])
    r_start = 0.5 * (half_left[0] + half_right[0])
    cap_end = centre[-1] + r_end * (c * n[-1] + cap_depth[1] * s * d_end)
    cap_start = centre[0] - r_start * (c * n[0] + cap_depth[0] * s * d_start)
    return np.concatenate([left, cap_end, right[::-1], cap_start], axis=0)


def ellipse_outline(
    centre: np.ndarray, axis_dir: np.ndarray, r_along: float, r_across: float, n: int = 24
) -> np.ndarray:
    """Polygon of an ellipse with radius ``r_along`` along ``axis_dir`` and ``r_across`` across it."""
    u = np.asarray(axis_dir, float)
    u = u / max(float(np.hypot(*u)), 1e-9)
    v = np.array([-u[1], u[0]])
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return centre + r_along * np.cos(t)[:, None] * u + r_across * np.sin(t)[:, None] * v


class Canvas:
    """One person layer: premultiplied colour, coverage and labels, drawn supersampled."""

    def __init__(self, size: tuple[int, int]) -> None:
        import cv2

        self._cv2 = cv2
        w, h = size
        self.size = (w, h)
        s = SUPERSAMPLE
        self.colour = np.zeros((h * s, w * s, 3), np.float32)
        self.cover = np.zeros((h * s, w * s), np.uint8)
        self.labels = np.full((h * s, w * s), -1, np.int8)

    def clear(self) -> None:
        """Empty the layer."""
        self.colour.fill(0.0)
        self.cover.fill(0)
        self.labels.fill(-1)

    def fill(self, polygon: np.ndarray, patch: np.ndarray, affine: np.ndarray, label: int) -> None:
        """Paint ``polygon`` (image pixels) with ``patch`` mapped by ``affine``, over what is there."""
        cv2 = self._cv2
        s = SUPERSAMPLE
        hs, ws = self.cover.shape
        poly = np.asarray(polygon, float) * s
        if not np.isfinite(poly).all():
            return
        x0, y0 = max(int(np.floor(poly[:, 0].min())), 0), max(int(np.floor(poly[:, 1].min())), 0)
        x1, y1 = min(int(np.ceil(poly[:, 0].max())) + 1, ws), min(int(np.ceil(poly[:, 1].max())) + 1, hs)
        if x1 <= x0 or y1 <= y0:
            return
        m = np.asarray(affine, float) * s
        m[:, 2] -= (x0, y0)
        warped = cv2.warpAffine(
            patch,
            m,
            (x1 - x0, y1 - y0),
            flags=cv2.INTER_LINEAR | cv2.WARP_FILL_OUTLIERS,
            borderMode=cv2.BORDER_REFLECT,
        )
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        pts = np.round((poly - (x0, y0)) * 16).astype(np.int32)
        cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=4)
        sel = mask.astype(bool)
        self.colour[y0:y1, x0:x1][sel] = warped[sel]
        self.cover[y0:y1, x0:x1][sel] = 1
        self.labels[y0:y1, x0:x1][sel] = label

    def resolve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Output-resolution premultiplied colour (h, w, 3), coverage (h, w) in [0, 1], labels (h, w)."""
        cv2 = self._cv2
        w, h = self.size
        colour = cv2.resize(self.colour, (w, h), interpolation=cv2.INTER_AREA)
        alpha = cv2.resize(self.cover.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
        off = SUPERSAMPLE // 2
        return colour, alpha, self.labels[off::SUPERSAMPLE, off::SUPERSAMPLE].copy()
