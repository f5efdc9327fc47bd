"""Background model, foreground masks and the moving person's silhouette (for automatic initialisation).

Private helpers of :mod:`vid2gait.track.init._auto`. They assume validated input: ``frames`` is a
``(n_frames, height, width, n_channels)`` float32 array at the working resolution.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from ..._jit import compiled

logger = logging.getLogger(__name__)

#: Longest side of the working resolution (pixels); larger clips are shrunk to it.
WORK_SIDE = 400


@dataclass(frozen=True)
class Blob:
    """One connected foreground component of a frame.

    Attributes
    ----------
    mask : ndarray of bool, shape (height, width)
        The component's pixels.
    area : int
        Pixel count.
    centroid : ndarray of shape (2,)
        Mean (x, y), pixels.
    bbox : (x0, y0, x1, y1)
        Inclusive-exclusive bounding box, pixels.
    """

    mask: np.ndarray
    area: int
    centroid: np.ndarray
    bbox: tuple[int, int, int, int]

    @property
    def height(self) -> int:
        return self.bbox[3] - self.bbox[1]


def working_frames(frames: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, float]:
    """The frames ``indices`` as float32 ``(k, h, w, c)`` at the working resolution.

    Returns the frames and the factor ``f`` with ``input_px = work_px * f``.
    """
    sub = frames[indices]
    if sub.ndim == 3:
        sub = sub[..., None]
    h, w = sub.shape[1:3]
    factor = max(1.0, max(h, w) / WORK_SIDE)
    if factor > 1.0:
        size = (int(round(w / factor)), int(round(h / factor)))
        sub = np.stack([cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in sub])
        if sub.ndim == 3:
            sub = sub[..., None]
        factor = w / size[0]
    return sub.astype(np.float32), factor


def denoise(work: np.ndarray) -> np.ndarray:
    """Gaussian blur (σ = 1 px) of each frame: cuts sensor noise ~3.5x, widens edges by ~1 px."""
    out = np.empty_like(work)
    for i in range(len(work)):
        out[i] = cv2.GaussianBlur(work[i], (0, 0), 1.0).reshape(work[i].shape)
    return out


def background(work: np.ndarray, *, bin_width: float = 16.0) -> np.ndarray:
    """The scene without the moving person: per pixel, the most frequent colour over ``work``.

    Parameters
    ----------
    work : ndarray of shape (k, h, w, c), float32
        Frames spread over the clip.
    bin_width : float
        Brightness bin (grey levels) of the per-pixel histogram.

    Returns
    -------
    ndarray of shape (h, w, c)
        The mean of the samples within one bin of the mode of each channel's histogram (smoothed over
        three bins); the temporal median where no sample is near all the modes.

    Notes
    -----
    A person passing a pixel shows varied limb colours there, the background one colour, so the mode is
    the background even when the person covers the pixel in more than half of the frames (a short clip,
    a slow walk), where a temporal median would keep a ghost of the person.
    """
    n_bins = int(np.ceil(256.0 / bin_width))
    kernel = compiled(_background_jit)
    if kernel is not None and work.dtype == np.float32:  # the same operations per pixel, compiled
        out = np.empty(work.shape[1:], np.float32)
        empty = np.empty(work.shape[1:3], np.bool_)
        kernel(np.ascontiguousarray(work), np.float32(bin_width), n_bins, out, empty)
    else:
        out, empty = _background_numpy(work, bin_width, n_bins)
    if empty.any():
        k = work.shape[0]
        out[empty] = np.partition(work[:, empty], k // 2, axis=0)[k // 2]
    return out


def _background_numpy(work: np.ndarray, bin_width: float, n_bins: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`background`'s mode-selected mean and the pixels with no sample near every mode (NumPy)."""
    sel = np.ones(work.shape[:3], bool)
    for c in range(work.shape[-1]):
        b = np.clip((work[..., c] / bin_width).astype(np.int16), 0, n_bins - 1)
        counts = np.stack([(b == i).sum(axis=0, dtype=np.int16) for i in range(n_bins)])
        smooth = counts.copy()
        smooth[1:] += counts[:-1]
        smooth[:-1] += counts[1:]
        mode = np.argmax(smooth, axis=0).astype(np.int16)
        sel &= np.abs(b - mode[None]) <= 1
    w = sel.astype(np.float32)[..., None]
    n = w.sum(axis=0)
    out = (work * w).sum(axis=0) / np.maximum(n, 1.0)
    return out, n[..., 0] == 0


def _background_jit(work, bin_width, n_bins, out, empty):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`_background_numpy` one row at a time into ``out`` (h, w, c) and ``empty`` (h, w): the
    float32 bins, the smoothed histogram's first maximum, the float32 sum in frame order (each frame's
    row read in memory order)."""
    k, h, w, n_c = work.shape
    bins = np.empty((k, w, n_c), np.int64)
    counts = np.empty((w, n_c, n_bins), np.int64)
    mode = np.empty((w, n_c), np.int64)
    acc = np.empty((w, n_c), np.float32)
    n = np.empty(w, np.int64)
    for y in range(h):
        counts[:] = 0
        for i in range(k):
            for x in range(w):
                for c in range(n_c):
                    b = min(max(int(work[i, y, x, c] / bin_width), 0), n_bins - 1)
                    bins[i, x, c] = b
                    counts[x, c, b] += 1
        for x in range(w):
            for c in range(n_c):
                m, best = 0, -1
                for j in range(n_bins):
                    smooth = counts[x, c, j]
                    smooth += counts[x, c, j - 1] if j > 0 else 0
                    smooth += counts[x, c, j + 1] if j < n_bins - 1 else 0
                    if smooth > best:
                        m, best = j, smooth
                mode[x, c] = m
        acc[:] = 0.0
        n[:] = 0
        for i in range(k):
            for x in range(w):
                ok = True
                for c in range(n_c):
                    if abs(bins[i, x, c] - mode[x, c]) > 1:
                        ok = False
                if ok:
                    n[x] += 1
                    for c in range(n_c):
                        acc[x, c] += work[i, y, x, c]
        for x in range(w):
            for c in range(n_c):
                out[y, x, c] = acc[x, c] / np.float32(max(n[x], 1))
            empty[y, x] = n[x] == 0


def difference(frame: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Largest absolute channel difference ``|frame - bg|``, shape (h, w)."""
    d = np.abs(frame - bg)
    if d.shape[-1] != 3:
        return d.max(axis=-1)
    # (the same values as d.max(axis=-1), without its slow strided reduction over 3 channels)
    return np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2])


def noise_level(diffs: np.ndarray, n_channels: int) -> float:
    """Robust noise standard deviation of difference images (grey levels).

    Most pixels are background, so the median of ``max_c |frame - bg|`` measures the noise: for Gaussian
    noise of standard deviation σ per channel it is 0.674 σ (one channel) or 1.26 σ (the maximum of
    three).
    """
    return float(np.median(diffs)) / (1.26 if n_channels >= 3 else 0.674)


def threshold(diffs: np.ndarray, n_channels: int) -> float:
    """The foreground threshold: 5 noise deviations, and at least 12 grey levels."""
    return max(12.0, 5.0 * noise_level(diffs, n_channels))


def clean(mask: np.ndarray, *, radius: int = 1) -> np.ndarray:
    """Morphological opening then closing with a small disc (removes speckle, fills pinholes)."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    opened = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, k)
    return np.asarray(cv2.morphologyEx(opened, cv2.MORPH_CLOSE, k), dtype=bool)


def blobs(mask: np.ndarray, *, min_area: int) -> list[Blob]:
    """Connected components of ``mask`` with at least ``min_area`` pixels, largest first.

    Components are merged when they touch after a 5-pixel dilation, so that a limb separated from the body
    by a thin gap (a thin arm, a shade close to the background) stays with its person.
    """
    grown = cv2.dilate(mask.astype(np.uint8), np.ones((5, 5), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
    kernel = compiled(_blob_stats_jit)
    if kernel is not None and mask.dtype == np.bool_:
        out = _blobs_compiled(kernel, mask, n, labels, stats, min_area)
    else:
        out = []
        for i in range(1, n):
            if stats[i, cv2.CC_STAT_AREA] < min_area:
                continue
            comp = (labels == i) & mask
            area = int(comp.sum())
            if area < min_area:
                continue
            ys, xs = np.nonzero(comp)
            out.append(Blob(mask=comp, area=area, centroid=np.array([xs.mean(), ys.mean()]),
                            bbox=(int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)))
    out.sort(key=lambda b: -b.area)
    return out


def _blobs_compiled(kernel, mask: np.ndarray, n: int, labels: np.ndarray, stats: np.ndarray,
                    min_area: int) -> list[Blob]:
    """:func:`blobs`' components from one compiled pass over the pixels (each component's pixel count,
    coordinate sums and box), its mask drawn in its box only: the same blobs, without a full-frame
    comparison per component. The centroid is the exact integer sum over the count, as NumPy's mean of
    the coordinates (exact in float64 below 2**53)."""
    sums = np.zeros((n, 7), np.int64)  # count, sum x, sum y, x0, y0, x1, y1
    sums[:, 3:5] = np.iinfo(np.int64).max
    kernel(labels, np.ascontiguousarray(mask), sums)
    out = []
    for i in range(1, n):
        area, sx, sy, x0, y0, x1, y1 = (int(v) for v in sums[i])
        if stats[i, cv2.CC_STAT_AREA] < min_area or area < max(min_area, 1):
            continue
        comp = np.zeros(mask.shape, np.bool_)
        comp[y0:y1, x0:x1] = (labels[y0:y1, x0:x1] == i) & mask[y0:y1, x0:x1]
        out.append(Blob(mask=comp, area=area, centroid=np.array([sx / area, sy / area]),
                        bbox=(x0, y0, x1, y1)))
    return out


def _blob_stats_jit(labels, mask, sums):  # pragma: no cover - compiled (vid2gait._jit)
    """Per label of ``labels`` over the pixels of ``mask``: count, x and y sums, box (x0, y0, x1, y1;
    inclusive-exclusive) into ``sums`` (n_labels, 7)."""
    h, w = labels.shape
    for y in range(h):
        for x in range(w):
            i = labels[y, x]
            if i == 0 or not mask[y, x]:
                continue
            sums[i, 0] += 1
            sums[i, 1] += x
            sums[i, 2] += y
            sums[i, 3] = min(sums[i, 3], x)
            sums[i, 4] = min(sums[i, 4], y)
            sums[i, 5] = max(sums[i, 5], x + 1)
            sums[i, 6] = max(sums[i, 6], y + 1)


def pick(found: list[Blob], *, near: np.ndarray | None, previous: Blob | None = None) -> Blob | None:
    """The person among ``found``.

    Nearest ``near`` if given; else the one nearest the ``previous`` blob among those of at least half
    its area (so a fragment is not taken for the person); else the largest.
    """
    if not found:
        return None
    if near is not None:
        target, pool = near, found
    elif previous is not None:
        target = previous.centroid
        pool = [b for b in found if b.area >= 0.5 * previous.area] or found
    else:
        return found[0]

    def dist(b: Blob) -> float:
        x0, y0, x1, y1 = b.bbox
        dx = max(x0 - target[0], 0.0, target[0] - x1)
        dy = max(y0 - target[1], 0.0, target[1] - y1)
        return float(np.hypot(dx, dy) + 1e-3 * np.hypot(*(b.centroid - target)))

    return min(pool, key=dist)


def motion_region(found: list[Blob], shape: tuple[int, int], *, grow: float = 0.3) -> np.ndarray:
    """Boolean mask (h, w) of the union of the blobs' boxes, grown by ``grow`` × their height."""
    x0 = min(b.bbox[0] for b in found)
    y0 = min(b.bbox[1] for b in found)
    x1 = max(b.bbox[2] for b in found)
    y1 = max(b.bbox[3] for b in found)
    g = int(round(grow * (y1 - y0)))
    out = np.zeros(shape, bool)
    out[max(0, y0 - g):min(shape[0], y1 + g), max(0, x0 - g):min(shape[1], x1 + g)] = True
    return out


def clean_background(bg: np.ndarray, region: np.ndarray, thr: float) -> tuple[np.ndarray, np.ndarray]:
    """Background and per-pixel threshold for a person walking in place.

    The temporal background keeps the person's static parts (trunk, head) inside ``region``; there it is
    replaced by an inpainting from the surroundings (OpenCV Telea). The inpainting is smooth, so the
    threshold inside the region is raised to three robust spreads of the background's fine texture
    around it (and kept at ``thr`` elsewhere).
    """
    img = np.clip(bg, 0, 255).astype(np.uint8)
    mask = region.astype(np.uint8)
    painted = cv2.inpaint(img, mask, 5, cv2.INPAINT_TELEA).astype(np.float32).reshape(bg.shape)
    ring = cv2.dilate(mask, np.ones((15, 15), np.uint8)).astype(bool) & ~region
    smooth = cv2.GaussianBlur(bg, (0, 0), 3.0).reshape(bg.shape)
    detail = np.abs(bg - smooth).max(axis=-1)[ring]
    spread = 1.4826 * float(np.median(detail)) if detail.size else 0.0
    thr_map = np.full(region.shape, thr, np.float32)
    thr_map[region] = max(thr, 3.0 * spread)
    out = bg.copy()
    out[region] = painted[region]
    return out, thr_map
