"""The background model: the per-pixel median of a few frames sampled around the current one.

A walker covers a pixel for a fraction of a second, so the median of samples spread over a few
seconds is the background, and a person present from the first frame leaves no ghost (unlike a
running model such as MOG2, which learns its first frame as background and takes seconds to forget
it, and absorbs a stance foot within a few frames at the start). Samples are taken from before and
after the frame examined: the finder examines each frame ``lag`` frames after it arrives.
"""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

__all__ = ["MedianBackground"]


def _median(samples: list[np.ndarray]) -> np.ndarray:
    """Per-pixel median of an odd number of equal-shape uint8 images, by an odd-even transposition
    sorting network of ``cv2.min``/``cv2.max`` (40x faster than ``np.median`` on a 9-frame stack)."""
    a = list(samples)
    n = len(a)
    for r in range(n):
        for i in range(r % 2, n - 1, 2):
            a[i], a[i + 1] = cv2.min(a[i], a[i + 1]), cv2.max(a[i], a[i + 1])
    return a[n // 2] if n % 2 else cv2.addWeighted(a[n // 2 - 1], 0.5, a[n // 2], 0.5, 0.0)


class MedianBackground:
    """Median of the last ``n_samples`` frames (work size, colour or grey) added with :meth:`sample`.

    Parameters
    ----------
    n_samples : int
        Frames kept (odd keeps the median a sample).
    threshold : float
        Grey-level difference from the median above which a pixel is foreground.
    despeckle : int
        Median filter size (odd) that removes speckle from the mask; unlike an opening by an even
        kernel it does not shift the mask (a 2x2 opening moves it one work pixel right and down).
    close_size : (width, height)
        Morphological closing (joins a person's parts) of the mask; odd sizes keep it centred.
    """

    def __init__(self, n_samples: int, threshold: float, despeckle: int, close_size: tuple[int, int]) -> None:
        self._samples: deque[np.ndarray] = deque(maxlen=n_samples)
        self._model: np.ndarray | None = None
        self.threshold = threshold
        self.despeckle = despeckle
        self._close = np.ones(close_size[::-1], np.uint8)

    def sample(self, image: np.ndarray) -> None:
        """Add a sample frame; the median is recomputed when next needed."""
        self._samples.append(image)
        self._model = None

    @property
    def ready(self) -> bool:
        return bool(self._samples)

    def model(self) -> np.ndarray:
        """The current background image (uint8)."""
        if self._model is None:
            self._model = _median(list(self._samples))
        return self._model

    def foreground(self, image: np.ndarray) -> np.ndarray:
        """The foreground mask (uint8, 255 foreground) of ``image``: its largest channel difference
        from the median (colour catches limbs as bright as the background but of another hue)."""
        diff = cv2.absdiff(image, self.model())
        if diff.ndim == 3:
            b, g, r = cv2.split(diff)
            diff = cv2.max(cv2.max(b, g), r)
        _, mask = cv2.threshold(diff, self.threshold, 255, cv2.THRESH_BINARY)
        mask = cv2.medianBlur(mask, self.despeckle) if self.despeckle > 1 else mask
        return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
