"""Work done ahead on a worker thread while the frame loop fits: the next frame's pyramid, and the
foreground masks of the silhouette check. Neither changes a value; both pay only where a core is free."""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from ..frame._points import Pyramid

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["Pyramids", "MasksAhead", "prefetch_enabled"]

#: the 1-minute load average must stay this far below the core count for a worker to pay
_FREE_CORE = 0.5


def prefetch_enabled(option: bool | None) -> bool:
    """Whether to build pyramids ahead on a worker thread (:attr:`TrackOptions.prefetch`; the
    environment variable ``VID2GAIT_NO_PREFETCH`` turns it off)."""
    if os.environ.get("VID2GAIT_NO_PREFETCH"):
        return False
    if option is not None:
        return option
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return cores >= 2
    return load < cores - _FREE_CORE


class Pyramids:
    """The frames' pyramids, the next frame's built on a worker thread while the current one is fitted.

    OpenCV releases the GIL, so on two cores the pyramid (blur, reduction, gradients: ~0.4 ms of the
    ~8 ms per frame at 320x240) overlaps the fit. Two sets of buffers alternate: the pyramid of the
    frame before the current one is done with (its intensities were sampled) when the next is started.
    """

    def __init__(self, grey: Sequence[np.ndarray], levels: int, *, threaded: bool = True) -> None:
        self.grey, self.levels, self.threaded = grey, levels, threaded
        self._pool = (ThreadPoolExecutor(max_workers=1, thread_name_prefix="vid2gait-pyramid")
                      if threaded else None)
        self._next: tuple[int, Future] | None = None

    def get(self, u: int, done: Pyramid | None) -> Pyramid:
        """The pyramid of frame ``u``; ``done`` (a pyramid no longer used, or None) lends its buffers to
        the next frame's, which is started before this returns (it must not be used afterwards)."""
        if self._next is not None and self._next[0] == u:
            pyr = self._next[1].result()
        else:
            if self._next is not None:  # (a frame skipped by a re-initialisation: let it finish)
                self._next[1].result()
            pyr, done = Pyramid(self.grey[u], self.levels, reuse=done), None
        self._next = None
        if u + 1 < len(self.grey) and self._pool is not None:
            self._next = (u + 1, self._pool.submit(Pyramid, self.grey[u + 1], self.levels, reuse=done))
        return pyr

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)


class MasksAhead:
    """The foreground masks of the silhouette check (:meth:`.Silhouettes.foreground`), computed on a
    worker thread while the clip is tracked (kept as packed bits); a frame not computed ahead is
    computed when asked for. ``threaded=False``: always when asked for."""

    def __init__(self, silhouettes: Silhouettes, threaded: bool) -> None:
        self.sil = silhouettes
        self._pool = (ThreadPoolExecutor(max_workers=1, thread_name_prefix="vid2gait-masks")
                      if threaded else None)
        self._jobs: dict[int, Future] = {}

    def ahead(self, k: int) -> None:
        """Start frame ``k``'s mask (where threaded)."""
        if self._pool is not None and k not in self._jobs:
            self._jobs[k] = self._pool.submit(self._packed, k)

    def _packed(self, k: int) -> tuple[np.ndarray, tuple[int, int]]:
        m = self.sil.foreground(k)
        return np.packbits(m, axis=None), m.shape

    def __call__(self, k: int) -> np.ndarray:
        job = self._jobs.get(k)
        if job is None:
            return self.sil.foreground(k)
        bits, (h, w) = job.result()
        return np.unpackbits(bits, count=h * w).reshape(h, w).view(bool)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
