"""Cast shadows against a static background: a pixel that is its background dimmed by one common factor,
its colour kept (Horprasert, Harwood & Davis 1999, brightness and chromaticity distortion; Cucchiara et
al. 2003). One test for the tracker's two users, each with the range of dimming its question needs: the
root box's feet row (`run/_shadow.py`: a shadow in full sun, 0.3-0.95) and the silhouette check's limbs
(`post/_shadow.py`: the soft shadow around the feet, 0.7-1, kept apart from dark clothing).
"""

from __future__ import annotations

import numpy as np

__all__ = ["dimmed_background"]


def dimmed_background(image: np.ndarray, background: np.ndarray, gain: tuple[float, float],
                      chroma_share: float, noise_floor: float = 0.0) -> np.ndarray:
    """Per pixel of ``image`` (..., c), whether it is ``background`` (..., c) times a factor ``k`` in
    ``gain`` (lo, hi; ``k`` by least squares over the channels) with the rest, the distance of the pixel
    from ``k`` times its background (Euclidean over the channels), within ``chroma_share`` of the
    background's brightness (its norm) or within ``noise_floor`` grey levels, where that is larger (the
    sensor's noise on dark ground)."""
    img = np.asarray(image, dtype=np.float32)
    bg = np.asarray(background, dtype=np.float32)
    bb = np.maximum(np.sum(bg * bg, axis=-1), np.float32(1.0))
    k = np.sum(img * bg, axis=-1) / bb
    distance = np.linalg.norm(img - k[..., None] * bg, axis=-1)
    kept = distance <= np.maximum(np.float32(chroma_share) * np.sqrt(bb), np.float32(noise_floor))
    return kept & (k >= gain[0]) & (k <= gain[1])
