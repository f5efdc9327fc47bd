"""Background model, foreground masks and the moving person's silhouette (for automatic initialisation).

Private helpers of :mod:`vid2gait.track._autoinit`. They assume validated input: ``frames`` is a
``(n_frames, height, width, n_channels)`` float32 array at the working resolution.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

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


def background(work: np.ndarray) -> np.ndarray:
    """Per-pixel temporal median of ``work`` (k, h, w, c): the scene without a person walking across."""
    k = work.shape[0]
    return np.partition(work, k // 2, axis=0)[k // 2]


def difference(frame: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Largest absolute channel difference ``|frame - bg|``, shape (h, w)."""
    return np.abs(frame - bg).max(axis=-1)


def noise_level(diffs: np.ndarray) -> float:
    """Robust spread of the background part of difference images (grey levels).

    Most pixels are background, so the median absolute difference is a noise estimate; for the maximum over
    channels of |N(0, σ²)| it is about 1.0 σ (3 channels) to 0.67 σ (1 channel).
    """
    return float(np.median(diffs)) * 1.4826


def threshold(diffs: np.ndarray) -> float:
    """The foreground threshold: well above the noise (5 σ), and at least 12 grey levels."""
    return max(12.0, 5.0 * noise_level(diffs))


def clean(mask: np.ndarray, *, radius: int = 1) -> np.ndarray:
    """Morphological opening then closing with a small disc (removes speckle, fills pinholes)."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    m = mask.astype(np.uint8)
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, k)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k)
    return m.astype(bool)


def blobs(mask: np.ndarray, *, min_area: int) -> list[Blob]:
    """Connected components of ``mask`` with at least ``min_area`` pixels, largest first.

    Components are merged when they touch after a 5-pixel dilation, so that a limb separated from the body
    by a thin gap (a thin arm, a shade close to the background) stays with its person.
    """
    grown = cv2.dilate(mask.astype(np.uint8), np.ones((5, 5), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
    out = []
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] < min_area:
            continue
        comp = (labels == i) & mask
        area = int(comp.sum())
        if area < min_area:
            continue
        ys, xs = np.nonzero(comp)
        out.append(
            Blob(
                mask=comp,
                area=area,
                centroid=np.array([xs.mean(), ys.mean()]),
                bbox=(int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1),
            )
        )
    out.sort(key=lambda b: -b.area)
    return out


def pick(found: list[Blob], *, near: np.ndarray | None, previous: np.ndarray | None = None) -> Blob | None:
    """The person among ``found``: nearest ``near`` (or the previous centroid), else the largest."""
    if not found:
        return None
    target = near if near is not None else previous
    if target is None:
        return found[0]
    big = [b for b in found if b.area >= 0.25 * found[0].area] or found

    def dist(b: Blob) -> float:
        x0, y0, x1, y1 = b.bbox
        dx = max(x0 - target[0], 0.0, target[0] - x1)
        dy = max(y0 - target[1], 0.0, target[1] - y1)
        return float(np.hypot(dx, dy) + 1e-3 * np.hypot(*(b.centroid - target)))

    return min(big, key=dist)
