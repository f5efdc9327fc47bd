"""`TrackInfo`: what the tracker reports about a clip besides the arrays (``TrackResult.info``), and
`PartClock`: where ``track_video``'s time goes (``TrackResult.timing["parts_seconds"]``)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from ..body import Skeleton
from ._shared import limb_names, ranges

__all__ = ["TrackInfo", "PartClock"]

_T = TypeVar("_T")


@dataclass(eq=False)
class TrackInfo:
    """The tracker's report on one clip; :meth:`to_dict` is ``TrackResult.info`` (``track.json``).

    ``yaw`` in radians; ``hidden`` (n, 4) the limbs not measured per frame; ``hidden_frames`` and
    ``unobserved_frames`` per limb (:data:`._shared.LIMBS` order) the frames bridged and reported
    unknown; ``report`` the post stages' other entries (``silhouette_check``).
    """

    source: str | None
    init: str
    init_frame: int
    reinit: int
    skeleton: Skeleton | None
    yaw: float
    working_height: int
    person_height_px: float
    working_factor: float
    pyramid_levels: int
    flow_init: bool
    hidden_frames: list[int]
    hidden_filled: bool
    unobserved_frames: list[int]
    hidden: np.ndarray
    grey: dict
    thickness: float
    version: str
    thickness_fit: dict | None = None
    init_refinement: list[dict] | None = None
    report: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-able, with the keys of ``track.json``."""
        names = limb_names()
        info: dict = {"source": self.source, "init": self.init, "init_frame": int(self.init_frame),
                "reinit": self.reinit,
                "skeleton": self.skeleton.to_dict() if self.skeleton is not None else None,
                "yaw_deg": float(math.degrees(self.yaw)), "working_height": self.working_height,
                "person_height_px": round(self.person_height_px, 1) if math.isfinite(self.person_height_px)
                else None,
                "working_factor": self.working_factor, "pyramid_levels": self.pyramid_levels,
                "flow_init": self.flow_init,
                "hidden_frames": {nm: int(c) for nm, c in zip(names, self.hidden_frames)},
                "hidden_filled": bool(self.hidden_filled),
                "unobserved_frames": {nm: int(c) for nm, c in zip(names, self.unobserved_frames)},
                "hidden_ranges": {nm: ranges(self.hidden[:, i]) for i, nm in enumerate(names)},
                "grey": self.grey, "thickness": self.thickness, "version": self.version}
        if self.thickness_fit is not None:
            info["thickness_fit"] = self.thickness_fit
        if self.init_refinement is not None:
            info["init_refinement"] = self.init_refinement
        info.update(self.report)
        return info


class PartClock:
    """Wall and process-CPU seconds per named part of one ``track_video`` call, each part's own time
    only: a part timed inside another (the background model inside the calibration, re-acquisition inside
    the frame loop) is taken out of the outer one, so the parts add up to the time they cover (CPU: all
    threads', a worker's counted in the part then open). ``track_video`` reports them as
    ``timing["parts_seconds"]`` and ``timing["parts_cpu_seconds"]`` (the untimed rest: the clip's loading,
    the thickness fit, the assembly), and ``timing["loop_fps"]``: the frames tracked over the
    ``frame loop`` part's own wall seconds."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.cpu_seconds: dict[str, float] = {}
        self._open: list[list] = []  # [name, wall and CPU time it last resumed]

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        """Time the block as ``name`` (added to what ``name`` had)."""
        now = (time.perf_counter(), time.process_time())
        if self._open:
            self._charge(self._open[-1], now)
        self._open.append([name, now])
        try:
            yield
        finally:
            now = (time.perf_counter(), time.process_time())
            self._charge(self._open.pop(), now)
            if self._open:
                self._open[-1][1] = now

    def timed(self, name: str, fn: Callable[..., _T]) -> Callable[..., _T]:
        """``fn`` with every call timed as ``name``."""
        def timed_fn(*args, **kwargs):
            with self.part(name):
                return fn(*args, **kwargs)

        return timed_fn

    def timing(self, frames: int) -> dict:
        """The entries of ``TrackResult.timing`` (see the class), ``frames`` the frames tracked."""
        return {"parts_seconds": dict(self.seconds), "parts_cpu_seconds": dict(self.cpu_seconds),
                "loop_fps": frames / max(self.seconds.get("frame loop", 0.0), 1e-9)}

    def _charge(self, entry: list, now: tuple[float, float]) -> None:
        name, (wall, cpu) = entry
        self.seconds[name] = self.seconds.get(name, 0.0) + now[0] - wall
        self.cpu_seconds[name] = self.cpu_seconds.get(name, 0.0) + now[1] - cpu
