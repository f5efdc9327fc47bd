"""Foreground that is only the background dimmed: a shadow (or a faint change of light), not the person.

A background model's foreground takes in the soft shadow that people cast on the ground around their
feet; the silhouette check then finds a leg posed into that shadow "on the foreground". A cast shadow
keeps the background's colour and dims it by a factor (Horprasert, Harwood & Davis 1999: brightness and
chromaticity distortion; Cucchiara et al. 2003): here a foreground pixel whose colour is the background's
times ``alpha`` with ``alpha`` in [:data:`SHADOW_DIMMING_MIN`, 1] and whose colour departs from that by
at most :data:`SHADOW_CHROMA_MAX` of the background's brightness is a shadow. Measured on vtest.avi
(440-620, working size, 5 hand-marked frames): the walker's jeans alpha 0.07-0.64 (10-90 %), the
foreground around her feet that is not her 0.77-0.98.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["SHADOW_CHROMA_MAX", "SHADOW_DIMMING_MIN", "frame_shadows", "shadow_mask", "solid_foreground"]

#: a shadow dims the background at most to this share of its brightness: soft daylight shadows dim by
#: 5-30 % (vtest's 0.77-0.98); a dark garment on pale ground is far darker (vtest's jeans: at most 0.64)
SHADOW_DIMMING_MIN = 0.7
#: a shadow keeps the background's colour: the pixel departs from the dimmed background colour by at most
#: this share of the background's brightness (vtest's shadows: 90 % within 0.03-0.10)
SHADOW_CHROMA_MAX = 0.1


def shadow_mask(colour: np.ndarray, background: np.ndarray, foreground: np.ndarray) -> np.ndarray:
    """The pixels of ``foreground`` (h, w bool) whose ``colour`` (h, w, c) is the ``background``
    (h, w, c) dimmed, by the rule above (grey frames: by brightness alone)."""
    out = np.zeros(foreground.shape, dtype=bool)
    ys, xs = np.nonzero(foreground)
    if not len(ys):
        return out
    i = np.asarray(colour)[ys, xs].reshape(len(ys), -1).astype(np.float32)
    b = np.asarray(background)[ys, xs].reshape(len(ys), -1).astype(np.float32)
    bb = np.maximum(np.einsum("kc,kc->k", b, b), 1.0)
    alpha = np.einsum("kc,kc->k", i, b) / bb
    chroma = np.linalg.norm(i - alpha[:, None] * b, axis=1) / np.sqrt(bb)
    out[ys, xs] = (alpha >= SHADOW_DIMMING_MIN) & (alpha <= 1.0) & (chroma <= SHADOW_CHROMA_MAX)
    return out


def frame_shadows(frame: np.ndarray, background: np.ndarray, foreground: np.ndarray, gain: float,
                  window: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """:func:`shadow_mask` of one input ``frame`` (H, W[, c]) against a ``background`` model at the working
    size of ``foreground``: the frame resized as it is (area averaging; in its own type, which is several
    times cheaper than in float and within half a grey level of it), only the foreground's pixels taken
    to float and times ``gain`` (the background model's scale for float frames in [0, 1]). ``window``
    (x0, y0, x1, y1, working px): only there (elsewhere no shadow)."""
    f = np.asarray(frame)
    if f.ndim == 3 and f.shape[2] == 1:
        f = f[:, :, 0]
    f = f[:, :, :3] if f.ndim == 3 else f
    h, w = foreground.shape
    if f.shape[:2] != (h, w):
        f = cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA)
    colour = f.astype(np.float32) * np.float32(gain) if gain != 1.0 else f
    colour = colour if colour.ndim == 3 else colour[:, :, None]
    x0, y0, x1, y1 = window if window is not None else (0, 0, w, h)
    x0, y0 = max(x0, 0), max(y0, 0)
    out = np.zeros((h, w), dtype=bool)
    out[y0:y1, x0:x1] = shadow_mask(colour[y0:y1, x0:x1], np.asarray(background)[y0:y1, x0:x1],
                                    foreground[y0:y1, x0:x1])
    return out


def solid_foreground(silhouettes: Silhouettes, k: int, whole: np.ndarray,
                     centre: np.ndarray | tuple[float, float], half: int) -> np.ndarray:
    """Frame ``k``'s foreground ``whole`` less its cast shadows (:func:`frame_shadows`) within ``half`` px
    of ``centre`` (x, y, working px): only around the figure, where its limbs can lie."""
    cx, cy = int(centre[0]), int(centre[1])
    window = (cx - half, cy - half, cx + half + 1, cy + half + 1)
    sil = silhouettes
    return whole & ~frame_shadows(sil.frames[k], sil.background, whole, sil.gain, window)
