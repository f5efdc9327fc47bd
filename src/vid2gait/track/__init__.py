"""Articulated tracking by optical flow (Bregler & Malik 1998): video to joint angles."""

from __future__ import annotations

from ._result import TrackResult
from ._tracker import TrackOptions, track_video

__all__ = ["TrackResult", "track_video", "TrackOptions"]
