"""Frames whose model is off the chosen person are reported unknown, not written as angles."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...conventions import KEYPOINT_NAMES
from ..run._buffers import TrackBuffers
from ..run._loss import off_person

if TYPE_CHECKING:
    from ...people import PersonTrack

__all__ = ["blank_off_person"]

_PELVIS = KEYPOINT_NAMES.index("pelvis")


def blank_off_person(buffers: TrackBuffers, person: PersonTrack, share: float) -> int:
    """Forget (NaN, confidence 0, lost) every tracked frame whose pelvis is off ``person``'s box grown by
    ``share`` of its height, or where the person is not seen; returns how many frames."""
    n = 0
    for t in np.flatnonzero(~buffers.lost):
        pelvis = buffers.keypoints[t, _PELVIS]
        if np.isfinite(pelvis).all() and off_person(pelvis, person.box_at(int(t)), share):
            buffers.forget(int(t), int(t))
            n += 1
    return n
