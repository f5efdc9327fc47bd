"""Projections and support maps of the template at a pose, cached per pose and pyramid level.

One frame's fit asks for the same pose's points and maps several times (the search, each refinement
level, the final check); each is computed once and kept for the last ``cache_size`` poses.
"""

from __future__ import annotations

import time
from collections import defaultdict

import numpy as np

from ...body import Pose, Skeleton
from ...body._support import rasterise
from ._rows import PointSet
from ._sampling import eroded_labels, lookup_visible

__all__ = ["SupportMaps"]


class SupportMaps:
    """Cached projections (:meth:`project`), support maps (:meth:`labels`, :meth:`eroded`) and point
    visibility (:meth:`visibility`) of a template ``kin_all`` of ``skeleton`` in frames of ``shape``."""

    def __init__(self, skeleton: Skeleton, kin_all: PointSet, segments: np.ndarray, shape: tuple[int, int],
                 cache_size: int) -> None:
        self.sk, self.kin_all, self.shape = skeleton, kin_all, shape
        self._segments = segments
        self._cache_size = cache_size
        self._cam_cache: dict[bytes, np.ndarray] = {}
        self._proj_cache: dict[bytes, np.ndarray] = {}
        self._label_cache: dict[bytes, np.ndarray] = {}
        self._eroded_cache: dict[bytes, np.ndarray] = {}
        self._box_cache: dict[bytes, tuple] = {}  # the box of each support map that holds the figure
        self.stage_s: defaultdict[str, float] = defaultdict(float)  # seconds spent per stage of fit

    @staticmethod
    def _key(pose: Pose, level: int) -> bytes:
        return (np.asarray(pose.position, dtype=float).tobytes() + pose.rotation.tobytes()
                + pose.angles.tobytes() + float(pose.scale).hex().encode() + bytes([level]))

    def _remember(self, cache: dict, key: bytes, value):
        if len(cache) >= self._cache_size:
            cache.pop(next(iter(cache)))
        cache[key] = value
        return value

    def project(self, pose: Pose, level: int = 0) -> np.ndarray:
        """Image positions (n, 2) of the template points at ``pose`` on pyramid ``level``."""
        key = self._key(pose, level)
        if key in self._proj_cache:
            return self._proj_cache[key]
        f = 0.5 ** level
        key0 = key[:-1]
        uv = self._cam_cache.get(key0)
        if uv is None:
            # rows X, Y (the same values as the (n, 3) points; a (2, n) expression is cheaper); the (n, 2)
            # result is its transpose (a view in column order)
            PT = self.kin_all.camera_points_T(self.sk.chain.segment_poses(pose.root, pose.angles))
            pos = np.asarray(pose.position, dtype=float)
            uv = self._remember(self._cam_cache, key0, (PT[:2] * float(pose.scale) + pos[:, None]).T)
        return self._remember(self._proj_cache, key, uv * f if level else uv)

    def labels(self, pose: Pose, level: int = 0) -> np.ndarray:
        """The support map (nearest segment per pixel, -1 for none) at ``pose`` on ``level``."""
        key = self._key(pose, level)
        if key in self._label_cache:
            return self._label_cache[key]
        if level > 0:  # pyrDown keeps every other pixel centre: subsample the full-resolution map
            step = 2 ** level
            lab = self.labels(pose, 0)[::step, ::step]
            b = self._box_cache[key[:-1] + bytes([0])]
            box = (-(-b[0] // step), -(-b[1] // step), -(-b[2] // step), -(-b[3] // step))
        else:
            t0 = time.perf_counter()
            lab, _, box = rasterise(self.sk, pose, self.shape)
            self.stage_s["maps (part of the above)"] += time.perf_counter() - t0
        self._remember(self._box_cache, key, box)
        return self._remember(self._label_cache, key, lab)

    def eroded(self, pose: Pose, level: int = 0) -> np.ndarray:
        """The support map at ``pose`` kept where a point one pixel away in x or y has the same label."""
        key = self._key(pose, level)
        hit = self._eroded_cache.get(key)
        if hit is None:
            lab = self.labels(pose, level)
            t0 = time.perf_counter()
            hit = self._remember(self._eroded_cache, key, eroded_labels(lab, self._box_cache[key]))
            self.stage_s["maps (part of the above)"] += time.perf_counter() - t0
        return hit

    def visibility(self, pose: Pose, level: int = 0) -> np.ndarray:
        """Per template point: the nearest surface at its pixel and one pixel around (ring 1)."""
        return lookup_visible(self.eroded(pose, level), self.project(pose, level), self._segments)
