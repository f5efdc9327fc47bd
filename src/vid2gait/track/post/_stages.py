"""What is done to the track after the frame loop, as an ordered list of stages.

Each stage takes the :class:`Tracked` clip (buffers, the run's skeleton and scale, the report) and
changes it in place: :class:`BridgeHidden` (bridge a hidden limb's gaps, :func:`._fill.fill_hidden`),
:class:`BlankUnbridged` (what stays held is reported unknown), :class:`CheckSilhouettes` (limbs that misfit
the foreground reported unknown), :class:`SwapLegs` (near/far leg swaps at crossings and a mirrored facing
undone, :mod:`._legswap`; first, so that the others see the legs as relabelled). :func:`post_stages` lists
the default ones for the options; with ``leg_fit`` the legs are re-fitted last (:class:`._legstage.FitLegs`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ...body import Skeleton
from ...body._skeleton import _DISTAL
from ...conventions import JOINT_NAMES
from .._options import PostOptions
from .._shared import LIMBS, json_scalar, limb_names, reported_yaw
from ..run._buffers import TrackBuffers
from ._fill import fill_hidden
from ._swapstage import SwapLegs

if TYPE_CHECKING:
    from ...people import PersonTrack
    from ..foreground import Silhouettes

__all__ = ["Tracked", "PostStage", "BridgeHidden", "BlankUnbridged", "CheckSilhouettes", "post_stages",
           "blank_limb", "SwapLegs"]

logger = logging.getLogger(__name__)

#: a frame whose every limb the silhouette check reports unknown keeps this share of its confidence: its
#: root is still measured (the pelvis and head on the person's box, the trunk judged on the foreground),
#: only no angle is (vtest.avi with the box's root: the pelvis on her in 87 % of the hand-marked frames,
#: 52 % had such frames gone to confidence 0)
ROOT_ONLY_CONFIDENCE = 0.05


@dataclass(eq=False)
class Tracked:
    """A clip after the frame loop: its buffers, the input frames, the last run's skeleton (as tracked),
    thickness, yaw and facing, the working factor, and what the post stages report."""

    buffers: TrackBuffers
    frames: np.ndarray
    skeleton: Skeleton | None
    thickness: float
    yaw: float
    facing: str
    factor: float
    silhouettes: Callable[[], Silhouettes]
    masks: Callable[[int], np.ndarray] | None = None
    held: np.ndarray | None = None
    report: dict = field(default_factory=dict)
    check_seconds: float = 0.0
    fps: float | None = None  # the clip's frame rate (the leg-swap stage's prior is in rad/s)
    start: int = 0  # the initialising frame
    guessed_start: bool = False  # its keypoints guessed (automatic), not given: their labels too
    person: PersonTrack | None = None  # the chosen person (the leg fit reads the foreground in its box)


class PostStage(Protocol):
    """One post-processing stage (changes ``tracked`` in place)."""

    def __call__(self, tracked: Tracked) -> None: ...


def blank_limb(angles: np.ndarray, keyp: np.ndarray, m: np.ndarray, j1: int, j2: int) -> None:
    """Report a limb (joints ``j1`` proximal, ``j2``) unknown in the frames ``m``, in place: NaN angles
    and NaN keypoints below its proximal joint (elbow and wrist, or knee and ankle)."""
    angles[m, j1] = np.nan
    angles[m, j2] = np.nan
    for k in _DISTAL[JOINT_NAMES[j1]]:
        keyp[m, k] = np.nan


class BridgeHidden:
    """A hidden limb's gaps between tracked frames bridged (validated bridges only), where ``enabled``."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled

    def __call__(self, tracked: Tracked) -> None:
        b = tracked.buffers
        tracked.held = b.angles.copy()
        counts = fill_hidden(b.angles, b.hidden, b.lost) if self.enabled else [0] * len(LIMBS)
        tracked.report["hidden_frames"] = counts
        tracked.report["hidden_filled"] = bool(self.enabled)


class BlankUnbridged:
    """The frames where a limb was hidden (or misfit) and not bridged reported unknown: the angles the
    tracker still holds there were never measured nor bridged (NaN angles and distal keypoints)."""

    def __call__(self, tracked: Tracked) -> None:
        b = tracked.buffers
        held = b.angles if tracked.held is None else tracked.held
        counts = []
        for i, (j1, j2, _) in enumerate(LIMBS):
            m = (b.hidden[:, i] & ~b.lost & (b.angles[:, j1] == held[:, j1])
                 & (b.angles[:, j2] == held[:, j2]))
            blank_limb(b.angles, b.keypoints, m, j1, j2)
            counts.append(int(m.sum()))
        tracked.report["unobserved_frames"] = counts


class CheckSilhouettes:
    """Limbs whose capsules misfit the clip's foreground silhouettes reported unknown
    (:func:`._silcheck.limb_misfit`); each takes ``misfit_confidence`` off its frame's confidence, down to
    :data:`ROOT_ONLY_CONFIDENCE`."""

    def __init__(self, misfit_confidence: float, region: float = 1.0, shadows: bool = True) -> None:
        self.misfit_confidence = misfit_confidence
        self.region, self.shadows = region, shadows  # PostOptions.silhouette_region, silhouette_shadows

    def __call__(self, tracked: Tracked) -> None:
        from ._silcheck import TrackedPoses, limb_misfit

        t0 = time.perf_counter()
        b = tracked.buffers
        poses = None
        if tracked.skeleton is not None:
            # the skeleton as tracked: already thickened by the run (thickening it again drew the capsules
            # thickness**2 as thick as the body's)
            poses = TrackedPoses.build(tracked.skeleton, b.angles, b.root, b.lost, facing=tracked.facing,
                                       yaw=reported_yaw(tracked.yaw), factor=tracked.factor)
        try:
            chk = limb_misfit(tracked.frames, poses, silhouettes=tracked.silhouettes(), masks=tracked.masks,
                              region=self.region, shadows=self.shadows)
        except Exception as exc:  # noqa: BLE001 - a best-effort check: the track stands without it
            logger.info("silhouette check failed: %s", exc)
            tracked.report["silhouette_check"] = {"applies": False, "reason": f"failed: {exc}"}
            tracked.check_seconds = time.perf_counter() - t0
            return
        counts = self._blank(tracked, chk) if chk.applies else {}
        tracked.report["silhouette_check"] = {
            "applies": bool(chk.applies), "reason": chk.reason, "misfit_frames": counts,
            "stats": {k: json_scalar(v) for k, v in chk.stats.items()}, "seconds": round(chk.seconds, 3)}
        tracked.check_seconds = time.perf_counter() - t0

    def _blank(self, tracked: Tracked, chk) -> dict[str, int]:
        b = tracked.buffers
        values, keypoints = np.array(b.angles), np.array(b.keypoints)
        n_blanked = np.zeros(len(values))
        counts: dict[str, int] = {}
        for i, ((j1, j2, _), name) in enumerate(zip(LIMBS, limb_names())):
            m = chk.misfit[:, i] & np.isfinite(values[:, j1])
            n_blanked += m
            blank_limb(values, keypoints, m, j1, j2)
            counts[name] = int(m.sum())
        if any(counts.values()):
            logger.info("silhouette check: limbs reported unknown where they misfit (%s)", counts)
            b.angles, b.keypoints = values, keypoints
            keep = np.maximum(1.0 - self.misfit_confidence * n_blanked, ROOT_ONLY_CONFIDENCE)
            b.confidence = np.asarray(b.confidence, dtype=float) * keep
        return counts


def post_stages(options: PostOptions) -> list[PostStage]:
    """The default post stages, in order, for ``options`` (the silhouette check last, where on)."""
    stages: list[PostStage] = [SwapLegs.of(options)] if options.leg_swaps else []
    stages += [BridgeHidden(options.fill_hidden), BlankUnbridged()]
    if options.silhouette_check:
        stages.append(CheckSilhouettes(options.misfit_confidence, options.silhouette_region,
                                       options.silhouette_shadows))
    if options.leg_fit:  # (last: its legs are judged by their own margins, not the check's)
        from ._legstage import FitLegs

        stages.append(FitLegs.of(options))
    return stages
