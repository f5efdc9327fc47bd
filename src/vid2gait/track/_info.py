"""`TrackInfo`: what the tracker reports about a clip besides the arrays (``TrackResult.info``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..body import Skeleton
from ._shared import limb_names, ranges

__all__ = ["TrackInfo"]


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
