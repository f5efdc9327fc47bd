"""Foreground masks of a clip at the tracker's working resolution, against a background model (the
calibration of the initial pose, the body's thickness and the silhouette check use them)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from . import _background as sil_mod

__all__ = ["Silhouettes", "working_colour", "silhouettes_once"]

_N_BACKGROUND = 25  # frames of the background model (as the automatic initialisation)
_NOISY_THRESHOLD = 20.0  # above this foreground threshold the frames are blurred first (as init._auto)
_MIN_BLOB_AREA = 20  # px: smaller foreground blobs are not a person


def working_colour(frames: np.ndarray, idx: np.ndarray, size: tuple[int, int], gain: float) -> np.ndarray:
    """Frames ``idx`` as float32 ``(k, h, w, c)`` times ``gain`` at the working ``size`` (width, height)."""
    out = []
    for i in idx:
        f = np.asarray(frames[i])
        if f.ndim == 3 and f.shape[2] == 1:
            f = f[:, :, 0]
        f = (f[:, :, :3] if f.ndim == 3 else f).astype(np.float32)
        if (f.shape[1], f.shape[0]) != size:
            f = cv2.resize(f, size, interpolation=cv2.INTER_AREA)
        out.append(f if f.ndim == 3 else f[:, :, None])
    arr = np.stack(out)
    return arr * np.float32(gain) if gain != 1.0 else arr


class Silhouettes:
    """Foreground masks of a clip at the tracker's working resolution, against a background model.

    The background is the per-pixel mode of 25 frames spread over the clip and the threshold the
    noise-adaptive one of the automatic initialisation (:mod:`._background`); noisy clips are blurred
    first. Masks are computed on demand and kept.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The clip (input pixels).
    working_size : (width, height)
        The tracker's working frame size.
    """

    def __init__(self, frames: np.ndarray, working_size: tuple[int, int]) -> None:
        self.frames = frames
        self.size = (int(working_size[0]), int(working_size[1]))
        n = len(frames)
        idx = np.unique(np.linspace(0, n - 1, min(n, _N_BACKGROUND)).round().astype(int))
        unit = np.asarray(frames[:1]).dtype.kind == "f" and float(np.nanmax(np.asarray(frames)[idx])) <= 1.0
        self.gain = 255.0 if unit else 1.0  # float images in [0, 1] are scaled to 0-255
        work = working_colour(frames, idx, self.size, self.gain)
        bg = sil_mod.background(work)
        thr = sil_mod.threshold(np.stack([sil_mod.difference(f, bg) for f in work])[:, ::4, ::4],
                                work.shape[-1])
        self.noisy = thr > _NOISY_THRESHOLD
        if self.noisy:
            work = sil_mod.denoise(work)
            bg = sil_mod.background(work)
            thr = sil_mod.threshold(np.stack([sil_mod.difference(f, bg) for f in work])[:, ::4, ::4],
                                    work.shape[-1])
        self.background = bg
        self.threshold = float(thr)
        self._masks: dict[int, np.ndarray] = {}
        self._last_image: tuple[int, np.ndarray] | None = None

    def mask(self, k: int) -> np.ndarray:
        """Cleaned foreground mask (h, w) of frame ``k`` (:meth:`foreground`, kept)."""
        if k not in self._masks:
            self._masks[k] = self.foreground(k)
        return self._masks[k]

    def image(self, k: int) -> np.ndarray:
        """Frame ``k`` as the background model sees it (h, w, c): at the working size, scaled as its
        samples, denoised where the clip is noisy. The last frame's is kept (the root box's shadow and
        trunk rules read the same frame in turn; read once, as the masks' worker thread may replace it)."""
        last = self._last_image
        if last is not None and last[0] == k:
            return last[1]
        img = working_colour(self.frames, np.array([k]), self.size, self.gain)
        if self.noisy:
            img = sil_mod.denoise(img)
        self._last_image = (k, img[0])
        return img[0]

    def foreground(self, k: int) -> np.ndarray:
        """:meth:`mask` of frame ``k``, computed anew and not kept (for a pass over every frame)."""
        return sil_mod.clean(sil_mod.difference(self.image(k), self.background) > self.threshold)

    def person(self, k: int, near: np.ndarray) -> sil_mod.Blob | None:
        """The foreground blob of frame ``k`` nearest ``near`` (x, y: the pelvis), or None."""
        found = sil_mod.blobs(self.mask(k), min_area=_MIN_BLOB_AREA)
        return sil_mod.pick(found, near=np.asarray(near, float))


def silhouettes_once(frames: Any, size: tuple[int, int]) -> Callable[[], Silhouettes]:
    """The clip's foreground masks at the working ``size``, built on first use (calibration, thickness,
    check) and then kept: most runs need them once or never."""
    built: list[Silhouettes] = []

    def silhouettes() -> Silhouettes:
        if not built:
            built.append(Silhouettes(frames, size))
        return built[0]

    return silhouettes
