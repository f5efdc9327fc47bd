"""run: the frame loop of the tracker, its loss rule, re-acquisition and buffers."""

from ._ahead import MasksAhead, Pyramids, prefetch_enabled
from ._buffers import TrackBuffers
from ._loop import FrameLoop, RunOutcome
from ._loss import LossRule, LowConfidence

__all__ = ["FrameLoop", "RunOutcome", "TrackBuffers", "LossRule", "LowConfidence", "Pyramids", "MasksAhead",
           "prefetch_enabled"]
