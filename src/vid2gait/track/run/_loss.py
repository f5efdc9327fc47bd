"""When the track is lost: a replaceable rule that watches each frame's confidence."""

from __future__ import annotations

from typing import Protocol

from .._options import LossOptions

__all__ = ["LossRule", "LowConfidence"]


class LossRule(Protocol):
    """Decides, frame by frame, whether the track is lost and from which frame."""

    def reset(self) -> None:
        """A new tracking run starts (after an initialisation)."""

    def lost_from(self, frame: int, confidence: float) -> int | None:
        """The first lost frame when the track is lost at ``frame``, else None."""


class LowConfidence:
    """Lost after ``LossOptions.frames`` consecutive frames below ``LossOptions.threshold``; the loss
    starts at the first of them."""

    def __init__(self, options: LossOptions) -> None:
        self.threshold, self.frames = options.threshold, options.frames
        self._low = 0

    def reset(self) -> None:
        self._low = 0

    def lost_from(self, frame: int, confidence: float) -> int | None:
        self._low = self._low + 1 if confidence < self.threshold else 0
        return frame - self._low + 1 if self._low >= self.frames else None
