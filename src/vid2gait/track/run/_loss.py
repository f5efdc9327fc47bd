"""When the track is lost: a replaceable rule that watches each frame's confidence and, where the person
is known (:mod:`vid2gait.people`) and their boxes bound them (:func:`box_bounds_person`), whether the
model is still on that person."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from .._options import LossOptions

if TYPE_CHECKING:
    from ...people import PeopleOptions, PersonTrack

__all__ = ["LossRule", "LowConfidence", "OffPerson", "STILL_PART_WIDTH", "box_bounds_person", "off_person"]

#: the widest part of a person that can stand still on its pixels (body heights): the shoulders seen
#: from the front, 0.23-0.26 of the stature (side view: the trunk, 0.15-0.2); a part that moves less
#: than this over half the people finder's background window is in its median
STILL_PART_WIDTH = 0.25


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


def box_bounds_person(person: PersonTrack, options: PeopleOptions | None = None) -> bool:
    """Whether ``person``'s boxes bound their whole body, so a model point off the box is off the person.

    The people finder's box is its foreground blob against a median background of ``bg_samples`` frames
    ``bg_sample_s`` apart: a part that covers its pixels for over half of those samples is background, and
    the box holds only the parts that move. A person who travels less than :data:`STILL_PART_WIDTH`
    heights in half that window (walking on the spot, a treadmill: the head and trunk stay put) has boxes
    of their legs alone, heads 30-90 px below the head on render-person's walk on the spot.
    """
    from ...people import PeopleOptions

    opts = options or PeopleOptions()
    if person.duration_s <= 0.0:
        return False
    half_window_s = 0.5 * (opts.bg_samples - 1) * opts.bg_sample_s
    return person.travel_heights / person.duration_s * half_window_s >= STILL_PART_WIDTH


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
