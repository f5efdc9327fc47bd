"""`track_video`: articulated tracking of one person, frame by frame (Bregler & Malik 1998).

It reads as its stages: validate -> prepare (clip, interlace, working scale) -> initialise (keypoints
or automatic, calibration, thickness, channel) -> run (the frame loop) -> post-process (the ordered
post stages) -> assemble. The stages live in the subpackages; ``docs/tracker.md`` has the diagram.
"""

from __future__ import annotations

import logging
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..body import Skeleton
from ..conventions import JOINT_NAMES
from ..errors import TrackingWarning
from ..evaluate._plausibility import judge_gait
from ..keypoints import Keypoints
from ..series import AngleSeries
from ._info import PartClock, TrackInfo
from ._options import TrackOptions
from ._result import TrackResult
from ._shared import LIMBS, reported_yaw, warn_lost
from .foreground import background_levels, silhouettes_once
from .init import auto_keypoints, calibrated_keypoints, fitted_keypoints, measured_thickness, resolve_init
from .init._person import find_person, person_guide, person_summary
from .init._start import in_background
from .post import Tracked, post_stages
from .post._person import blank_limbs_off_person, blank_off_person
from .prepare import channel_to_track, load_clip, opened_clip, person_height, working_frames, working_height
from .run import FrameLoop, MasksAhead, Pyramids, RunOutcome, TrackBuffers, prefetch_enabled
from .run._person import loss_rule, reacquirer, track_backward, tracks_backward
from .run._rootbox import box_root

if TYPE_CHECKING:
    from ..people import People, PersonTrack
    from ..video import Video
    from .foreground import Silhouettes
    from .init._passes import TrackPass
    from .prepare import Clip

__all__ = ["track_video", "TrackOptions"]

logger = logging.getLogger(__name__)


def track_video(video_or_frames: str | os.PathLike | Video | np.ndarray, *,
                init: Keypoints | str | os.PathLike | None = None, options: TrackOptions | None = None,
                progress: Callable[[int, int], None] | None = None, fps: float | None = None,
                working_height: int | None = None, pyramid_levels: int | None = None,
                flow_init: bool | None = None, estimate_yaw: bool | None = None,
                lost_threshold: float | None = None, reacquire: bool | None = None,
                fill_hidden: bool | None = None, refine_init: bool | None = None,
                thickness: float | None = None, min_person_height: float | None = None,
                deinterlace: bool | None = None, silhouette_check: bool | None = None,
                person: str | int | None = None) -> TrackResult:
    """Track the joint angles of one walking or running person through a clip.

    Parameters
    ----------
    video_or_frames : path-like, vid2gait.video.Video, or ndarray of shape (n_frames, H, W[, 3])
        The clip (BGR or grey uint8 frames; a path is streamed, :func:`vid2gait.video.stream_video`).
    init : Keypoints, path-like or None
        The initial pose (keypoints JSON of docs/conventions.md, input pixels) at its ``frame``; tracking runs
        forward from that frame, and back to the first frame where enough frames precede it
        (``InitOptions.backward``, :func:`.run._person.tracks_backward`; else they are reported lost).
        ``None``: automatic initialisation, self-calibrated on short tracking passes (``refine_init``).
    options : TrackOptions, optional
        Every tuning value (:class:`TrackOptions`); each keyword below that is given (not None)
        overrides its field.
    progress : callable(done, total), optional
        Called after every frame.
    fps : float, optional
        Frame rate for array input (default 30).
    working_height, min_person_height : int, float
        Frames are tracked at ``working_height`` rows (default 240), or more where the person is less
        than ``min_person_height`` (default 140) px tall there; angles do not depend on it, keypoints
        and root are reported in input pixels.
    pyramid_levels, flow_init, estimate_yaw : int, bool, bool
        :class:`FitOptions` (2 levels; start from DIS flow; also track the yaw).
    lost_threshold, reacquire : float, bool
        Confidence below which (for 3 frames in a row) the track is lost (0.35); re-initialise
        automatically after a loss (True).
    fill_hidden : bool, default True
        Bridge a hidden (or misfit) limb's gaps between tracked frames (validated bridges only; counts
        in ``info["hidden_frames"]``, ranges in ``info["hidden_ranges"]``); hidden frames not bridged
        are reported unknown (NaN angles and distal keypoints; ``info["unobserved_frames"]``).
    refine_init, thickness : bool, float or None
        Calibrate an automatic initialisation (True); the factor on the capsule radii (None: measured,
        applied where at least 1.3).
    deinterlace : bool or None
        Track an interlaced clip field by field (None: where combing is detected; ``info["interlaced"]``).
    person : str or int, default 'walker'
        Whom to track where the clip holds several people (:mod:`vid2gait.people`): ``'walker'``,
        ``'largest'``, an index into ``find_people``'s tracks, or ``'x,y@frame'``; with init keypoints,
        the person at their pelvis. The initialisation and re-acquisition stay on that person, frames
        whose pelvis leaves the person's box are reported unknown (``info["person"]``); person finding
        is off with ``options.init.person = None``.
    silhouette_check : bool, default True
        Report the limbs that misfit the clip's foreground silhouettes unknown, where the background
        model explains the clip (``info["silhouette_check"]``).

    Returns
    -------
    TrackResult
        Angles (radians, NaN where lost) with confidence, root (input pixels) and facing; keypoints of
        the fitted skeleton; RMS residuals; lost flags; timing; ``info`` (:meth:`TrackInfo.to_dict`),
        with ``info["verdict"]``: whether the angles are a human gait at all
        (:func:`vid2gait.evaluate.judge_gait`: ok, suspect or failed, with the reasons).

    Raises
    ------
    VideoReadError
        If a path cannot be read.
    InputShapeError
        If the frames are not a stack of images of one size, or init keypoints lie outside the frame.
    SequenceTooShortError
        If the clip has fewer than 2 frames.
    TrackingError
        If there is no init and automatic initialisation is unavailable or finds nobody.
    ValueError
        If an option is out of range.

    Warns
    -----
    TrackingWarning
        Once, when some frames after the initialisation were lost.

    Notes
    -----
    The measurements behind every default are in ``docs/tracker.md``.
    """
    given = {"working_height": working_height, "pyramid_levels": pyramid_levels, "flow_init": flow_init,
             "estimate_yaw": estimate_yaw, "lost_threshold": lost_threshold, "reacquire": reacquire,
             "fill_hidden": fill_hidden, "refine_init": refine_init, "thickness": thickness,
             "min_person_height": min_person_height, "deinterlace": deinterlace,
             "silhouette_check": silhouette_check,
             "person": None if person is None else str(person)}
    opts = (options or TrackOptions()).overridden(**given)
    opts.validate()
    with opened_clip(video_or_frames) as clip_input:  # a path streamed, its spool removed when done
        result = _run_clip(clip_input, init, fps, opts, progress, interlace=True).result
    result.info["verdict"] = judge_gait(result.angles).to_dict()
    return result


@dataclass(eq=False)
class _Run:
    """The inner run's result and its typed report (the calibration passes read the latter)."""

    result: TrackResult
    info: TrackInfo | None


def _run_clip(video_or_frames: str | os.PathLike | Video | np.ndarray,
              init: Keypoints | str | os.PathLike | None, fps: float | None, opts: TrackOptions,
              progress: Callable[[int, int], None] | None, *, interlace: bool = False) -> _Run:
    """The tracker on one clip with ``opts`` (validated): prepare, initialise, run, post-process,
    assemble (``interlace``: an interlaced clip is tracked on its fields, by this on each)."""
    t0, clock = time.perf_counter(), PartClock()
    clip = load_clip(video_or_frames, fps=fps)
    kp = resolve_init(init, clip)
    if interlace and opts.prepare.deinterlace is not False:
        res = _interlaced(clip, kp, opts, progress)
        if res is not None:
            return _Run(res, None)
    prep = _prepare(clip, kp, opts, clock)
    start = _initialise(clip, prep, opts, clock)
    t_init = time.perf_counter()
    tracked, outcome, threaded = clock.timed("frame loop", _track_frames)(clip, prep, start, opts, progress,
                                                                          clock)
    for stage in post_stages(replace(opts.post, silhouette_check=tracked.masks is not None)):
        with clock.part(f"post {type(stage).__name__}"):
            stage(tracked)
    if prep.person is not None and not prep.still and opts.post.limbs_off_person:  # (after the stages)
        tracked.report["person"]["off_person_limbs"] = blank_limbs_off_person(  # type: ignore[index]
            tracked.buffers, prep.person, opts.loss.off_person_share, opts.post.misfit_confidence)
    warn_lost(tracked.buffers.lost, outcome.start)
    info = TrackInfo(
        source=clip.source, init=prep.method, init_frame=outcome.start, reinit=outcome.reinit,
        skeleton=outcome.skeleton, yaw=outcome.yaw, working_height=prep.working_height,
        person_height_px=prep.person_px, working_factor=prep.factor, pyramid_levels=opts.fit.pyramid_levels,
        flow_init=opts.fit.flow_init, hidden_frames=tracked.report.pop("hidden_frames"),
        hidden_filled=tracked.report.pop("hidden_filled"),
        unobserved_frames=tracked.report.pop("unobserved_frames"), hidden=tracked.buffers.hidden,
        grey=start.grey_info, thickness=start.thickness, version=_version(),
        thickness_fit=start.thickness_fit, init_refinement=start.refinement, report=tracked.report)
    return _Run(_assemble(clip, tracked, outcome, info, threaded, t0, t_init, clock), info)


@dataclass(eq=False)
class _Prepared:
    """The clip made ready: the initial keypoints (working pixels) and how they were found, the person's
    height (input pixels), the working height, frames and factor, and the foreground masks (lazily)."""

    kp: Keypoints
    method: str
    person_px: float
    working_height: int
    grey: list[np.ndarray]
    factor: float
    silhouettes: Callable[[], Silhouettes]
    people: People | None = None
    person: PersonTrack | None = None
    still: str = ""  # why the person is part of the clip's background ("" if not): no box judges them


@dataclass(eq=False)
class _Initial:
    """The initialisation: keypoints (working pixels, calibrated), thickness and the grey frames of the
    chosen channel, with what the calibration, the thickness fit and the channel choice reported."""

    kp: Keypoints
    thickness: float
    grey: list[np.ndarray]
    grey_info: dict
    thickness_fit: dict | None
    refinement: list[dict] | None


def _prepare(clip: Clip, kp: Keypoints | None, opts: TrackOptions, clock: PartClock) -> _Prepared:
    """The initial keypoints (automatic where none are given) and the working scale they call for."""
    method = "keypoints" if kp is not None else "auto"
    people, person = clock.timed("people", find_person)(clip, kp, opts.init.person)
    if kp is None:
        kp = clock.timed("auto init", auto_keypoints)(clip.frames, 1.0, guide=person_guide(person))
    person_px = person_height(kp)
    p = opts.prepare
    wh = working_height(p.working_height, clip.frames.shape[1], person_px, p.min_person_height,
                        p.max_working_height)
    grey, factor = clock.timed("working frames", working_frames)(clip, wh)
    h, w = grey[0].shape
    kp = Keypoints(kp.points * factor, frame=kp.frame, facing=kp.facing)
    masks = clock.timed("background model", silhouettes_once(clip.frames, (w, h)))
    still = in_background(masks(), kp, person) if person is not None else ""
    return _Prepared(kp, method, person_px, wh, grey, factor, masks, people, person, still)


def _initialise(clip: Clip, prep: _Prepared, opts: TrackOptions, clock: PartClock) -> _Initial:
    """Calibrate an automatic initialisation, choose the thickness, and the grey channel to track."""
    kp, refinement, calibrate = prep.kp, None, prep.method == "auto"
    if not calibrate and opts.init.refine_init:  # given keypoints, maybe a few pixels off (issue 14)
        kp, kp_fit, calibrate = clock.timed("keypoint fit", fitted_keypoints)(kp, opts.init, prep.person)
        refinement = [kp_fit] if calibrate else None
    if opts.init.refine_init and calibrate:
        window = max(int(round(opts.init.pass_seconds * float(clip.fps))), opts.init.min_pass_frames)
        track = clock.timed("calibration passes", _pass_tracker(clip, prep.factor, prep.working_height, opts))
        kp, passes = clock.timed("calibration fit", calibrated_keypoints)(kp, prep.silhouettes, track, window,
                                                                    prep.still)
        refinement = (refinement or []) + passes
    skeleton0, pose0 = Skeleton.from_keypoints(kp)
    thickness, thickness_fit = opts.init.thickness, None
    if thickness is None:
        kept = [q for q in refinement or [] if q.get("kept")]
        if kept:
            measured = float(kept[-1]["thickness_ratio"])
        else:
            measured, thickness_fit = measured_thickness(prep.silhouettes, skeleton0, pose0, kp.frame)
        thickness = measured if measured >= opts.init.thicker else 1.0
    grey, grey_info = clock.timed("channel", channel_to_track)(
        clip, prep.grey, prep.working_height, skeleton0.thickened(thickness), pose0, kp.frame)
    return _Initial(kp, thickness, grey, grey_info, thickness_fit, refinement)


def _interlaced(clip: Clip, kp: Keypoints | None, opts: TrackOptions,
                progress: Callable[[int, int], None] | None) -> TrackResult | None:
    """The clip tracked field by field where it is interlaced (or ``deinterlace=True``), else None."""
    from .prepare import detect_interlaced, track_interlaced

    found, score = (True, math.nan) if opts.prepare.deinterlace else detect_interlaced(clip.frames)
    if not found:
        return None
    logger.info("interlaced video (combing score %.2f): tracking its fields", score)

    def on_fields(fields, init, fps, options, progress):
        return _run_clip(fields, init, fps, options, progress).result

    res = track_interlaced(clip.frames, clip.fps, kp, on_fields, options=opts, progress=progress, score=score)
    res.info["source"] = clip.source
    return res


def _pass_tracker(clip: Clip, factor: float, wh: int, opts: TrackOptions
                  ) -> Callable[[Keypoints, int], TrackPass]:
    """One calibration pass: the inner run on the clip up to a frame from keypoints (working pixels), at
    this working height, with the default thickness (the calibration measures the body's against it),
    no re-acquisition, silhouette check or leg fit (they measure the flow fit); a hidden limb's frames
    place it but do not inform it."""
    from .init._passes import TrackPass

    pass_opts = replace(opts, prepare=replace(opts.prepare, working_height=wh, min_person_height=0.0),
                        init=replace(opts.init, refine_init=False, thickness=1.0, person=None,
                                     backward=False), loss=replace(opts.loss, reacquire=False),
                        post=replace(opts.post, silhouette_check=False, leg_fit=False))

    def track(points: Keypoints, last: int) -> TrackPass:
        part = clip.frames[:min(last, len(clip.frames) - 1) + 1]
        given = Keypoints(points.points / factor, frame=points.frame, facing=points.facing)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrackingWarning)  # a lost pass is measured by its fit
            run = _run_clip(part, given, clip.fps, pass_opts, None)
        res, info = run.result, run.info
        assert info is not None and info.skeleton is not None  # (a progressive run always reports both)
        root = np.array(res.angles.root, dtype=float)  # the tracker always reports the root
        root[:, [0, 1, 3]] *= factor
        known = np.ones(res.angles.values.shape, dtype=bool)
        for i, (j1, j2, _) in enumerate(LIMBS):
            known[np.ix_(info.hidden[:, i], np.array([j1, j2]))] = False
        return TrackPass(info.skeleton, res.angles.values, known, root, reported_yaw(info.yaw),
                         str(res.angles.facing))

    return track


def _track_frames(clip: Clip, prep: _Prepared, start: _Initial, opts: TrackOptions,
                  progress: Callable[[int, int], None] | None, clock: PartClock
                  ) -> tuple[Tracked, RunOutcome, bool]:
    """The frame loop over the working frames (one OpenCV thread: per-frame calls on frames this small
    run faster so), with the pyramids and the check's masks built ahead (``clock``: its parts timed)."""
    import cv2

    grey, kp, factor, thickness = start.grey, start.kp, prep.factor, start.thickness
    silhouettes = prep.silhouettes
    n, (h, w) = len(grey), grey[0].shape
    buffers = TrackBuffers.empty(n)
    pyramids = Pyramids(grey, opts.fit.pyramid_levels, threaded=prefetch_enabled(opts.prefetch))
    masks: MasksAhead | None = None
    report: dict[str, object] = {}
    if opts.post.silhouette_check:
        try:
            ahead = pyramids.threaded and n * h * w / 8 <= opts.post.masks_ahead_bytes
            masks = MasksAhead(silhouettes(), ahead)
        except Exception as exc:  # noqa: BLE001 - a best-effort check: the track stands without it
            logger.info("silhouette check not possible: %s", exc)
            report["silhouette_check"] = {"applies": False, "reason": f"failed: {exc}"}
    flow = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST) if opts.fit.flow_init else None  # type: ignore[attr-defined]
    person, boxed = prep.person, (None if prep.still else prep.person)  # (boxes that bound the person)
    again = clock.timed("reacquire", reacquirer(clip.frames, factor, person)) if opts.loss.reacquire else None
    fo = opts.fit  # the clip's background, once, for the fit's layers and for judging the fit
    layers, judged = fo.layer_noise > 0.0 or fo.silhouette_weight > 0.0, fo.likelihood_reliability
    levels = (clock.timed("background levels", background_levels)(grey, fo.pyramid_levels) if layers or judged
              else None)
    background, scene = (levels if layers else None), (levels if judged else None)
    root = box_root(opts.fit, boxed, factor, silhouettes=silhouettes)
    loop = FrameLoop(grey, buffers, opts, factor=factor, thickness=thickness, pyramids=pyramids,
                     loss=loss_rule(opts, boxed, root=root, factor=factor), masks=masks, root_box=root,
                     guessed_start=prep.method == "auto", progress=progress, flow=flow, reacquire=again,
                     background=background, scene=scene)
    n_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        outcome = loop.run(kp)
        if tracks_backward(opts, kp.frame, clip.fps):
            report["backward_frames"] = clock.timed("backward", track_backward)(
                grey, buffers, kp, opts, boxed, prep.factor, thickness, prep.method == "auto", flow,
                background, scene, silhouettes)
    finally:
        pyramids.close()
        cv2.setNumThreads(n_threads)
        if masks is not None:
            masks.close()  # (the masks computed ahead stay available)
    off = blank_off_person(buffers, boxed, opts.loss.off_person_share) if boxed is not None else 0
    report["person"] = person_summary(prep.people, person, off, prep.still)
    tracked = Tracked(buffers, clip.frames, outcome.skeleton, thickness, outcome.yaw,
                      outcome.facing or kp.facing, factor, silhouettes, masks=masks, report=report,
                      fps=clip.fps, start=outcome.start, guessed_start=prep.method == "auto",
                      person=prep.person)
    return tracked, outcome, pyramids.threaded


def _assemble(clip: Clip, tracked: Tracked, outcome: RunOutcome, info: TrackInfo, threaded: bool, t0: float,
              t_init: float, clock: PartClock) -> TrackResult:
    """The result: the buffers as an :class:`AngleSeries` and arrays, ``info`` and the timing (with clock)."""
    b, end = tracked.buffers, time.perf_counter()
    tracked_n = max(len(b.lost) - outcome.start, 1)
    series = AngleSeries(values=b.angles, fps=clip.fps, joint_names=JOINT_NAMES, confidence=b.confidence,
                         root=b.root, facing=tracked.facing)
    stages, track_s = outcome.stages, end - t_init - tracked.check_seconds
    stages["other"] = max(track_s - sum(v for k, v in stages.items() if "part of" not in k), 0.0)
    timing = {"seconds": end - t0, "fps": tracked_n / max(end - t0, 1e-9), "init_seconds": t_init - t0,
              "track_fps": tracked_n / max(track_s, 1e-9),
              "stages_ms": {k: 1000.0 * v / tracked_n for k, v in stages.items()},
              "pyramid_prefetch": threaded} | clock.timing(tracked_n)
    if tracked.masks is not None and "silhouette_check" in tracked.report:
        timing["check_seconds"] = tracked.check_seconds
    return TrackResult(angles=series, keypoints=b.keypoints, residuals=b.residuals, lost=b.lost,
                       frame_size=clip.frame_size, timing=timing, info=info.to_dict())


def _version() -> str:
    from .. import __version__

    return __version__
