"""Frames whose model is off the chosen person are reported unknown, not written as angles: the whole
frame where the pelvis or the head leaves the person's box (the trunk is not on them), a limb where its
elbow and wrist (knee and ankle) leave it (issue 13: at 10 fps and 60-110 px the fit keeps the pelvis
on the person but loses the legs, with the frame's brightness fit still confident)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...conventions import JOINT_NAMES, KEYPOINT_NAMES
from .._shared import LIMBS, limb_names
from ..run._buffers import TrackBuffers
from ..run._loss import off_person

if TYPE_CHECKING:
    from ...people import PersonTrack

__all__ = ["blank_limbs_off_person", "blank_off_person"]

_PELVIS = KEYPOINT_NAMES.index("pelvis")
_TRUNK = [KEYPOINT_NAMES.index(k) for k in ("pelvis", "head")]


def _distal(j1: int) -> list[int]:
    """The keypoints below a limb's proximal joint (elbow and wrist, knee and ankle)."""
    side, part = JOINT_NAMES[j1].split("_")
    below = {"shoulder": ("elbow", "wrist"), "hip": ("knee", "ankle")}[part]
    return [KEYPOINT_NAMES.index(f"{side}_{k}") for k in below]


def _off(points: np.ndarray, box: np.ndarray | None, share: float) -> bool:
    """Whether any finite point (k, 2) lies off the box grown by ``share`` of its height."""
    return any(off_person(p, box, share) for p in points if np.isfinite(p).all())


def blank_off_person(buffers: TrackBuffers, person: PersonTrack, share: float) -> int:
    """Forget (NaN, confidence 0, lost) every tracked frame whose pelvis or head is off ``person``'s box
    grown by ``share`` of its height, or where the person is not seen; returns how many frames."""
    n = 0
    for t in np.flatnonzero(~buffers.lost):
        pelvis = buffers.keypoints[t, _PELVIS]
        if np.isfinite(pelvis).all() and _off(buffers.keypoints[t, _TRUNK], person.box_at(int(t)), share):
            buffers.forget(int(t), int(t))
            n += 1
    return n


def blank_limbs_off_person(buffers: TrackBuffers, person: PersonTrack, share: float,
                           confidence_cost: float) -> dict[str, int]:
    """Report unknown (NaN angles and keypoints below the proximal joint) each limb of a tracked frame
    whose elbow or wrist (knee or ankle) is off ``person``'s box grown by ``share`` of its height; each
    takes ``confidence_cost`` off its frame's confidence. Returns the limb-frames per limb name."""
    counts = dict.fromkeys(limb_names(), 0)
    for t in np.flatnonzero(~buffers.lost):
        box = person.box_at(int(t))
        n = 0
        for (j1, j2, _), name in zip(LIMBS, limb_names()):
            distal = _distal(j1)
            if np.isfinite(buffers.angles[t, j1]) and _off(buffers.keypoints[t, distal], box, share):
                buffers.angles[t, [j1, j2]] = np.nan
                buffers.keypoints[t, distal] = np.nan
                counts[name] += 1
                n += 1
        buffers.confidence[t] *= max(1.0 - confidence_cost * n, 0.0)
    return counts
