"""The chosen person's box as a measurement of the root (issue 13): where the flow fit fails (10 fps,
people 60-110 px tall), the person track still says where the pelvis is and, by its height, the scale.

Error model. Within one run the pelvis keeps its offset from the box's centre, in box heights, up to the
pelvis's sway in the box through a stride and the box's own error: one standard deviation
``FitOptions.root_box_sigma`` box heights (x and y) for a box seen in full (cue confidence 1), growing as
``1 / sqrt(confidence)`` for weaker cues (a box bridged by the person track's prediction: 0.2). The offset
is measured at the first run's first frame (the initial pose against the box: a person's proportions and
the box's edges differ by clip, 0.42-0.46 heights from the top on render-person, 0.53 on vtest.avi's hand
marks) and kept through re-acquisitions (whose quicker fits can start off); the scale follows the box's
height from each run's first frame on, with ``root_box_scale_sigma`` (log scale) at full confidence. The
box's bottom leaves out the person's cast shadow where the clip's background model is given
(:mod:`._shadow`). A box wider than a walker's (:data:`MAX_ASPECT` of its height) has taken in something
beside the person (a blob merged with a sign or a passer-by: 0.15-0.24 heights off in x on the vtest.avi
crop): its centre's x is uncertain by half the excess width more (1 sd, added in quadrature). The
measurement is fused with the fit's constant-velocity prediction as a Kalman update of the root's position
and scale (:meth:`RootMeasure.prior`): the fit's prior holds both terms; the fit starts at the fused pose
only where the prediction and the measurement disagree beyond their errors (the innovation outside its 99
% ellipse: the flow fit has failed), else at the prediction (moving a good prediction's start by the box's
sway cost render-person treading scenes their walker: on him in 0.51 of the frames against 0.90).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...body import Pose
from .._options import FitOptions
from ..frame._solver import Prior
from ._shadow import ShadowFreeBoxes
from ._trunk import TrunkColumns

if TYPE_CHECKING:
    from ...people import PersonTrack
    from ..foreground import Silhouettes

__all__ = ["BoxRoot", "RootMeasure", "box_root"]

#: a cue confidence below this is not a measurement (the box is not seen nor predicted there)
_MIN_CONFIDENCE = 0.05
#: the innovation (prediction minus measurement, in its sd) beyond which the fit starts at the fused pose:
#: the 99 % point of a chi-square with 2 degrees of freedom (x, y), sqrt(9.21)
GATE_SD = 3.03
#: a walker's box is at most this wide for its height (a step of ~0.45 heights plus a foot; the vtest.avi
#: walker's boxes: 95 % under 0.48, the widest 0.61); a wider box has taken in something beside them
MAX_ASPECT = 0.6
#: the pelvis's x offset from the box's centre (box heights) by the body (``root_box_body_x``): a walker's
#: box is symmetric about the pelvis over a stride (render-person, CMU 16_15 seeds 0-2, at the
#: initialisation frame: -0.03..+0.02; vtest.avi's hand marks: mean -0.006, sd 0.035)
BODY_OFFSET_X = 0.0
#: the pelvis's offset from the box's centre (box heights; x, y) that a body can have, ((x, y) low, high),
#: where ``root_box_body_bounds`` holds a learnt offset to it: the hip joint is 0.47-0.53 of the stature
#: below the head's top (the greater trochanter 0.52-0.53 of it above the floor: Drillis & Contini), y
#: -0.03..+0.03, widened by the box's edges (hair, soles: 0.02) and a camera above the walker (vtest.avi:
#: +0.015 learnt, +0.053 by the hand marks; render-person truth -0.014..-0.019); x: over a stride within
#: -0.031..+0.020 at the render-person starts, learnt +0.013 on vtest.avi (automatic starts: up to 0.09)
BODY_OFFSET_RANGE = ((-0.05, -0.05), (0.05, 0.07))


@dataclass(frozen=True)
class RootMeasure:
    """The pelvis measured at ``position`` (working px) with ``sigma_px`` (x, y), and the pose's scale
    at ``scale`` with ``sigma_log`` (log scale)."""

    position: np.ndarray
    sigma_px: np.ndarray
    scale: float
    sigma_log: float

    def prior(self, pred: Pose, sigma: np.ndarray, neutral_sigma: float | None = None) -> tuple[Pose, Prior]:
        """The prediction ``pred`` (prior deviations ``sigma``, update units) corrected by this
        measurement: the fit's start (the fused pose where the innovation is beyond :data:`GATE_SD`, else
        ``pred``) and the prior around the fused pose, whose precision adds both terms (the ankles'
        pull to neutral ``neutral_sigma`` as :class:`Prior`'s)."""
        s = float(pred.scale)
        lam = 1.0 / np.asarray(sigma, dtype=float) ** 2
        # the precision of the measured position in update units (px / scale)
        lam_xy = (s / np.asarray(self.sigma_px, dtype=float)) ** 2
        lam_s = 1.0 / self.sigma_log ** 2
        gain_xy, gain_s = lam_xy / (lam[:2] + lam_xy), lam_s / (lam[2] + lam_s)
        pos = np.asarray(pred.position, dtype=float)
        fused = pos + gain_xy * (self.position - pos)
        scale = s * math.exp(gain_s * math.log(self.scale / s))
        pose = Pose(position=fused, scale=scale, rotation=pred.rotation, angles=pred.angles,
                    facing=pred.facing, yaw=pred.yaw)
        fused_sigma = np.array(sigma, dtype=float)
        fused_sigma[:2] = 1.0 / np.sqrt(lam[:2] + lam_xy)
        fused_sigma[2] = 1.0 / math.sqrt(lam[2] + lam_s)
        innovation = (self.position - pos) / np.hypot(s * np.asarray(sigma[:2], dtype=float), self.sigma_px)
        start = pose if float(np.hypot(*innovation)) > GATE_SD else pred
        return start, Prior(pose, fused_sigma, neutral_sigma=neutral_sigma)


class BoxRoot:
    """Root measurements of one tracking run from a person's boxes.

    ``box_at(u)``: ``(box (4,) input px, cue confidence)`` at run frame ``u``, or None where the person
    is not seen; ``factor``: working px per input px; ``aspect``: the widest box, for its height, that is
    the person alone.
    """

    def __init__(self, box_at: Callable[[int], tuple[np.ndarray, float] | None], factor: float,
                 sigma: float, scale_sigma: float, aspect: float = MAX_ASPECT,
                 first_offset: bool = True,
                 centre_x: Callable[[int, np.ndarray], float | None] | None = None,
                 body_x: bool = False, body_bounds: bool = False) -> None:
        self.box_at, self.factor, self.aspect = box_at, factor, aspect
        self.first_offset, self.centre_x, self.body_x = first_offset, centre_x, body_x
        self.body_bounds = body_bounds
        self.sigma, self.scale_sigma = sigma, scale_sigma
        self._offset: np.ndarray | None = None
        self._height = self._scale = math.nan
        self._measuring = False  # the current run started on a box
        self._last: tuple[int, RootMeasure | None] = (-1, None)  # (run frame, the measurement made there)

    def start(self, frame: int, pose: Pose) -> None:
        """A run starts at ``frame`` with ``pose``: the scale per box height is measured there, and the
        pelvis's offset in the box at the first run that starts on a box (the initialisation's pose: a
        re-acquisition's quicker fit right after a loss can start a body part off, and its offset would
        hold the whole run there); no measurement where the person's box is not there."""
        self._measuring = False
        seen = self.box_at(frame)
        if seen is None or seen[1] < _MIN_CONFIDENCE:
            return
        h = float(seen[0][3] - seen[0][1]) * self.factor
        if not h > 0:
            return
        if self._offset is None or not self.first_offset:
            centre = self._centre(frame, seen[0])
            self._offset = (np.asarray(pose.position, dtype=float) - centre) / h
            if self.body_x:
                self._offset[0] = BODY_OFFSET_X
            if self.body_bounds:
                self._offset = np.clip(self._offset, BODY_OFFSET_RANGE[0], BODY_OFFSET_RANGE[1])
        self._height, self._scale = h, float(pose.scale)
        self._measuring = True

    def _centre(self, frame: int, box: np.ndarray) -> np.ndarray:
        """The box's centre (working px) at run frame ``frame`` of ``box`` (input px); its x the
        person's trunk column where ``centre_x`` measures one (:class:`._trunk.TrunkColumns`)."""
        x = None if self.centre_x is None else self.centre_x(frame, box)
        cx = 0.5 * (box[0] + box[2]) if x is None else x
        return np.array([cx, 0.5 * (box[1] + box[3])]) * self.factor

    def at(self, frame: int) -> RootMeasure | None:
        """The measurement at run frame ``frame``, or None (no box there, or the run's start had none)."""
        self._last = (frame, None)
        if self._offset is None or not self._measuring:
            return None
        seen = self.box_at(frame)
        if seen is None or seen[1] < _MIN_CONFIDENCE:
            return None
        box, conf = seen[0] * self.factor, float(seen[1])
        h = float(box[3] - box[1])
        if not h > 0:
            return None
        centre = self._centre(frame, seen[0])
        weak = 1.0 / math.sqrt(min(conf, 1.0))
        sd = np.full(2, self.sigma * h * weak)
        excess = float(box[2] - box[0]) - self.aspect * h  # wider than the person: something merged in
        if excess > 0:
            sd[0] = math.hypot(sd[0], 0.5 * excess)
        m = RootMeasure(centre + self._offset * h, sd, self._scale * h / self._height,
                        self.scale_sigma * weak)
        self._last = (frame, m)
        return m

    def measured(self, frame: int) -> RootMeasure | None:
        """The measurement :meth:`at` last made, where it was for run frame ``frame`` (else None)."""
        return self._last[1] if self._last[0] == frame else None


def box_root(opts: FitOptions, person: PersonTrack | None, factor: float, first: int = 0,
             step: int = 1, silhouettes: Callable[[], Silhouettes] | None = None) -> BoxRoot | None:
    """The root measurement of a run whose frame ``u`` is the clip's ``first + step * u`` (None without a
    chosen person, or with ``root_box_sigma`` 0: off). With the clip's background model
    (``silhouettes``) and ``root_box_shadow``, each box's bottom is moved up to the feet where a cast
    shadow lies under them (:class:`._shadow.ShadowFreeBoxes`)."""
    if person is None or not opts.root_box_sigma > 0:
        return None
    f0 = int(person.frames[0]) if person.frames.size else 0
    shadow = silhouettes is not None and opts.root_box_shadow
    refine = (ShadowFreeBoxes(silhouettes, factor, sides=opts.root_box_shadow_sides)
              if silhouettes is not None and shadow else None)
    trunk = TrunkColumns(silhouettes, factor) if silhouettes is not None and opts.root_box_trunk else None

    def box_at(u: int) -> tuple[np.ndarray, float] | None:
        frame = first + step * u
        i = frame - f0  # (a person track's frames are consecutive)
        if not 0 <= i < person.frames.size:
            return None
        box = np.asarray(person.boxes[i], dtype=float)
        return (box if refine is None else refine(frame, box)), float(person.confidence[i])

    def centre_x(u: int, box: np.ndarray) -> float | None:
        return None if trunk is None else trunk(first + step * u, box)

    return BoxRoot(box_at, factor, opts.root_box_sigma, opts.root_box_scale_sigma,
                   first_offset=opts.root_box_first_offset, centre_x=centre_x, body_x=opts.root_box_body_x,
                   body_bounds=opts.root_box_body_bounds)
