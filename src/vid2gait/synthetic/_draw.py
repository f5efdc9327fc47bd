"""Rasterising the stick figure: textured capsules in depth order over a background.

Convention
----------
Frames are float32 BGR while drawing, (height, width, 3), values 0..255. A capsule is the set of pixels
within ``radius`` pixels of the segment ``p0 p1`` (the scaled orthographic image of a cylinder with
rounded ends). Its texture lives in the segment's own coordinates (along the axis, in units of body
length, stretched with foreshortening like points on the 3-D axis; across the axis, in units), so it
moves rigidly with the limb.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["make_patch", "make_background", "draw_capsule", "BACKGROUNDS", "TEXTURES"]

BACKGROUNDS: tuple[str, ...] = ("plain", "texture", "clutter")
TEXTURES: tuple[str, ...] = ("plain", "textured")

_BACKGROUND_GREY = 150.0
_EDGE_DARKENING = 0.3  # shade at the rim is (1 - this) of the centre's
_TEXTURE_CONTRAST = 0.3  # std of the multiplicative texture pattern
_TEXTURE_CELL = 0.12  # feature size of the limb texture, in thigh lengths


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cell_px: float) -> np.ndarray:
    """Zero-mean, unit-std smooth random field of ``shape`` (rows, cols) with features ~``cell_px``."""
    import cv2

    h, w = shape
    gh = max(2, int(math.ceil(h / cell_px)) + 2)
    gw = max(2, int(math.ceil(w / cell_px)) + 2)
    grid = rng.standard_normal((gh, gw)).astype(np.float32)
    dsize = (int(round(gw * cell_px)), int(round(gh * cell_px)))
    big = cv2.resize(grid, dsize, interpolation=cv2.INTER_CUBIC)
    out = big[:h, :w]
    if out.shape != (h, w):  # very small cells round down; pad by reflection
        out = np.pad(out, ((0, h - out.shape[0]), (0, w - out.shape[1])), mode="reflect")
    out = out - out.mean()
    return out / max(float(out.std()), 1e-6)


def make_patch(
    rng: np.random.Generator,
    *,
    length: float,
    radius: float,
    res: float,
    colour: tuple[float, float, float],
    textured: bool,
) -> np.ndarray:
    """Texture patch of one segment in its own coordinates, float32 (rows, cols, 3).

    Column ``(t + radius) * res + 1`` holds the colour at ``t`` units along the axis (``-radius`` to
    ``length + radius``), row ``(s + radius) * res + 1`` at ``s`` units across it.
    """
    cols = int(math.ceil((length + 2 * radius) * res)) + 3
    rows = int(math.ceil(2 * radius * res)) + 3
    base = np.asarray(colour, dtype=np.float32)
    patch: np.ndarray = np.broadcast_to(base, (rows, cols, 3)).astype(np.float32)
    if textured:
        cell = max(_TEXTURE_CELL * res, 2.0)
        pattern = _smooth_noise(rng, (rows, cols), cell)
        # a second, coarser layer in a different hue so the texture has colour as well as brightness
        tint = _smooth_noise(rng, (rows, cols), 2.5 * cell)
        gain = np.clip(1.0 + _TEXTURE_CONTRAST * pattern, 0.35, 1.8)
        patch = patch * gain[:, :, None]
        patch[:, :, 1] *= np.clip(1.0 + 0.15 * tint, 0.6, 1.4)
    return np.clip(patch, 0, 255).astype(np.float32)


def make_background(
    kind: str, size: tuple[int, int], rng: np.random.Generator
) -> np.ndarray:
    """Static background, float32 (height, width, 3): plain grey, smooth texture, or clutter."""
    import cv2

    w, h = size
    if kind == "plain":
        return np.full((h, w, 3), _BACKGROUND_GREY, dtype=np.float32)
    if kind == "texture":
        cell = max(h / 30.0, 2.0)
        grey = _smooth_noise(rng, (h, w), cell)
        fine = _smooth_noise(rng, (h, w), cell / 3)
        img = _BACKGROUND_GREY + 25.0 * grey + 10.0 * fine
        out = np.repeat(img[:, :, None], 3, axis=2)
        out += rng.uniform(-8, 8, size=3).astype(np.float32)
        return np.clip(out, 0, 255).astype(np.float32)
    if kind == "clutter":
        img = np.full((h, w, 3), _BACKGROUND_GREY, dtype=np.uint8)
        n_shapes = int(round(25 * (w * h) / (320 * 240))) + 8
        scale = min(w, h)
        for _ in range(n_shapes):
            colour = tuple(int(c) for c in rng.integers(30, 230, size=3))
            kind_i = int(rng.integers(0, 3))
            cx, cy = int(rng.integers(0, w)), int(rng.integers(0, h))
            if kind_i == 0:
                dx, dy = (int(v) for v in rng.integers(scale // 30 + 1, scale // 5 + 2, size=2))
                cv2.rectangle(img, (cx - dx, cy - dy), (cx + dx, cy + dy), colour, -1)
            elif kind_i == 1:
                ax = tuple(int(v) for v in rng.integers(scale // 40 + 1, scale // 6 + 2, size=2))
                cv2.ellipse(img, (cx, cy), ax, float(rng.uniform(0, 180)), 0, 360, colour, -1, cv2.LINE_AA)
            else:
                ex, ey = int(rng.integers(0, w)), int(rng.integers(0, h))
                thick = int(rng.integers(1, max(2, scale // 60) + 1))
                cv2.line(img, (cx, cy), (ex, ey), colour, thick, cv2.LINE_AA)
        return img.astype(np.float32)
    raise ValueError(f"background must be one of {BACKGROUNDS}; got {kind!r}")


def _capsule_box(p0, p1, r: float, w: int, h: int) -> tuple[int, int, int, int] | None:
    """The pixel box ``(x0, x1, y0, y1)`` holding the capsule within a ``w`` × ``h`` frame; None if empty."""
    x0 = max(int(math.floor(min(p0[0], p1[0]) - r - 1)), 0)
    x1 = min(int(math.ceil(max(p0[0], p1[0]) + r + 2)), w)
    y0 = max(int(math.floor(min(p0[1], p1[1]) - r - 1)), 0)
    y1 = min(int(math.ceil(max(p0[1], p1[1]) + r + 2)), h)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, x1, y0, y1


def _to_segment(p0, p1, box) -> tuple[np.ndarray | np.float32, np.ndarray]:
    """At each pixel of ``box``: the fraction ``t`` along ``p0``-``p1`` of its nearest axis point, and the
    squared distance (pixels²) to that point (float32; a disc when ``p0 == p1``)."""
    x0, x1, y0, y1 = box
    xs = np.arange(x0, x1, dtype=np.float32)[None, :] - np.float32(p0[0])
    ys = np.arange(y0, y1, dtype=np.float32)[:, None] - np.float32(p0[1])
    seg = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
    seg_len2 = float(seg @ seg)
    t: np.ndarray | np.float32
    dx: np.ndarray
    dy: np.ndarray
    if seg_len2 > 1e-12:
        t = np.clip((xs * np.float32(seg[0] / seg_len2) + ys * np.float32(seg[1] / seg_len2)), 0.0, 1.0)
        dx = xs - t * np.float32(seg[0])
        dy = ys - t * np.float32(seg[1])
    else:
        t = np.float32(0.0)
        dx = np.broadcast_to(xs, (y1 - y0, x1 - x0))
        dy = ys
    return t, dx * dx + dy * dy


def _warped_texture(patch, box, p0, *, axis, along_scale, scale, patch_radius, res) -> np.ndarray:
    """``patch`` resampled onto ``box``: along ``axis`` at ``along_scale``, across it at ``scale``."""
    import cv2

    x0, x1, y0, y1 = box
    ax, ay = float(axis[0]), float(axis[1])
    nx, ny = -ay, ax
    bx, by = x0 - float(p0[0]), y0 - float(p0[1])
    k = along_scale * res
    m = res / scale
    warp = np.array(
        [
            [k * ax, k * ay, k * (bx * ax + by * ay) + patch_radius * res + 1.0],
            [m * nx, m * ny, m * (bx * nx + by * ny) + patch_radius * res + 1.0],
        ],
        dtype=np.float64,
    )
    return cv2.warpAffine(
        patch,
        warp,
        (x1 - x0, y1 - y0),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REFLECT,
    )


def draw_capsule(
    frame: np.ndarray,
    zbuf: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    radius: float,
    patch: np.ndarray,
    *,
    depth: tuple[float, float],
    axis: np.ndarray,
    along_scale: float,
    scale: float,
    patch_radius: float,
    res: float,
    labels: np.ndarray | None = None,
    label: int = -1,
) -> None:
    """Draw one textured capsule into ``frame`` where it is nearer than ``zbuf`` (both modified in place).

    Parameters
    ----------
    frame : ndarray of float32, shape (height, width, 3)
    zbuf : ndarray of float32, shape (height, width)
        Camera-frame Z (units) of the nearest surface drawn so far; +inf where none.
    p0, p1 : ndarray of shape (2,)
        Image positions (pixels) of the segment's ends; equal for a disc (the head).
    radius : float
        Capsule radius, pixels.
    patch : ndarray of float32, shape (rows, cols, 3)
        The segment's texture (:func:`make_patch`).
    depth : (float, float)
        Camera Z of the two ends (units); the visible surface is the capsule's camera-side one.
    axis : ndarray of shape (2,)
        Unit image direction of the texture's along-axis coordinate.
    along_scale : float
        Units of body length per pixel along ``axis`` (larger when the segment is foreshortened).
    scale : float
        Pixels per unit of body length (for the across-axis coordinate).
    patch_radius : float
        The radius (units) the patch was made with (the capsule's radius in units).
    res : float
        Patch resolution, patch pixels per unit.
    labels : ndarray of int16, shape (height, width), optional
        Where given, set to ``label`` at the pixels (centres within the radius) this capsule wins.
    label : int
        The segment's index for ``labels``.
    """
    h, w = frame.shape[:2]
    r = float(radius)
    box = _capsule_box(p0, p1, r, w, h)
    if box is None:
        return
    x0, x1, y0, y1 = box
    t, d2 = _to_segment(p0, p1, box)
    dist = np.sqrt(d2)
    alpha = np.clip(np.float32(r + 0.5) - dist, 0.0, 1.0)
    if not alpha.any():
        return
    # camera-side surface of the capsule: axis depth minus the bulge of the round cross-section
    r_units = np.float32(patch_radius)
    z = np.float32(depth[0]) + t * np.float32(depth[1] - depth[0])
    z = z - np.sqrt(np.maximum(r_units * r_units - d2 / np.float32(scale * scale), 0.0))
    zregion = zbuf[y0:y1, x0:x1]
    visible = z < zregion
    alpha *= visible
    if not alpha.any():
        return
    shade = 1.0 - np.float32(_EDGE_DARKENING) * np.minimum(dist / np.float32(max(r, 0.5)), 1.0) ** 4
    tex = _warped_texture(patch, box, p0, axis=axis, along_scale=along_scale, scale=scale,
                          patch_radius=patch_radius, res=res)
    region = frame[y0:y1, x0:x1]
    a = alpha[:, :, None]
    region += a * (tex * shade[:, :, None] - region)
    inside = visible & (d2 <= np.float32(r * r))
    zregion[inside] = z[inside]
    if labels is not None:
        labels[y0:y1, x0:x1][inside] = label
