"""The runs that know the chosen person (:mod:`vid2gait.people`): the loss rule that watches whether the
model is on them, re-acquisition on that person only, and the run from the initialisation frame back to
the clip's first frame."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ...errors import TrackingError
from ...keypoints import Keypoints
from .._options import TrackOptions
from ..init import auto_keypoints
from ..init._person import person_guide
from ._ahead import Pyramids
from ._buffers import TrackBuffers
from ._loop import FrameLoop
from ._loss import LossRule, LowConfidence, OffPerson
from ._rootbox import box_root

if TYPE_CHECKING:
    from ...people import PersonTrack
    from ..foreground import Silhouettes

__all__ = ["loss_rule", "reacquirer", "track_backward", "tracks_backward"]

logger = logging.getLogger(__name__)

#: whole-body views of the person right after a loss among which re-acquisition fits the clearest (the
#: start's 10 would restart up to 10 frames later, 1 s at 10 fps, leaving that gap unknown)
REACQUIRE_CANDIDATES = 3
#: the run back from the initialisation is made where at least this many frames precede it, or the
#: frames of ``InitOptions.min_backward_seconds`` where those are fewer: a back run of a few frames
#: carries the initialisation's guessed hidden limbs into the bridging (InitOptions: measured at 1
#: frame; tests/track/test_track_errors.py keeps 3 frames before an init at 30 fps unknown), but at
#: 10 fps the second's 10 frames left vtest.avi 440-620's first 5 frames (the init at 445) unknown
MIN_BACKWARD_FRAMES = 4


def tracks_backward(opts: TrackOptions, frame: int, fps: float) -> bool:
    """Whether the tracker runs back from an initialisation at ``frame`` (of a clip at ``fps``):
    ``InitOptions.backward``, and the frames before it at least :data:`MIN_BACKWARD_FRAMES` or at least
    ``min_backward_seconds``."""
    need = min(float(MIN_BACKWARD_FRAMES), opts.init.min_backward_seconds * fps)
    return opts.init.backward and frame >= max(need, 1.0)


def loss_rule(opts: TrackOptions, person: PersonTrack | None, first: int = 0, step: int = 1) -> LossRule:
    """Low confidence, or (with a chosen person) the pelvis off that person's box: the loss rule of a run
    whose frame ``u`` is the clip's ``first + step * u``."""
    if person is None:
        return LowConfidence(opts.loss)
    return OffPerson(opts.loss, lambda u: person.box_at(first + step * u))


def reacquirer(frames: np.ndarray, factor: float, person: PersonTrack | None
               ) -> Callable[[int], Keypoints | None]:
    """Re-acquisition after a loss: the automatic initialisation on the clip from frame ``t`` on, on the
    chosen person where there is one (None where that person is not in view again: no other is taken)."""

    def reacquire(t: int) -> Keypoints | None:
        guide = person_guide(person, t)
        if guide is not None:  # right after the loss: the nearest whole-body views, not the clearest later
            guide = replace(guide, candidates=guide.candidates[:REACQUIRE_CANDIDATES])
        if person is not None and guide is None:
            logger.info("the tracked person is not in full view after frame %d: not re-acquired", t)
            return None
        try:
            return auto_keypoints(frames[t:], factor, offset=t, guide=guide)
        except (TrackingError, ValueError) as exc:
            logger.info("could not re-acquire after frame %d: %s", t, exc)
            return None

    return reacquire


def track_backward(grey: list[np.ndarray], buffers: TrackBuffers, kp: Keypoints, opts: TrackOptions,
                   person: PersonTrack | None, factor: float, thickness: float, guessed_start: bool,
                   flow: object, background: list[np.ndarray] | None = None,
                   scene: list[np.ndarray] | None = None,
                   silhouettes: Callable[[], Silhouettes] | None = None) -> int:
    """Track from the initialisation frame back to the clip's first frame (the frames in reverse, no
    re-acquisition), into ``buffers`` before that frame; returns the frames tracked so (``silhouettes``:
    the clip's background model, for the person's box without its shadow)."""
    k = kp.frame
    back = grey[k::-1]
    rev = TrackBuffers.empty(len(back))
    pyramids = Pyramids(back, opts.fit.pyramid_levels, threaded=False)
    loop = FrameLoop(back, rev, opts, factor=factor, thickness=thickness,
                     loss=loss_rule(opts, person, k, -1), pyramids=pyramids, guessed_start=guessed_start,
                     flow=flow, background=background, scene=scene,
                     root_box=box_root(opts.fit, person, factor, k, -1, silhouettes))
    try:
        loop.run(Keypoints(kp.points, frame=0, facing=kp.facing))
    finally:
        pyramids.close()
    for name in ("angles", "root", "keypoints", "residuals", "confidence", "lost", "hidden"):
        getattr(buffers, name)[:k] = getattr(rev, name)[k:0:-1]
    return int(np.sum(~rev.lost[1:]))
