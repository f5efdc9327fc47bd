"""Calibration passes of an automatic initialisation, and the body's thickness from one silhouette.

:func:`refine_auto_init` alternates short tracking passes (a callable: the tracker's inner run) with
:func:`._calibrate.calibrate_init`; :func:`measure_thickness` fits the capsule radii to the
initialisation frame's silhouette where no calibration measured them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...body import Pose, Skeleton
from ...keypoints import Keypoints
from ._calibrate import calibrate_init
from ._unseen_arms import place_unseen_arms

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["TrackPass", "refine_auto_init", "measure_thickness"]

_MAX_PASSES = 4  # tracking-and-calibration passes at most
# a correction under these ends the passes: joint angles, yaw (radians), pelvis offset (px)
_SMALL_ANGLE, _SMALL_YAW, _SMALL_SHIFT = math.radians(0.1), math.radians(0.5), 0.05
#: the calibration's rms may grow by this factor in a pass before its correction is undone
_WORSE = 1.2


@dataclass(frozen=True, eq=False)
class TrackPass:
    """What one tracking pass returns to :func:`refine_auto_init`: the skeleton, the joint angles (n, 8),
    which of them were measured (n, 8), the root (n, 4, working pixels), the yaw (radians), the facing."""

    skeleton: Skeleton
    angles: np.ndarray
    known: np.ndarray
    root: np.ndarray
    yaw: float
    facing: str


def refine_auto_init(
    kp: Keypoints,
    silhouettes: Silhouettes,
    track: Callable[[Keypoints, int], TrackPass],
    *,
    window: int,
    max_passes: int = _MAX_PASSES,
) -> tuple[Keypoints, list[dict]]:
    """Refine automatic-initialisation keypoints by alternating short tracking passes and calibration.

    Each pass tracks ``window`` frames from the initialisation frame with the current keypoints, fits
    the correction (:func:`calibrate_init`) and moves the keypoints to the corrected pose. Passes stop
    when the correction is negligible (under 0.1 deg per joint, 0.5 deg of yaw and 0.05 px), after
    ``max_passes``, or when the tracked poses fit the silhouettes clearly worse (robust RMS up by 20 %)
    than in the pass before (the previous keypoints are then kept). An arm the last kept pass left
    uncorrected (seen in too few frames) that the initialisation frame's silhouette shows hidden is
    then moved out of sight (:func:`place_unseen_arms`; its report in that pass's ``"unseen_arms"``).

    Parameters
    ----------
    kp : Keypoints
        The automatic initialisation (working pixels).
    silhouettes : Silhouettes
    track : callable(keypoints, last_frame) -> TrackPass
        Tracks frames ``kp.frame .. last_frame`` from ``keypoints`` (working pixels).
    window : int
        Frames tracked per pass (about one and a half strides).
    max_passes : int
        Passes at most.

    Returns
    -------
    keypoints : Keypoints
        The refined keypoints (working pixels).
    passes : list of dict
        :meth:`Calibration.summary` of every pass.
    """
    passes: list[dict] = []
    best_rms = math.inf
    previous = kp
    for _ in range(max_passes):
        t0 = time.perf_counter()
        tp = track(kp, kp.frame + window)
        skeleton = tp.skeleton
        t_track = time.perf_counter() - t0
        cal = calibrate_init(silhouettes, skeleton, tp.angles, tp.root, facing=tp.facing, yaw=tp.yaw,
                             init_frame=kp.frame, known=tp.known)
        summary = cal.summary() | {"track_seconds": round(t_track, 3)}
        if cal.rms_before > _WORSE * best_rms:  # the last correction made the tracking clearly worse: undo it
            summary["kept"] = False
            passes.append(summary)
            kp = previous
            break
        best_rms = cal.rms_before
        previous = kp
        kp = Keypoints(skeleton.keypoints_at(cal.pose), frame=kp.frame, facing=kp.facing)
        summary["kept"] = True
        passes.append(summary)
        c = cal.correction
        if (np.abs(c[4:12]).max() < _SMALL_ANGLE and abs(c[21]) < _SMALL_YAW
                and np.abs(c[:2]).max() < _SMALL_SHIFT):
            break
    kept = [p for p in passes if p["kept"]]
    if kept and kept[-1]["fixed_joints"]:  # arms the calibration could not correct: hidden at the start?
        skeleton, pose = Skeleton.from_keypoints(kp)
        moved, report = place_unseen_arms(silhouettes, skeleton, pose, kp.frame, kept[-1]["fixed_joints"],
                                          thickness=kept[-1]["thickness_ratio"], pad=kept[-1]["edge_pad_px"])
        kept[-1]["unseen_arms"] = report
        if moved is not pose:
            kp = Keypoints(skeleton.keypoints_at(moved), frame=kp.frame, facing=kp.facing)
    return kp, passes


_THICKNESS_GRID = np.exp(np.linspace(math.log(0.5), math.log(2.0), 29))  # factors tried (5 % steps)
_THICKNESS_MAX_MISFIT = 0.25  # the best fit may disagree with the silhouette on this share of it


def measure_thickness(silhouettes: Silhouettes, skeleton: Skeleton, pose: Pose, frame: int
                      ) -> tuple[float | None, dict]:
    """The factor on every capsule radius but the head's that best fits one frame's silhouette.

    The skeleton at ``pose`` (working pixels) is rendered (:func:`vid2gait.body._support.rasterise`,
    the tracker's support maps) with each factor of a 5 % grid from 0.5 to 2 and compared with the
    foreground blob nearest the pelvis: the factor with the fewest pixels where the two disagree.
    ``None`` where there is no blob or where even the best factor leaves more than a quarter of the
    silhouette's area in disagreement (the silhouette is not the person's: shadows, a background
    model that holds the person, clutter).

    Returns
    -------
    factor : float or None
    report : dict
        The factor, the disagreement at it and at 1 (pixels), and the silhouette's area.
    """
    from ...body._support import rasterise

    blob = silhouettes.person(int(frame), pose.position)
    if blob is None:
        return None, {"failed": "no foreground blob near the pelvis"}
    target = blob.mask
    misfit = np.array([np.count_nonzero((rasterise(skeleton.thickened(f), pose, target.shape)[0] >= 0)
                                        ^ target) for f in _THICKNESS_GRID])
    best = int(np.argmin(misfit))
    area = int(np.count_nonzero(target))
    at_one = int(misfit[int(np.argmin(np.abs(_THICKNESS_GRID - 1.0)))])
    report: dict = {"factor": round(float(_THICKNESS_GRID[best]), 4), "misfit_px": int(misfit[best]),
                    "misfit_at_1_px": at_one, "silhouette_px": area}
    if area == 0 or misfit[best] > _THICKNESS_MAX_MISFIT * area:
        report["failed"] = "the silhouette does not fit the skeleton"
        return None, report
    return float(_THICKNESS_GRID[best]), report
