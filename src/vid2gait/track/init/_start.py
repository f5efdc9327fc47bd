"""The initial pose of a track: given keypoints, or the automatic initialisation and its calibration
passes, and the body's thickness."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ...body import Pose, Skeleton
from ...conventions import KEYPOINT_NAMES
from ...errors import InputShapeError, TrackingError
from ...keypoints import Keypoints, read_keypoints

if TYPE_CHECKING:
    from ...people import PersonTrack
    from .._options import InitOptions
    from ..foreground import Silhouettes
    from ..prepare import Clip
    from ._passes import TrackPass
    from ._scene import PersonGuide

__all__ = ["resolve_init", "auto_keypoints", "fitted_keypoints", "calibrated_keypoints", "measured_thickness",
           "in_background", "trunk_on_foreground"]

logger = logging.getLogger(__name__)

#: the calibration fits the model's outline to the foreground's: where less than this share of the
#: initial trunk's axis is foreground, the silhouette is not the person's (a person walking on the spot is
#: part of the clip's background: render-person's walk on the spot 0.0-0.44 at frame 0, seeds 0-3; walking
#: across 0.88-1.0 in every frame) and the passes would pull the model onto what is left, the legs
MIN_TRUNK_ON_FOREGROUND = 0.6
_TRUNK_AXIS = (KEYPOINT_NAMES.index("pelvis"), KEYPOINT_NAMES.index("neck"))
_AXIS_SAMPLES = 25  # points sampled along the trunk's axis, pelvis to neck


def resolve_init(init: Keypoints | str | os.PathLike | None, clip: Clip) -> Keypoints | None:
    """The init keypoints (input pixels), read and checked against the clip; None for automatic."""
    w, h = clip.frame_size
    if init is None:
        return None
    if isinstance(init, str | os.PathLike):
        kp = read_keypoints(init, frame_size=(w, h))
    elif isinstance(init, Keypoints):
        kp = init
        kp.check_inside(w, h, source="init keypoints")
    else:
        raise TypeError(f"init must be Keypoints, a keypoints JSON path or None; got {type(init).__name__}")
    if not 0 <= kp.frame < clip.frames.shape[0]:
        raise InputShapeError(
            f"init keypoints are for frame {kp.frame} but the clip has {clip.frames.shape[0]} frames")
    return Keypoints(kp.points * 1.0, frame=kp.frame, facing=kp.facing)


def auto_keypoints(frames: np.ndarray, factor: float, offset: int = 0,
                   guide: PersonGuide | None = None) -> Keypoints:
    """The automatic initialisation on ``frames`` (the clip from frame ``offset`` on), its keypoints
    times ``factor`` and its frame counted from the clip's start; ``guide``: on the chosen person
    (frames counted from ``offset``)."""
    try:
        from ._auto import fit_auto_init
    except ImportError as exc:
        raise TrackingError("no init keypoints given and automatic initialisation is not available "
                            f"({exc}); pass init=KEYPOINTS") from exc
    kp = fit_auto_init(frames, guide=guide).keypoints
    return Keypoints(kp.points * factor, frame=kp.frame + offset, facing=kp.facing)


def fitted_keypoints(kp: Keypoints, opts: InitOptions, person: PersonTrack | None
                     ) -> tuple[Keypoints, dict, bool]:
    """Given keypoints (working pixels) fitted robustly (:func:`._keypoint_fit.robust_keypoint_fit`)
    where ``opts.robust_keypoints``, with the facing ``opts.keypoint_facing`` asks for (``'motion'``: the
    ``person``'s travel where it shows one, else :func:`._keypoint_fit.facing_from_pose`), a report, and
    whether to calibrate them on tracking passes (``opts.calibrate_keypoints``; None: where the fit found
    them noisy, not the skeleton's own)."""
    from ._keypoint_fit import facing_from_pose, robust_keypoint_fit

    facing, report = kp.facing, {"facing": kp.facing, "facing_from": "given"}
    if opts.keypoint_facing == "motion":
        if person is not None and person.facing in ("left", "right"):
            facing, report = person.facing, {"facing": person.facing, "facing_from": "travel"}
        else:
            facing, costs = facing_from_pose(kp)
            report = {"facing": facing, "facing_from": "pose"} | costs
        if facing != kp.facing:
            logger.info("init keypoints face %s but the person's %s says %s: tracking %s", kp.facing,
                        report["facing_from"], facing, facing)
    calibrate = opts.calibrate_keypoints
    if not opts.robust_keypoints:
        return Keypoints(kp.points, frame=kp.frame, facing=facing), report, bool(calibrate)
    fit = robust_keypoint_fit(kp, facing=facing)
    report |= fit.summary()
    logger.info("init keypoints fitted: %s", report)
    return fit.keypoints, report, (not fit.exact) if calibrate is None else calibrate


def calibrated_keypoints(kp: Keypoints, silhouettes: Callable[[], Silhouettes],
                         track: Callable[[Keypoints, int], TrackPass], window: int, still: str = ""
                         ) -> tuple[Keypoints, list[dict]]:
    """Self-calibrated automatic-initialisation keypoints (working pixels) and each pass's summary
    (:func:`._passes.refine_auto_init`; ``track``: one pass of the tracker's inner run over ``window``
    frames). A failed fit keeps the keypoints as they are; so does a person part of the background
    (``still``: why, as :func:`in_background` says; else measured here): the passes would fit the model's
    outline to the silhouette of their moving parts alone."""
    from ._passes import refine_auto_init

    try:
        sil = silhouettes()
        still = still or in_background(sil, kp, None)
        if still:
            raise ValueError(f"{still}: the person is part of the clip's background")
        return refine_auto_init(kp, sil, track, window=window)
    except (ValueError, TrackingError) as exc:
        logger.info("automatic initialisation not refined: %s", exc)
        return kp, [{"failed": str(exc)}]


def in_background(silhouettes: Silhouettes, kp: Keypoints, person: PersonTrack | None) -> str:
    """Why the person at ``kp`` (working pixels) is part of the clip's background, "" where not: the
    person finder measured no travel (``facing`` 'none': under 0.3 heights over their track; walking on
    the spot or standing, their still parts are in its median), or less than
    :data:`MIN_TRUNK_ON_FOREGROUND` of the initial trunk's axis is on the clip's foreground."""
    if person is not None and person.facing == "none":
        return f"the person does not travel ({person.travel_heights:.2f} heights over their track)"
    on = trunk_on_foreground(silhouettes.mask(kp.frame), kp)
    if on < MIN_TRUNK_ON_FOREGROUND:
        return (f"the initial trunk is off the foreground ("
                f"{on:.2f} of its axis, {MIN_TRUNK_ON_FOREGROUND} needed)")
    return ""


def trunk_on_foreground(mask: np.ndarray, kp: Keypoints) -> float:
    """The share of the trunk's axis (pelvis to neck of ``kp``, working pixels) on the foreground ``mask``
    (points outside the frame count as off it)."""
    pts = np.round(np.linspace(kp.points[_TRUNK_AXIS[0]], kp.points[_TRUNK_AXIS[1]], _AXIS_SAMPLES))
    x, y = pts[:, 0].astype(int), pts[:, 1].astype(int)
    inside = (x >= 0) & (x < mask.shape[1]) & (y >= 0) & (y < mask.shape[0])
    return float(np.sum(mask[y[inside], x[inside]]) / _AXIS_SAMPLES)


def measured_thickness(silhouettes: Callable[[], Silhouettes], skeleton: Skeleton, pose: Pose,
                       frame: int) -> tuple[float, dict]:
    """The body's thickness factor fitted to the initialisation frame's silhouette (1 where none fits;
    :func:`._passes.measure_thickness`)."""
    from ._passes import measure_thickness

    try:
        factor, report = measure_thickness(silhouettes(), skeleton, pose, frame)
    except Exception as exc:  # noqa: BLE001 - a best-effort measure: the default thickness serves
        logger.info("body thickness not measured: %s", exc)
        return 1.0, {"failed": str(exc)}
    return (1.0 if factor is None else factor), report
