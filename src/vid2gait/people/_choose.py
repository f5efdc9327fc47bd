"""Choosing the person to analyse: ``walker`` (default), ``largest``, an index, or ``x,y@frame``."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import NoPersonError, NoWalkerError, PersonNotInViewError, PersonSpecError
from ._result import People, PersonTrack

__all__ = ["PersonSpec", "parse_person_spec", "choose_person"]

_POINT = re.compile(r"^\s*(-?\d+(?:\.\d*)?)\s*,\s*(-?\d+(?:\.\d*)?)\s*@\s*(\d+)\s*$")
_SPEC_HELP = "'walker', 'largest', a person index (0, 1, ...) or 'x,y@frame' (a point in pixels at a frame)"


@dataclass(frozen=True)
class PersonSpec:
    """A parsed person spec: ``kind`` is 'walker', 'largest', 'index' or 'point'."""

    kind: str
    index: int = -1
    x: float = 0.0
    y: float = 0.0
    frame: int = -1


def parse_person_spec(spec: str | int) -> PersonSpec:
    """Parse ``--person``: 'walker', 'largest', an integer index or 'x,y@frame'.

    Raises
    ------
    PersonSpecError
        If the spec is none of these.
    """
    if isinstance(spec, bool):
        raise PersonSpecError(f"person spec must be {_SPEC_HELP}; got {spec!r}")
    if isinstance(spec, int):
        return PersonSpec("index", index=spec)
    text = str(spec).strip().lower()
    if text in ("walker", "largest"):
        return PersonSpec(text)
    if re.fullmatch(r"\d+", text):
        return PersonSpec("index", index=int(text))
    m = _POINT.match(text)
    if m:
        return PersonSpec("point", x=float(m[1]), y=float(m[2]), frame=int(m[3]))
    raise PersonSpecError(f"person spec must be {_SPEC_HELP}; got {spec!r}")


def _tracks(people: People | Sequence[PersonTrack]) -> Sequence[PersonTrack]:
    return people.tracks if isinstance(people, People) else people


def choose_person(people: People | Sequence[PersonTrack], spec: str | int = "walker") -> PersonTrack:
    """The person track ``spec`` names.

    Parameters
    ----------
    people : People or sequence of PersonTrack
    spec : str or int, default 'walker'
        'walker': the walker with the highest walker score; 'largest': the person with the largest
        mean height; an index into ``people``; 'x,y@frame': the person whose box contains the point
        at that frame (the smallest such box when several do).

    Raises
    ------
    NoPersonError
        If there is no person at all.
    NoWalkerError
        With 'walker', if no person walks (periodic leg motion, whole body in view).
    PersonSpecError
        If the spec is malformed or names no person (index out of range, no box at the point).
    PersonNotInViewError
        If the chosen person is never fully in view.
    """
    tracks = _tracks(people)
    parsed = parse_person_spec(spec)
    if not tracks:
        raise NoPersonError("no person found in the clip: no moving blob or pedestrian detection lasted "
                            "long enough to be a person track; check that someone walks in view")
    if parsed.kind == "walker":
        chosen = _walker(tracks)
    elif parsed.kind == "largest":
        chosen = max(tracks, key=lambda t: t.mean_height)
    elif parsed.kind == "index":
        if not 0 <= parsed.index < len(tracks):
            raise PersonSpecError(f"person index {parsed.index} names no person: the clip has "
                                  f"{len(tracks)} (0-{len(tracks) - 1}); see 'vid2gait people VIDEO'")
        chosen = tracks[parsed.index]
    else:
        chosen = _at_point(tracks, parsed)
    if not chosen.in_view.any():
        raise PersonNotInViewError(
            f"person {chosen.index} (frames {chosen.frames[0]}-{chosen.frames[-1]}) is never fully in "
            "view: the box always touches the frame border or is shorter than the person's typical "
            "height; choose another person or a clip showing the whole body")
    return chosen


def _walker(tracks: Sequence[PersonTrack]) -> PersonTrack:
    walkers = [t for t in tracks if t.is_walker]
    if walkers:
        return max(walkers, key=lambda t: t.walker_score)
    best = max(tracks, key=lambda t: t.walker_score)
    if not any(t.in_view.any() for t in tracks):
        raise PersonNotInViewError(
            f"no walker found: {len(tracks)} person track(s), each never fully in view (every box touches "
            "the frame border or is cut); choose a clip showing the whole body")
    raise NoWalkerError(
        f"no walker found among {len(tracks)} person track(s): none shows periodic leg motion with the "
        f"whole body in view (best: person {best.index}, periodicity {best.periodicity:.2f}, in view "
        f"{100 * best.in_view_share:.0f} %, travel {best.travel_heights:.1f} heights); a person who "
        "stands still is no gait; choose one with --person if you must")


def _at_point(tracks: Sequence[PersonTrack], spec: PersonSpec) -> PersonTrack:
    hits = [t for t in tracks if t.contains(spec.x, spec.y, spec.frame)]
    if not hits:
        raise PersonSpecError(f"no person's box contains the point ({spec.x:g}, {spec.y:g}) at frame "
                              f"{spec.frame}; see 'vid2gait people VIDEO --overlay PNG' for the boxes")
    return min(hits, key=lambda t: _area(t.box_at(spec.frame)))


def _area(box: np.ndarray | None) -> float:
    if box is None:
        return float("inf")
    return float((box[2] - box[0]) * (box[3] - box[1]))
