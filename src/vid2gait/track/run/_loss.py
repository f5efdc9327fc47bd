"""When the track is lost: a replaceable rule that watches each frame's confidence and, where the person
is known (:mod:`vid2gait.people`), whether the model is still on that person."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from .._options import LossOptions

__all__ = ["LossRule", "LowConfidence", "OffPerson", "off_person"]


class LossRule(Protocol):
    """Decides, frame by frame, whether the track is lost and from which frame; ``uses_pelvis``: whether
    it needs the model's pelvis (the frame loop computes it only then)."""

    uses_pelvis: bool

    def reset(self) -> None:
        """A new tracking run starts (after an initialisation)."""

    def lost_from(self, frame: int, confidence: float, pelvis: np.ndarray | None = None) -> int | None:
        """The first lost frame when the track is lost at ``frame``, else None (``pelvis``: the model's
        pelvis in input pixels)."""


class LowConfidence:
    """Lost after ``LossOptions.frames`` consecutive frames below ``LossOptions.threshold``; the loss
    starts at the first of them."""

    uses_pelvis = False

    def __init__(self, options: LossOptions) -> None:
        self.threshold, self.frames = options.threshold, options.frames
        self._low = 0

    def reset(self) -> None:
        self._low = 0

    def lost_from(self, frame: int, confidence: float, pelvis: np.ndarray | None = None) -> int | None:
        self._low = self._low + 1 if self._bad(frame, confidence, pelvis) else 0
        return frame - self._low + 1 if self._low >= self.frames else None

    def _bad(self, frame: int, confidence: float, pelvis: np.ndarray | None) -> bool:
        return confidence < self.threshold


def off_person(pelvis: np.ndarray, box: np.ndarray | None, share: float) -> bool:
    """Whether a pelvis (input pixels) lies outside the person's box grown by ``share`` of its height
    (no box: the person is not seen there, so the model cannot be on them)."""
    if box is None:
        return True
    grow = share * float(box[3] - box[1])
    x, y = float(pelvis[0]), float(pelvis[1])
    return not (box[0] - grow <= x <= box[2] + grow and box[1] - grow <= y <= box[3] + grow)


class OffPerson(LowConfidence):
    """:class:`LowConfidence`, where a frame whose pelvis (or head: ``pelvis`` may hold several points,
    (k, 2)) is off the chosen person's box also counts (evidence that the model left the person, whatever
    its brightness fit says: with the root measured by the box, a trunk gone wrong shows at the head).

    ``box_at(frame)``: the person's box at a frame of the run (input pixels), or None where unseen.
    """

    uses_pelvis = True

    def __init__(self, options: LossOptions, box_at: Callable[[int], np.ndarray | None]) -> None:
        super().__init__(options)
        self.box_at, self.share = box_at, options.off_person_share

    def _bad(self, frame: int, confidence: float, pelvis: np.ndarray | None) -> bool:
        if pelvis is not None:
            box = self.box_at(frame)
            if any(off_person(p, box, self.share) for p in np.atleast_2d(pelvis) if np.isfinite(p).all()):
                return True
        return confidence < self.threshold
