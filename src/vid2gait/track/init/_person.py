"""The person to track: chosen among the clip's person tracks (:mod:`vid2gait.people`), then the guide of
the automatic initialisation and of re-acquisition, so the tracker starts on that person and never
jumps to another."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from ...conventions import KEYPOINT_NAMES
from ...errors import NoPersonError, NoWalkerError, PersonNotFoundError
from ...keypoints import Keypoints
from ._scene import PersonGuide

if TYPE_CHECKING:
    from ...people import People, PersonTrack
    from ..prepare import Clip

__all__ = ["find_person", "person_guide", "person_summary"]

logger = logging.getLogger(__name__)

#: frames of the chosen person's whole-body views tried by the automatic initialisation (as many as it
#: tries at a clip's start without a person: the clearest silhouette among them is fitted)
_N_CANDIDATES = 10
_PELVIS = KEYPOINT_NAMES.index("pelvis")


def find_person(clip: Clip, kp: Keypoints | None, spec: str | None
                ) -> tuple[People | None, PersonTrack | None]:
    """The clip's people and the one to track: the person at the init keypoints' pelvis where keypoints
    are given (none: not locked, logged), else the one ``spec`` names; ``spec`` None: no person finding.

    Raises
    ------
    PersonNotFoundError
        (automatic initialisation) nobody in the clip, no walker, or ``spec`` naming no person.
    """
    if spec is None:
        return None, None
    from ...people import choose_person, find_people

    people = find_people(clip.frames, fps=clip.fps)
    if kp is not None:
        x, y = kp.points[_PELVIS]
        try:
            return people, choose_person(people, f"{x:.1f},{y:.1f}@{kp.frame}")
        except PersonNotFoundError as exc:
            logger.info("the init keypoints' pelvis is in no person track (%s): tracking unguided", exc)
            return people, None
    try:
        person = choose_person(people, spec)
    except (NoPersonError, NoWalkerError) as exc:
        if spec != "walker":
            raise
        if isinstance(exc, NoWalkerError) and len(people) == 1:
            person = people[0]  # the only person in view (a clip too short to show a stride)
        else:
            if isinstance(exc, NoWalkerError):
                raise
            # nobody lasted long enough to be a person track (a short clip): the unguided initialisation
            # decides, and says so if nobody moves at all
            logger.info("no person track (%s): initialising unguided", exc)
            return people, None
    logger.info("tracking person %d (%s; walker score %.2f, frames %d-%d)", person.index, spec,
                person.walker_score, int(person.frames[0]), int(person.frames[-1]))
    return people, person


def person_guide(person: PersonTrack | None, start: int = 0) -> PersonGuide | None:
    """The automatic initialisation's guide to ``person`` on the clip from frame ``start`` on (frames
    counted from ``start``); None without a person, or where the person is never in view again."""
    if person is None:
        return None
    views = person.in_view_frames
    views = views[views >= start]
    if not len(views):
        return None
    facing = {"right": 1, "left": -1}.get(person.facing)

    def box_at(frame: int) -> np.ndarray | None:
        return person.box_at(frame + start)

    return PersonGuide(box_at, tuple(int(f) - start for f in views[:_N_CANDIDATES]), facing)


def person_summary(people: People | None, person: PersonTrack | None, off_frames: int,
                   still: str = "") -> dict:
    """``info["person"]``: who was tracked among how many, the frames blanked as off the person, and
    whether the person's boxes bound them (``box_bounds``; False where the person is part of the clip's
    background, ``still`` saying why as ``in_background``: no frame or limb was judged off them)."""
    if people is None:
        return {"finding": False}
    out: dict = {"finding": True, "people": len(people), "chosen": None if person is None else person.index}
    if person is not None:
        out.update(walker_score=round(float(person.walker_score), 3), is_walker=bool(person.is_walker),
                   facing=person.facing, first_frame=int(person.frames[0]), last_frame=int(person.frames[-1]),
                   stride_hz=None if not np.isfinite(person.stride_hz) else round(float(person.stride_hz), 3),
                   off_person_frames=int(off_frames), box_bounds=not still)
        if still:
            out["in_background"] = still
    return out
