"""The track is lost where the fitted pelvis leaves the box's measurement of it (issue 13).

With the person's box as a measurement of the root (:mod:`._rootbox`), the fit's prior holds the pelvis
near the measured one, but the image term can carry the fit away: on render-person walks from automatic
initialisation (``scripts/diag_rootauto.py``, CMU 16_15 seed 0) the box, with the trunk column's x and
the body's x offset, measured the pelvis within 0.04 heights of the truth in every frame while the fit
drifted 0.03 to 0.31 heights off it over 12 frames, and a re-acquisition that started 0.22 heights low
stayed there for 23 frames, all reported as tracked (inside the person's box grown by
``LossOptions.off_person_share``, so :class:`._loss.OffPerson` did not see it). Here a frame also counts
towards a loss where its pelvis lies outside the measurement's :data:`ROOT_LOSS_SD` ellipse (the
measurement's own sd: the box's error model, wider for weak cues and merged boxes).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._options import LossOptions
from ._loss import OffPerson
from ._rootbox import BoxRoot

__all__ = ["OffRoot", "ROOT_LOSS_SD"]

#: a pelvis this many of the measurement's sd from the measured one (per axis, combined) is off it: the
#: 99.9 % ellipse of a 2-dof Gaussian, sqrt(13.8); with the box's 0.04 heights at full confidence, 0.15
#: heights, under issue 13's 0.2 (the pelvis further off than that is not on the person)
ROOT_LOSS_SD = 3.72


class OffRoot(OffPerson):
    """:class:`._loss.OffPerson`, where a frame whose pelvis is off the box's measured pelvis (beyond
    :data:`ROOT_LOSS_SD` of its sd) also counts. ``root``: the run's :class:`._rootbox.BoxRoot`, whose
    measurement of the frame (made before its fit) is read back (its working px are ``factor`` times the
    pelvis's input px)."""

    def __init__(self, options: LossOptions, box_at: Callable[[int], np.ndarray | None], root: BoxRoot,
                 factor: float, limit_sd: float = ROOT_LOSS_SD) -> None:
        super().__init__(options, box_at)
        self.root, self.factor, self.limit_sd = root, float(factor), float(limit_sd)

    def _bad(self, frame: int, confidence: float, pelvis: np.ndarray | None) -> bool:
        if super()._bad(frame, confidence, pelvis):
            return True
        if pelvis is None:
            return False
        m = self.root.measured(frame)
        p = np.atleast_2d(pelvis)[0] * self.factor  # (the pelvis first, then the head)
        if m is None or not np.isfinite(p).all():
            return False
        z = (p - m.position) / m.sigma_px
        return float(np.hypot(*z)) > self.limit_sd
