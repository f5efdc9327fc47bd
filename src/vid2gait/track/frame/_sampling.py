"""Support maps and image sampling of the template points: eroded labels (a point is seen where its
pixel and the pixels around it hold its segment), bilinear samples, and the visibility lookups; each
loop twice, in NumPy and compiled (:mod:`vid2gait._jit`)."""

from __future__ import annotations

import numpy as np

from ..._jit import compiled

__all__ = ["eroded_labels", "lookup_visible", "sample_xy", "visible_xy"]


def eroded_labels(labels: np.ndarray, box: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """Labels kept only where the four 4-neighbours carry the same label (else -3; -3 on the frame).

    ``lookup_visible`` on this map equals :func:`vid2gait.track.frame._points.visible` with ``ring=1``.
    ``box = (x0, y0, x1, y1)``: every label outside ``[y0:y1, x0:x1]`` is background (-1); the map is
    then eroded on the box (and a one-pixel rim) only and is -3 elsewhere, which no lookup of a
    segment tells apart from the background.
    """
    import cv2

    lab = np.ascontiguousarray(labels, dtype=np.int16)
    H, W = lab.shape
    if box is None:
        x0, y0, x1, y1 = 0, 0, W, H
    else:
        x0, y0 = max(box[0] - 1, 0), max(box[1] - 1, 0)
        x1, y1 = min(box[2] + 1, W), min(box[3] + 1, H)
    kernel = compiled(_erode_jit)
    if kernel is not None:
        out = np.empty((H, W), dtype=np.int16)
        kernel(lab, x0, y0, x1, y1, out)
        return out
    if box is not None and (x0 > 0 or y0 > 0 or x1 < W or y1 < H):
        out = np.full((H, W), -3, dtype=np.int16)
        if x1 <= x0 or y1 <= y0:
            return out
        sub = lab[y0:y1, x0:x1]
        lo = cv2.erode(sub, _CROSS, borderType=cv2.BORDER_REPLICATE)
        hi = cv2.dilate(sub, _CROSS, borderType=cv2.BORDER_REPLICATE)
        o = out[y0:y1, x0:x1]
        np.copyto(o, sub, where=lo == hi)
    else:
        lo = cv2.erode(lab, _CROSS, borderType=cv2.BORDER_REPLICATE)
        hi = cv2.dilate(lab, _CROSS, borderType=cv2.BORDER_REPLICATE)
        out = lab.copy()
        out[lo != hi] = -3
    out[0, :] = out[-1, :] = -3  # a neighbour outside the image never matches
    out[:, 0] = out[:, -1] = -3
    return out


_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.uint8)


def _erode_jit(lab, x0, y0, x1, y1, out):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`eroded_labels` on the window ``[y0:y1, x0:x1]`` (its neighbours replicated at the window's
    edges, as OpenCV's erosion and dilation there), -3 elsewhere and on the frame; compiled by Numba."""
    H, W = lab.shape
    out[:] = -3
    if x1 <= x0 or y1 <= y0:
        return
    xs, xe = max(x0, 1), min(x1, W - 1)  # the frame's border stays -3
    for y in range(max(y0, 1), min(y1, H - 1)):
        row, up, dn, orow = lab[y], lab[max(y - 1, y0)], lab[min(y + 1, y1 - 1)], out[y]
        for x in (xs, xe - 1):  # the window's edge columns: the neighbour outside is the pixel itself
            if xs <= x < xe:
                v = row[x]
                if (up[x] == v and dn[x] == v and row[max(x - 1, x0)] == v
                        and row[min(x + 1, x1 - 1)] == v):
                    orow[x] = v
        for x in range(xs + 1, xe - 1):
            v = row[x]
            same = (up[x] == v) & (dn[x] == v) & (row[x - 1] == v) & (row[x + 1] == v)
            orow[x] = v if same else np.int16(-3)


def lookup_visible(eroded: np.ndarray, uv: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Whether each point (uv (n, 2), pixels) lands on its own segment in the eroded label map."""
    return visible_xy(eroded, uv[:, 0], uv[:, 1], segments)


def sample_xy(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples (C, n) (or (n,) for one channel) of a float32 image at ``(x, y)`` (n,) pixels,
    replicating the border (:func:`vid2gait.track.frame._points.sample` with separate coordinate maps)."""
    import cv2

    n = len(x)
    width = 4096  # remap maps must stay under SHRT_MAX columns
    if n <= width:
        mx = x.astype(np.float32).reshape(1, -1)
        my = y.astype(np.float32).reshape(1, -1)
    else:
        rows = -(-n // width)
        mx = np.zeros(rows * width, dtype=np.float32)  # type: ignore[assignment]
        my = np.zeros(rows * width, dtype=np.float32)  # type: ignore[assignment]
        mx[:n], my[:n] = x, y
        mx, my = mx.reshape(rows, width), my.reshape(rows, width)
    out = cv2.remap(image, mx, my, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if image.ndim == 3:
        return out.reshape(-1, image.shape[2])[:n].T
    return out.reshape(-1)[:n]


def visible_xy(eroded: np.ndarray, x: np.ndarray, y: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """:func:`lookup_visible` with the coordinates as two arrays (n,).

    The map's frame border is -3 (:func:`eroded_labels`), so a point outside the image (or at a
    non-finite position) is clamped onto the border and fails like a point on it: one gather, no
    separate inside test.
    """
    kernel = compiled(_visible_jit)
    if kernel is not None:
        return kernel(eroded, x, y, segments)
    H, W = eroded.shape
    xr = np.rint(x)
    yr = np.rint(y)
    np.fmax(xr, 0.0, out=xr)  # (ufuncs: np.clip has more call overhead; fmax/fmin also map NaN in)
    np.fmin(xr, W - 1, out=xr)
    np.fmax(yr, 0.0, out=yr)
    np.fmin(yr, H - 1, out=yr)
    yr *= W
    yr += xr
    return eroded.reshape(-1)[yr.astype(np.intp)] == segments


def _visible_jit(eroded, x, y, segments):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`visible_xy` point by point, compiled by Numba (NaN clamps to 0, as ``np.fmax``)."""
    H, W = eroded.shape
    out = np.empty(x.shape[0], dtype=np.bool_)
    for i in range(x.shape[0]):
        xr = np.rint(x[i])
        yr = np.rint(y[i])
        xr = 0.0 if not xr >= 0.0 else min(xr, W - 1.0)
        yr = 0.0 if not yr >= 0.0 else min(yr, H - 1.0)
        out[i] = eroded[int(yr), int(xr)] == segments[i]
    return out
