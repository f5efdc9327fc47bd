"""Articulated tracking by optical flow (Bregler & Malik 1998): video to joint angles.

The tracker's stages are subpackages: ``prepare`` (clip, working scale, channel, interlace),
``foreground`` (background model, silhouettes), ``init`` (keypoints, automatic, calibration),
``frame`` (the per-frame step), ``run`` (frame loop, loss rule, re-acquisition), ``post`` (bridging,
blanking, the silhouette check); ``docs/tracker.md`` describes them.
"""

from __future__ import annotations

from ._info import TrackInfo
from ._options import (
    FitOptions,
    InitOptions,
    LossOptions,
    PostOptions,
    PrepareOptions,
    SearchOptions,
    TrackOptions,
)
from ._result import TrackResult
from ._tracker import track_video

__all__ = ["TrackResult", "track_video", "TrackOptions", "PrepareOptions", "InitOptions", "FitOptions",
           "SearchOptions", "LossOptions", "PostOptions", "TrackInfo"]
