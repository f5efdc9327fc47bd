"""People in a clip: person tracks from a background model and a pedestrian detector, and the choice of
the person to analyse (the walker, by default).

:func:`find_people` streams a clip through a :class:`PersonFinder` and returns :class:`People`, one
:class:`PersonTrack` per person (boxes, confidence, cue, frames in view, facing, height, walker
evidence); :func:`choose_person` picks one by a ``--person`` spec; :func:`draw_people` draws them.
:func:`render_people_scene` renders clips of a walker and a second person with truth boxes, to measure
against. See ``docs/people.md``.
"""

from __future__ import annotations

from ._choose import choose_person, parse_person_spec
from ._detect import CUE_NAMES
from ._find import PersonFinder, find_people
from ._options import PeopleOptions
from ._overlay import draw_people
from ._result import People, PersonTrack
from ._scenes import SCENE_KINDS, PeopleScene, render_people_scene

__all__ = [
    "CUE_NAMES",
    "SCENE_KINDS",
    "People",
    "PeopleScene",
    "PeopleOptions",
    "PersonFinder",
    "PersonTrack",
    "choose_person",
    "draw_people",
    "find_people",
    "parse_person_spec",
    "render_people_scene",
]
