"""The frame loop: initialise a run at a frame, fit frame after frame, and on a loss re-acquire.

Per frame (:class:`..frame.FrameStep`): the pyramid (built ahead), the fit, the store, the loss rule;
a frame that is not lost teaches the run its noise, keyframe points and previous-frame references.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...body import Pose, Skeleton
from ...conventions import KEYPOINT_NAMES
from ...keypoints import Keypoints
from .._options import TrackOptions
from ..frame._points import Pyramid
from ..frame._search import limb_support
from ..frame._silhouette import keeps_silhouette
from ..frame._state import TrackState, with_ankles
from ..frame._step import FrameStep
from ..init._widths import fitted_widths
from ._ahead import MasksAhead, Pyramids
from ._buffers import TrackBuffers
from ._loss import LossRule
from ._rootbox import BoxRoot

__all__ = ["FrameLoop", "RunOutcome"]

logger = logging.getLogger(__name__)

_TRUNK = [KEYPOINT_NAMES.index("pelvis"), KEYPOINT_NAMES.index("head")]


@dataclass(eq=False)
class RunOutcome:
    """What the frame loop leaves besides the buffers: the last run's skeleton, yaw and facing, the
    initialisation frame, the number of re-initialisations and the seconds per stage."""

    skeleton: Skeleton | None = None
    yaw: float = 0.0
    facing: str | None = None
    start: int = 0
    reinit: int = 0
    stages: dict[str, float] = field(default_factory=lambda: {"pyramid": 0.0})


@dataclass(eq=False)
class FrameLoop:
    """Tracks ``grey`` (working frames) into ``buffers`` from an initialisation on.

    ``reacquire(t)``: keypoints (working pixels) to restart from at or after frame ``t``, or None (the
    seam where a detector of the person can take over); ``guessed_start``: the initialisation's hidden
    limbs were placed by guess (automatic initialisation: they count as hidden at its frame).
    """

    grey: Sequence[np.ndarray]
    buffers: TrackBuffers
    options: TrackOptions
    factor: float
    thickness: float
    loss: LossRule
    pyramids: Pyramids
    masks: MasksAhead | None = None
    reacquire: Callable[[int], Keypoints | None] | None = None
    guessed_start: bool = False
    progress: Callable[[int, int], None] | None = None
    flow: object = None
    # the clip's background per level (the fit's layers, the silhouette rows)
    background: list[np.ndarray] | None = None
    # ... the same for judging the fit (given where FitOptions.likelihood_reliability is on)
    scene: list[np.ndarray] | None = None
    root_box: BoxRoot | None = None  # the person's box as a measurement of the root (issue 13)

    def __post_init__(self) -> None:
        self._scene_checked = False  # the first run decides whether the background can judge the clip
        self._silhouette_checked = self._silhouette_off = False  # ... and whether it gives the silhouette

    def run(self, kp: Keypoints) -> RunOutcome:
        """Track from ``kp`` (working pixels) to the end of the clip, re-acquiring after each loss."""
        out = RunOutcome(facing=kp.facing, start=kp.frame)
        n = len(self.grey)
        t = kp.frame
        while t < n:
            lost_at, u = self._run_from(kp, t, out)
            if lost_at is None:
                break
            self.buffers.forget(lost_at, u)
            logger.info("track lost at frame %d", lost_at)
            t = u + 1
            if self.reacquire is None or t >= n - 1:
                break
            found = self.reacquire(t)
            if found is None:
                break
            kp = found
            out.reinit += 1
            t = kp.frame
        return out

    def _start(self, kp: Keypoints, t: int, out: RunOutcome) -> tuple[TrackState, Pose, Pyramid, np.ndarray]:
        """A new run at frame ``t``: the skeleton and pose of ``kp``, the template and its references."""
        skeleton, pose = Skeleton.from_keypoints(kp)
        if self.thickness != 1.0:
            skeleton = skeleton.thickened(self.thickness)
        pyr = self.pyramids.get(t, None)
        if self.options.fit.fit_widths:  # issue 14: per-segment widths fitted to the person
            skeleton = fitted_widths(skeleton, pose, pyr.levels[0])
        out.skeleton, out.yaw, out.facing = skeleton, pose.yaw, pose.facing
        if self.options.fit.ankles:  # issue 14: the feet turn (the output keeps the eight joints)
            skeleton, pose = with_ankles(skeleton, pose)
        h, w = self.grey[0].shape
        tr = TrackState(skeleton, pose, (h, w), self.options)
        tr.background = self.background if self.options.fit.layer_noise > 0.0 else None  # (the layers')
        if self.masks is not None:
            self.masks.ahead(t)
        vis = tr.visibility(pose)
        tr.fill_key(pyr, pose, vis)
        tr.keep_background(pyr, pose, vis)
        if self.scene is not None:  # (a re-acquired start may be off the person: the first run decides)
            tr.scene = self.scene
            fo = self.options.fit
            sigma = fo.evidence_noise * max(tr.noise, fo.evidence_min_noise)
            if not tr.keep_scene(pyr, pose, vis, sigma, check=not self._scene_checked):
                self.scene = None
            self._scene_checked = True
        self._keep_silhouette(tr, pyr, pose, vis)
        tr.set_prev(pyr, pose, vis)
        self.buffers.store(t, pose, skeleton, self.factor, 1.0, 0.0)
        return tr, pose, pyr, vis

    def _keep_silhouette(self, tr: TrackState, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> None:
        """The silhouette rows' background for run ``tr`` (``FitOptions.silhouette_weight``), where the
        clip's first run starts on the person by it (a re-acquired start may be off the person)."""
        if self.background is None or self.options.fit.silhouette_weight <= 0.0 or self._silhouette_off:
            return
        tr.silhouette = self.background
        if not self._silhouette_checked and not keeps_silhouette(tr, pyr, pose, vis):
            tr.silhouette, self._silhouette_off = None, True
        self._silhouette_checked = True

    def _run_from(self, kp: Keypoints, t: int, out: RunOutcome) -> tuple[int | None, int]:
        """One run from frame ``t`` until the end or a loss: (the first lost frame or None, last frame)."""
        n, buf = len(self.grey), self.buffers
        tr, prev, pyr, vis = self._start(kp, t, out)
        step = FrameStep(tr, self.options, self.flow)
        if self.root_box is not None:
            self.root_box.start(t, prev)
        prev2: Pose | None = None
        hidden = limb_support(tr, vis) < self.options.fit.freeze_support
        hidden_before = hidden
        if self.guessed_start or t != out.start:
            buf.hidden[t] = hidden  # an automatic fit's limb hidden at its frame was placed by guess
        self.loss.reset()
        lost_at, u = None, t
        self._progress(t + 1, n)
        for u in range(t + 1, n):
            tp = time.perf_counter()
            # the pyramid of frame u - 1 is done with (its intensities are sampled): its buffers go to
            # frame u + 1's, built while frame u is fitted (the time here: waiting for frame u's)
            pyr = self.pyramids.get(u, pyr)
            if self.masks is not None:
                self.masks.ahead(u)
            out.stages["pyramid"] += time.perf_counter() - tp
            if tr.silhouette is not None and self.masks is not None:  # (the silhouette rows' foreground)
                tr.silhouette_mask = self.masks(u)
            if self.root_box is not None:
                step.root_measure = self.root_box.at(u)
            fit = step(pyr, self.grey[u - 1], self.grey[u], prev, prev2, hidden, hidden_before)
            buf.hidden[u] = fit.hidden
            if logger.isEnabledFor(logging.DEBUG):
                logger.debug("frame %d: conf %.2f frozen %s bad %s search %s angles %s", u, fit.confidence,
                             fit.frozen.astype(int), fit.limb_bad.astype(int),
                             np.round(fit.search_gain or [], 2), np.round(np.degrees(fit.pose.angles), 1))
            buf.store(u, fit.pose, tr.sk, self.factor, fit.confidence, fit.rms)
            pelvis = None
            if self.loss.uses_pelvis:  # (only a rule that knows the person looks at where the model is)
                pelvis = buf.keypoints[u, _TRUNK]  # the pelvis and the head (input px, as stored)
            lost_at = self.loss.lost_from(u, fit.confidence, pelvis)
            if lost_at is not None:
                break
            step.learn(pyr, fit, first=u == t + 1)
            hidden_before, hidden = hidden, buf.hidden[u]
            prev2, prev = prev, fit.pose
            self._progress(u + 1, n)
        for k, v in tr.stage_s.items():
            out.stages[k] = out.stages.get(k, 0.0) + v
        return lost_at, u

    def _progress(self, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(done, total)
