"""`track_video`: articulated tracking of one person, frame by frame (Bregler & Malik 1998)."""

from __future__ import annotations

import logging
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from ..body import Pose, Skeleton
from ..body._skeleton import _DISTAL
from ..conventions import JOINT_NAMES, KEYPOINT_NAMES
from ..errors import InputShapeError, TrackingError, TrackingWarning
from ..keypoints import Keypoints, read_keypoints
from ..series import AngleSeries
from ._result import TrackResult
from .frame._points import Pyramid
from .frame._search import LIMBS, limb_support
from .frame._solver import Prior, apply_update, pose_difference
from .frame._state import TrackOptions, TrackState
from .post._fill import fill_hidden as _fill_hidden
from .prepare._clip import Clip, load_clip, working_frames

if TYPE_CHECKING:
    from .init._calibrate import Silhouettes

__all__ = ["track_video", "TrackOptions"]

logger = logging.getLogger(__name__)


def _resolve_init(init, clip, factor: float) -> Keypoints | None:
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
    return Keypoints(kp.points * factor, frame=kp.frame, facing=kp.facing)


def _person_height(kp: Keypoints) -> float:
    """The vertical extent of the keypoints (their pixels; NaN when fewer than two are known)."""
    y = kp.points[:, 1]
    y = y[np.isfinite(y)]
    return float(y.max() - y.min()) if len(y) >= 2 else math.nan


#: the tallest working frame that a small person makes the tracker use (rows; see min_person_height)
_MAX_WORKING_HEIGHT = 720


def _working_height(base: int, rows: int, person_px: float, min_person: float) -> int:
    """``base``, or the rows at which a person ``person_px`` tall (input pixels, ``rows`` high frames)
    is ``min_person`` tall, up to ``2 * rows`` and :data:`_MAX_WORKING_HEIGHT` (never below ``base``)."""
    if min_person <= 0 or not math.isfinite(person_px) or person_px <= 0:
        return base
    if person_px * base / rows >= min_person:
        return base
    need = math.ceil(rows * min_person / person_px)
    return int(max(base, min(need, 2 * rows, _MAX_WORKING_HEIGHT)))


def _auto_init(frames: np.ndarray, factor: float, offset: int = 0) -> Keypoints:
    try:
        from .init._auto import auto_init
    except ImportError as exc:
        raise TrackingError("no init keypoints given and automatic initialisation is not available "
                            f"({exc}); pass init=KEYPOINTS") from exc
    kp = auto_init(frames)
    return Keypoints(kp.points * factor, frame=kp.frame + offset, facing=kp.facing)


def _refine_auto_init(frames: np.ndarray, kp: Keypoints, factor: float,
                      silhouettes: Callable[[], Silhouettes], options: dict) -> tuple[Keypoints, list[dict]]:
    """Self-calibrated automatic-initialisation keypoints (working pixels) and each pass's summary.

    Each pass tracks about 1.5 s of video from the initialisation frame (:func:`track_video` on that
    part of the clip, no re-acquisition; a hidden limb's frames place it but do not inform its
    correction) and fits one correction to its silhouettes
    (:func:`vid2gait.track._calibrate.refine_auto_init`). A failed fit keeps the keypoints as they are.
    """
    from .init._calibrate import TrackPass, refine_auto_init

    def track(points: Keypoints, last: int) -> TrackPass:
        part = frames[:min(last, len(frames) - 1) + 1]
        given = Keypoints(points.points / factor, frame=points.frame, facing=points.facing)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrackingWarning)  # a lost pass is measured by its fit
            # the default thickness: the calibration measures the body's against it
            res = track_video(part, init=given, reacquire=False, refine_init=False, thickness=1.0, **options)
        root = np.array(res.angles.root, dtype=float)  # the tracker always reports the root
        root[:, [0, 1, 3]] *= factor
        known = np.ones(res.angles.values.shape, dtype=bool)
        for (j1, j2, _), name in zip(LIMBS, res.info["hidden_ranges"]):
            for a, b in res.info["hidden_ranges"][name]:
                known[a:b + 1, [j1, j2]] = False
        return (Skeleton.from_dict(res.info["skeleton"]), res.angles.values, known, root,
                math.radians(res.info["yaw_deg"]), str(res.angles.facing))

    window = max(int(round(1.5 * float(options["fps"]))), 20)
    try:
        return refine_auto_init(kp, silhouettes(), track, window=window)
    except (ValueError, TrackingError) as exc:
        logger.info("automatic initialisation not refined: %s", exc)
        return kp, [{"failed": str(exc)}]


def _measured_thickness(silhouettes: Callable[[], Silhouettes], skeleton: Skeleton, pose: Pose,
                        frame: int) -> tuple[float, dict]:
    """The body's thickness factor fitted to the initialisation frame's silhouette (1 where none fits;
    :func:`vid2gait.track._calibrate.measure_thickness`)."""
    from .init._calibrate import measure_thickness

    try:
        factor, report = measure_thickness(silhouettes(), skeleton, pose, frame)
    except Exception as exc:  # noqa: BLE001 - a best-effort measure: the default thickness serves
        logger.info("body thickness not measured: %s", exc)
        return 1.0, {"failed": str(exc)}
    return (1.0 if factor is None else factor), report


def _grey_to_track(clip: Clip, grey: list[np.ndarray], working_height: int, skeleton: Skeleton, pose: Pose,
                   frame: int) -> tuple[list[np.ndarray], dict]:
    """The grey frames to track: luminance (``grey``), or the colour channel that shows the body's
    edges best at the initialisation pose (:mod:`vid2gait.track._colour`); and what was chosen."""
    import cv2

    from ..body._support import rasterise
    from .prepare._channel import CHANNELS, choose_projection, edge_scores

    frames = clip.frames
    if frames.ndim != 4 or frames.shape[3] < 3:
        return grey, {"projection": "luminance", "edge_scores": {}}
    h, w = grey[0].shape
    f = np.ascontiguousarray(frames[frame][:, :, :3])
    if f.shape[:2] != (h, w):
        f = cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA if h < f.shape[0] else cv2.INTER_CUBIC)
    labels, _, _ = rasterise(skeleton, pose, (h, w))
    scores = edge_scores(f, labels)
    name = choose_projection(scores)
    if name != "luminance":
        logger.info("tracking the %s channel (weakest body segment's edges %.0f vs %.0f in luminance)",
                    name, scores[name], scores["luminance"])
        channel = Clip(np.ascontiguousarray(frames[..., CHANNELS[name]]), clip.fps, clip.source)
        grey, _ = working_frames(channel, working_height)
    return grey, {"projection": name, "edge_scores": {k: round(v, 1) for k, v in scores.items()}}


def _blank_unbridged(angles: np.ndarray, keyp: np.ndarray, held: np.ndarray, frozen: np.ndarray,
                     lost: np.ndarray) -> list[int]:
    """NaN for the frames where a limb was hidden (or misfit) and not bridged between tracked frames.

    The tracker holds a hidden limb's angles; values it still holds after :func:`fill_hidden` were never
    measured nor bridged (for example an arm hidden behind the trunk until the end of the clip), so
    they are reported as unknown: NaN angles, and NaN for the limb's two distal keypoints.
    Returns the number of such frames per limb (:data:`LIMBS` order).
    """
    counts = []
    for i, (j1, j2, _) in enumerate(LIMBS):
        m = frozen[:, i] & ~lost & (angles[:, j1] == held[:, j1]) & (angles[:, j2] == held[:, j2])
        _blank_limb(angles, keyp, m, j1, j2)
        counts.append(int(m.sum()))
    return counts


def _blank_limb(angles: np.ndarray, keyp: np.ndarray, m: np.ndarray, j1: int, j2: int) -> None:
    """Report a limb (joints ``j1`` proximal, ``j2``) unknown in the frames ``m``, in place: NaN angles
    and NaN keypoints below its proximal joint (elbow and wrist, or knee and ankle)."""
    angles[m, j1] = np.nan
    angles[m, j2] = np.nan
    for k in _DISTAL[JOINT_NAMES[j1]]:
        keyp[m, k] = np.nan


#: a measured thickness below this factor is not applied (:func:`track_video`'s ``thickness``)
_THICKER = 1.3

#: prior standard deviations of the frame-to-frame update around the prediction (Prior's units)
_PRIOR_SIGMA = np.r_[0.3, 0.3, 0.05, 0.1, 0.1, 0.3, np.full(8, math.radians(20.0))]


def _prefetch(option: bool | None) -> bool:
    """Whether to build pyramids ahead on a worker thread (:attr:`TrackOptions.prefetch`)."""
    if os.environ.get("VID2GAIT_NO_PREFETCH"):
        return False
    if option is not None:
        return option
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return cores >= 2
    return load < cores - 0.5


class _Pyramids:
    """The frames' pyramids, the next frame's built on a worker thread while the current one is fitted.

    OpenCV releases the GIL, so on two cores the pyramid (blur, reduction, gradients: ~0.4 ms of the
    ~8 ms per frame at 320x240) overlaps the fit. Two sets of buffers alternate: the pyramid of the
    frame before the current one is done with (its intensities were sampled) when the next is started.
    """

    def __init__(self, grey: Sequence[np.ndarray], levels: int, *, threaded: bool = True) -> None:
        self.grey, self.levels, self.threaded = grey, levels, threaded
        self._pool = (ThreadPoolExecutor(max_workers=1, thread_name_prefix="vid2gait-pyramid")
                      if threaded else None)
        self._next: tuple[int, Future] | None = None

    def get(self, u: int, done: Pyramid | None) -> Pyramid:
        """The pyramid of frame ``u``; ``done`` (a pyramid no longer used, or None) lends its buffers to
        the next frame's, which is started before this returns (it must not be used afterwards)."""
        if self._next is not None and self._next[0] == u:
            pyr = self._next[1].result()
        else:
            if self._next is not None:  # (a frame skipped by a re-initialisation: let it finish)
                self._next[1].result()
            pyr, done = Pyramid(self.grey[u], self.levels, reuse=done), None
        self._next = None
        if u + 1 < len(self.grey) and self._pool is not None:
            self._next = (u + 1, self._pool.submit(Pyramid, self.grey[u + 1], self.levels, reuse=done))
        return pyr

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)


class _MasksAhead:
    """The foreground masks of the silhouette check (:meth:`._calibrate.Silhouettes.foreground`),
    computed on a worker thread while the clip is tracked (kept as packed bits); a frame not computed
    ahead is computed when asked for. ``threaded=False``: always when asked for."""

    def __init__(self, silhouettes: Silhouettes, threaded: bool) -> None:
        self.sil = silhouettes
        self._pool = (ThreadPoolExecutor(max_workers=1, thread_name_prefix="vid2gait-masks")
                      if threaded else None)
        self._jobs: dict[int, Future] = {}

    def ahead(self, k: int) -> None:
        """Start frame ``k``'s mask (where threaded)."""
        if self._pool is not None and k not in self._jobs:
            self._jobs[k] = self._pool.submit(self._packed, k)

    def _packed(self, k: int) -> tuple[np.ndarray, tuple[int, int]]:
        m = self.sil.foreground(k)
        return np.packbits(m, axis=None), m.shape

    def __call__(self, k: int) -> np.ndarray:
        job = self._jobs.get(k)
        if job is None:
            return self.sil.foreground(k)
        bits, (h, w) = job.result()
        return np.unpackbits(bits, count=h * w).reshape(h, w).view(bool)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)


#: masks are computed ahead only where they take less memory than this (packed bits), bytes
_MASKS_AHEAD_BYTES = 128 * 2 ** 20


def _extrapolate(prev: Pose, prev2: Pose | None, *, frozen: np.ndarray | None = None,
                 damping: float = 0.8) -> Pose:
    """Constant-velocity prediction (damped); limbs flagged in ``frozen`` (4,) keep their angles."""
    if prev2 is None:
        return prev
    d = damping * pose_difference(prev, prev2)
    if frozen is not None:
        for hide, (j1, j2, _) in zip(frozen, LIMBS):
            if hide:
                d[6 + j1] = d[6 + j2] = 0.0
    return apply_update(prev, d)


def track_video(video_or_frames, *, init=None, working_height: int = 240, pyramid_levels: int = 2,
                progress: Callable[[int, int], None] | None = None, fps: float | None = None,
                flow_init: bool = False, estimate_yaw: bool = False,
                lost_threshold: float = 0.35, reacquire: bool = True,
                fill_hidden: bool = True, refine_init: bool = True,
                thickness: float | None = None, min_person_height: float = 140.0,
                deinterlace: bool | None = None, silhouette_check: bool = True) -> TrackResult:
    """Track the joint angles of one walking or running person through a clip.

    Parameters
    ----------
    video_or_frames : path-like, vid2gait.video.Video, or ndarray of shape (n_frames, H, W[, 3])
        The clip (BGR or grey uint8 frames; a path is read with :func:`vid2gait.video.read_video`).
    init : Keypoints, path-like or None
        The initial pose (keypoints JSON of DESIGN.md, input pixels) at its ``frame``; tracking runs
        forward from that frame and earlier frames are reported lost. ``None``: automatic
        initialisation (``vid2gait.track._autoinit.auto_init``).
    working_height : int, default 240
        Frames are tracked at this height (or taller, see ``min_person_height``): taller ones reduced,
        shorter ones enlarged (small limbs have too few pixels for the fit). Angles do not depend on it;
        keypoints and root positions are reported in input pixels.
    min_person_height : float, default 140
        Where the person (the vertical extent of the initialisation keypoints) would be shorter than
        this many pixels at ``working_height``, the frames are tracked taller, so that the person is
        this tall, up to twice the input height and at most 720 rows (0: never). A person half as
        tall a share of the frame as in a 320x240 rendering (160 px of 640x480), tracked at 240 rows
        (80 px): 2.1-8.9 deg RMSE worst joint over seeds 1-4, walk and run; at 420 rows (140 px)
        0.13-0.82 (``info["working_height"]``, ``info["person_height_px"]``). The clips of the
        accuracy tests show the person 157-168 px tall at 240 rows and are tracked at 240.
    pyramid_levels : int, default 2
        Levels of the coarse-to-fine Gaussian pyramid.
    progress : callable(done, total), optional
        Called after every frame.
    fps : float, optional
        Frame rate for array input (default 30).
    flow_init : bool, default False
        Start each frame from the chain's fit to OpenCV DIS flow (fast preset) instead of the
        constant-velocity prediction (measured less accurate on thin, fast limbs; off by default).
    estimate_yaw : bool, default False
        Also track the yaw (otherwise it stays at the value fitted at initialisation).
    lost_threshold : float, default 0.35
        Confidence below which (for 3 frames in a row) the track is declared lost.
    reacquire : bool, default True
        After a loss, re-initialise automatically when ``_autoinit`` is available.
    fill_hidden : bool, default True
        A limb hidden behind the body (under 25 % of its surface visible) or misfit keeps its angles
        while hidden; with ``fill_hidden`` gaps between tracked frames are then bridged from the
        contralateral limb's periodic template in the stride phase read off the legs (else the
        contralateral limb half a stride away, else a cubic spline), each bridge validated on held-out
        tracked frames of the limb first (:mod:`vid2gait.track._fill`; ranges in
        ``info["hidden_ranges"]``, counts in ``info["hidden_frames"]``). Hidden frames that are not
        bridged (at an end of the clip, no validated bridge, or ``fill_hidden=False``) are reported
        unknown: NaN angles for the limb and NaN for its distal keypoints (counts in
        ``info["unobserved_frames"]``), never a held guess.
    refine_init : bool, default True
        With automatic initialisation only: self-calibrate the initial pose before tracking the clip
        (:mod:`vid2gait.track._calibrate`). A silhouette fit of one frame leaves the pose ~1-2 deg
        off, and the tracker keeps that error; so a short pass (about 1.5 s of video from the
        initialisation frame) is tracked, one correction of the pelvis, lean, scale, yaw and joint
        angles is fitted to the silhouettes of ~23 of its frames (the capsules' outline on the
        foreground's boundary), and the initial pose moves by it; up to 4 passes, until the correction
        is negligible. This also recovers the yaw of an oblique view, which the side-view silhouette
        fit cannot see.
        Costs about 0.7-1 s per pass at 320x240 on 2 cores, whatever the clip's length (measured on a
        150-frame walk: 3 passes, 3.1 s -> 5.3 s in all; ``timing["init_seconds"]``); each pass's fit
        is in ``info["init_refinement"]``. Measured on 16 rendered clips (side views, clutter, noise,
        same shade, 640x480, yaw 30 deg): the RMSE after frame 30 falls from 0.3-7.7 deg to 0.06-0.65,
        within 1.0-1.6x of the keypoint initialisation.
    deinterlace : bool or None
        Interlaced video (each frame's even and odd rows from two fields 1/60 s apart; combing on
        everything that moves) is tracked field by field at twice the frame rate and reported per frame,
        each frame the mean of its two fields (:mod:`vid2gait.track._interlace`; ``info["interlaced"]``).
        None: where detected (the one-row to two-row comb energy of moving pixels above 1.2; 0.34-0.71
        on every progressive case of ``scripts/bench_track_robustness.py``, 1.9-2.0 interlaced); True:
        always; False: never. An interlaced run from keypoints 4.4-13.0 deg RMSE worst joint tracked as
        frames, 0.35-0.73 as fields (seeds 1-4); it costs twice the frames.
    silhouette_check : bool, default True
        After tracking, judge every limb of every frame against the clip's foreground silhouettes (a
        background model over the clip; :mod:`vid2gait.track._silcheck`): a limb whose capsules lie off
        the foreground, or that leaves the person's foreground uncovered (the ground under the feet, where
        the person's shadow falls, excepted), in two of three frames, is reported unknown there (NaN
        angles and distal keypoints; each such limb takes a quarter off the frame's confidence; counts in
        ``info["silhouette_check"]["misfit_frames"]``). Only where the background model explains the clip
        (a static camera; not a treadmill, a shaking camera on a textured background, clutter):
        ``info["silhouette_check"]["applies"]`` and ``"reason"`` say. Measured on the robustness bench
        (seeds 1-4, walk and run): at most 0.3 % of the limb-frames within 3 deg blanked on the clean
        cases, about 70 % of those more than 10 deg off caught on motion-blurred, interlaced, plain-limb
        and "footage" runs (misses: mostly the far limbs over the body). About 1-2 ms per 320x240 frame
        (``timing["check_seconds"]``; not in ``track_fps``).
    thickness : float or None
        Factor on every capsule radius of the skeleton but the head's: how much thicker the person's
        limbs and trunk are than the default skeleton's (``Skeleton.thickened``). ``None``: the one
        the automatic initialisation's calibration measured (its last kept pass; within 1 % on
        rendered clips of 0.6, 1.0 and 1.6), or with keypoints the one that fits the initialisation
        frame's silhouette (``_calibrate.measure_thickness``: 1.64, 1.05, 0.67 there; blur and a
        small figure widen the silhouette, 1.16 for a motion-blurred run and a 120-px walker of
        thickness 1), where it is at least 1.3, else 1. A skeleton thinner
        than the person misfits fast limbs: a run with limbs 1.6 times as thick, tracked at 1, 12.7
        deg RMSE worst joint (keypoint init), at the measured 1.64 0.41 deg (walk 0.88 -> 0.16); from
        automatic initialisation walk / run 0.96 / 3.78 -> 0.26 / 0.61 deg. Smaller measures are not
        applied: at 0.61 a thin-limbed walk went 1.23 -> 1.61 deg, at 1.01 a run 0.39 -> 0.62, at
        1.16 the 120-px walk 2.3 -> 47 (the default skeleton inside a thinner limb is tracked well);
        one much too thick is worse still (limbs 0.6 times as thick tracked at 1.6: 91 deg).

    Returns
    -------
    TrackResult
        Angles (radians, NaN where lost) with confidence, root (input pixels) and facing; keypoints of
        the fitted skeleton; RMS residuals; lost flags; timing; ``info["skeleton"]`` and
        ``info["yaw_deg"]``.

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

    Warns
    -----
    TrackingWarning
        Once, when some frames after the initialisation were lost.
    """
    import cv2

    t0 = time.perf_counter()
    if thickness is not None and not (math.isfinite(thickness) and 0.2 <= thickness <= 5.0):
        raise ValueError(f"thickness must be a factor between 0.2 and 5; got {thickness!r}")
    if working_height < 32:
        raise ValueError(f"working_height must be at least 32 pixels; got {working_height}")
    if pyramid_levels < 1:
        raise ValueError(f"pyramid_levels must be at least 1; got {pyramid_levels}")
    if not (math.isfinite(min_person_height) and min_person_height >= 0):
        raise ValueError(
            f"min_person_height must be a non-negative number of pixels; got {min_person_height!r}")
    clip = load_clip(video_or_frames, fps=fps)
    kp = _resolve_init(init, clip, 1.0)
    if deinterlace is not False:
        from .prepare._interlace import detect_interlaced, track_interlaced

        found, score = (True, math.nan) if deinterlace else detect_interlaced(clip.frames)
        if found:
            logger.info("interlaced video (combing score %.2f): tracking its fields", score)
            res = track_interlaced(
                clip.frames, clip.fps, kp, track_video, score=score, working_height=working_height,
                pyramid_levels=pyramid_levels, progress=progress, flow_init=flow_init,
                estimate_yaw=estimate_yaw, lost_threshold=lost_threshold, reacquire=reacquire,
                fill_hidden=fill_hidden, refine_init=refine_init, thickness=thickness,
                min_person_height=min_person_height, deinterlace=False, silhouette_check=silhouette_check)
            res.info["source"] = clip.source
            return res
    init_method = "keypoints"
    if kp is None:
        kp = _auto_init(clip.frames, 1.0)
        init_method = "auto"
    person_px = _person_height(kp)
    working_height = _working_height(working_height, clip.frames.shape[1], person_px, min_person_height)
    opts = TrackOptions(working_height=working_height, pyramid_levels=pyramid_levels, flow_init=flow_init,
                        estimate_yaw=estimate_yaw, lost_threshold=lost_threshold)
    grey, factor = working_frames(clip, working_height)
    n = len(grey)
    h, w = grey[0].shape
    kp = Keypoints(kp.points * factor, frame=kp.frame, facing=kp.facing)
    built: list[Silhouettes] = []

    def silhouettes() -> Silhouettes:
        """The clip's foreground masks at the working size (built once: calibration, thickness, check)."""
        if not built:
            from .init._calibrate import Silhouettes

            built.append(Silhouettes(clip.frames, (w, h)))
        return built[0]

    refinement: list[dict] | None = None
    if init_method == "auto" and refine_init:
        # the passes track at this working height (min_person_height=0: as it is)
        pass_options = {"working_height": working_height, "pyramid_levels": pyramid_levels,
                        "fps": clip.fps, "flow_init": flow_init, "estimate_yaw": estimate_yaw,
                        "lost_threshold": lost_threshold, "min_person_height": 0.0, "deinterlace": False,
                        "silhouette_check": False}
        kp, refinement = _refine_auto_init(clip.frames, kp, factor, silhouettes, pass_options)
    skeleton0, pose0 = Skeleton.from_keypoints(kp)
    thickness_report: dict | None = None
    if thickness is None:
        # the calibration's measure of the body's thickness (the last kept pass), or the init frame's
        # silhouette's, where it is clearly thicker than the default skeleton (see the docstring)
        kept = [p for p in refinement or [] if p.get("kept")]
        if kept:
            measured = float(kept[-1]["thickness_ratio"])
        else:
            measured, thickness_report = _measured_thickness(silhouettes, skeleton0, pose0, kp.frame)
        thickness = measured if measured >= _THICKER else 1.0
    grey, grey_info = _grey_to_track(clip, grey, working_height, skeleton0.thickened(thickness), pose0,
                                     kp.frame)
    t_init = time.perf_counter()
    angles = np.full((n, len(JOINT_NAMES)), np.nan)
    root = np.full((n, 4), np.nan)
    keyp = np.full((n, len(KEYPOINT_NAMES), 2), np.nan)
    resid = np.full(n, np.nan)
    conf = np.zeros(n)
    lost = np.ones(n, dtype=bool)
    frozen = np.zeros((n, 4), dtype=bool)
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST) if flow_init else None  # type: ignore[attr-defined]
    skeleton, yaw, facing = None, 0.0, kp.facing
    start = kp.frame
    n_reinit = 0
    stages: dict[str, float] = {"pyramid": 0.0}
    # per-frame OpenCV calls on frames this small run faster on one thread (measured 3-4 % per frame
    # on 2 cores; the same values): set for the tracking loop, restored after it
    n_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    pyramids = _Pyramids(grey, opts.pyramid_levels, threaded=_prefetch(opts.prefetch))
    masks: _MasksAhead | None = None
    check_failed = ""
    if silhouette_check:
        try:
            masks = _MasksAhead(silhouettes(), pyramids.threaded and n * h * w / 8 <= _MASKS_AHEAD_BYTES)
        except Exception as exc:  # noqa: BLE001 - a best-effort check: the track stands without it
            logger.info("silhouette check not possible: %s", exc)
            check_failed = f"failed: {exc}"
    try:
        t = start
        while t < n:
            skeleton, pose = Skeleton.from_keypoints(kp)
            if thickness != 1.0:
                skeleton = skeleton.thickened(thickness)
            yaw, facing = pose.yaw, pose.facing
            tr = TrackState(skeleton, pose, (h, w), opts)
            pyr = pyramids.get(t, None)
            if masks is not None:
                masks.ahead(t)
            vis = tr.visibility(pose)
            tr.fill_key(pyr, pose, vis)
            tr.set_prev(pyr, pose, vis)
            _store(t, pose, skeleton, factor, 1.0, 0.0, angles, root, keyp, resid, conf, lost)
            prev, prev2 = pose, None
            hidden = limb_support(tr, vis) < opts.freeze_support
            hidden_before = hidden
            if init_method == "auto" or t != start:
                # an automatic fit's limb hidden at its frame was placed by guess (nothing shows it)
                frozen[t] = hidden
            low = 0
            lost_at = None
            if progress is not None:
                progress(t + 1, n)
            for u in range(t + 1, n):
                tp = time.perf_counter()
                # the pyramid of frame u - 1 is done with (its intensities are sampled): its buffers go to
                # frame u + 1's, built while frame u is fitted (the time here: waiting for frame u's)
                pyr_u = pyr = pyramids.get(u, pyr)
                if masks is not None:
                    masks.ahead(u)
                stages["pyramid"] += time.perf_counter() - tp
                pred = _extrapolate(prev, prev2, frozen=hidden | hidden_before)
                prior = Prior(pred, _PRIOR_SIGMA)
                start_pose = pred
                if dis is not None:
                    flow = dis.calc(grey[u - 1], grey[u], None)
                    start_pose = tr.flow_start(flow, prev, pred, prior)
                pose, dg = tr.fit(pyr_u, start_pose, prior, wide=hidden)
                frozen[u] = dg["frozen"] | dg["limb_bad"]
                if u == t + 1 and math.isfinite(dg["mad"]):
                    tr.noise = max(dg["mad"], 2.0)
                c = float(dg["inliers"]) * min(1.0, dg["support"] / 0.25)
                if logger.isEnabledFor(logging.DEBUG):
                    logger.debug("frame %d: conf %.2f frozen %s bad %s search %s angles %s", u, c,
                                 dg["frozen"].astype(int), dg["limb_bad"].astype(int),
                                 np.round(dg.get("search_gain", []), 2), np.round(np.degrees(pose.angles), 1))
                _store(u, pose, skeleton, factor, c, dg["rms"], angles, root, keyp, resid, conf, lost)
                low = low + 1 if c < lost_threshold else 0
                if low >= opts.lost_frames:
                    lost_at = u - low + 1
                    break
                if c > 0.8:
                    tr.fill_key(pyr_u, pose, dg["visible"], tr.trusted(dg))
                hidden_before, hidden = hidden, frozen[u]
                tr.set_prev(pyr_u, pose, dg["visible"])
                prev2, prev = prev, pose
                if progress is not None:
                    progress(u + 1, n)
            for k, v in tr.stage_s.items():
                stages[k] = stages.get(k, 0.0) + v
            if lost_at is None:
                break
            angles[lost_at:u + 1] = np.nan
            root[lost_at:u + 1] = np.nan
            keyp[lost_at:u + 1] = np.nan
            conf[lost_at:u + 1] = 0.0
            lost[lost_at:u + 1] = True
            logger.info("track lost at frame %d", lost_at)
            t = u + 1
            if not reacquire or t >= n - 1:
                break
            try:
                kp = _auto_init(clip.frames[t:], factor, offset=t)
            except (TrackingError, ValueError) as exc:
                logger.info("could not re-acquire after frame %d: %s", t, exc)
                break
            n_reinit += 1
            t = kp.frame
    finally:
        pyramids.close()
        cv2.setNumThreads(n_threads)
        if masks is not None:
            masks.close()  # (the masks computed ahead stay available)
    held = angles.copy()
    n_hidden = _fill_hidden(angles, frozen, lost) if fill_hidden else [0, 0, 0, 0]
    unobserved = _blank_unbridged(angles, keyp, held, frozen, lost)
    n_lost = int(np.sum(lost[start:]))
    if n_lost:
        warnings.warn(TrackingWarning(
            f"track lost in {n_lost} of {n - start} frames after the initialisation at frame {start}; "
            "those frames are NaN with confidence 0"), stacklevel=2)
    seconds = time.perf_counter() - t0
    tracked = max(n - start, 1)
    series = AngleSeries(values=angles, fps=clip.fps, joint_names=JOINT_NAMES, confidence=conf, root=root,
                         facing=facing)
    info: dict  # JSON-able; the refinement's passes are added below
    info = {"source": clip.source, "init": init_method, "init_frame": int(start), "reinit": n_reinit,
            "skeleton": skeleton.to_dict() if skeleton is not None else None,
            "yaw_deg": float(math.degrees(yaw)), "working_height": working_height,
            "person_height_px": round(person_px, 1) if math.isfinite(person_px) else None,
            "working_factor": factor, "pyramid_levels": pyramid_levels, "flow_init": flow_init,
            "hidden_frames": {f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}": int(c)
                              for c, (j1, j2, _) in zip(n_hidden, LIMBS)},
            "hidden_filled": bool(fill_hidden),
            "unobserved_frames": {f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}": int(c)
                                  for c, (j1, j2, _) in zip(unobserved, LIMBS)},
            "hidden_ranges": {f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}": _ranges(frozen[:, i])
                              for i, (j1, j2, _) in enumerate(LIMBS)},
            "grey": grey_info, "thickness": thickness, "version": _version()}
    if thickness_report is not None:
        info["thickness_fit"] = thickness_report
    if refinement is not None:
        info["init_refinement"] = refinement
    track_s = time.perf_counter() - t_init
    stages["other"] = max(track_s - sum(v for k, v in stages.items() if "part of" not in k), 0.0)
    timing = {"seconds": seconds, "fps": tracked / max(seconds, 1e-9),
              "init_seconds": t_init - t0, "track_fps": tracked / max(track_s, 1e-9),
              "stages_ms": {k: 1000.0 * v / tracked for k, v in stages.items()},
              "pyramid_prefetch": pyramids.threaded}
    result = TrackResult(angles=series, keypoints=keyp, residuals=resid, lost=lost,
                         frame_size=clip.frame_size, timing=timing, info=info)
    if check_failed:
        info["silhouette_check"] = {"applies": False, "reason": check_failed}
    if masks is not None:
        t_check = time.perf_counter()
        result = _check_silhouettes(result, clip.frames, silhouettes, masks)
        seconds = time.perf_counter() - t0
        timing.update(check_seconds=time.perf_counter() - t_check, seconds=seconds,
                      fps=tracked / max(seconds, 1e-9))
    return result


def _check_silhouettes(result: TrackResult, frames: np.ndarray, silhouettes: Callable[[], Silhouettes],
                       masks: Callable[[int], np.ndarray] | None = None) -> TrackResult:
    """``result`` with the limbs that the clip's silhouettes show misfit (:func:`._silcheck.limb_misfit`)
    reported unknown: NaN angles and distal keypoints; what was checked in ``info["silhouette_check"]``."""
    from dataclasses import replace

    from .post._silcheck import limb_misfit

    try:
        chk = limb_misfit(frames, result, silhouettes=silhouettes(), masks=masks)
    except Exception as exc:  # noqa: BLE001 - a best-effort check: the track stands without it
        logger.info("silhouette check failed: %s", exc)
        result.info["silhouette_check"] = {"applies": False, "reason": f"failed: {exc}"}
        return result
    names = [f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}" for j1, j2, _ in LIMBS]
    counts: dict[str, int] = {}
    if chk.applies:
        values = np.array(result.angles.values)
        keypoints = np.array(result.keypoints)
        n_blanked = np.zeros(len(values))
        for i, (j1, j2, _) in enumerate(LIMBS):
            m = chk.misfit[:, i] & np.isfinite(values[:, j1])
            n_blanked += m
            _blank_limb(values, keypoints, m, j1, j2)
            counts[names[i]] = int(m.sum())
        if any(counts.values()):
            logger.info("silhouette check: limbs reported unknown where they misfit (%s)", counts)
            # each limb reported unknown takes a quarter off the frame's confidence
            conf = np.asarray(result.confidence, dtype=float) * (1.0 - 0.25 * n_blanked)
            result = replace(result, angles=replace(result.angles, values=values, confidence=conf),
                             keypoints=keypoints)
    result.info["silhouette_check"] = {
        "applies": bool(chk.applies), "reason": chk.reason, "misfit_frames": counts,
        "stats": {k: _json_scalar(v) for k, v in chk.stats.items()}, "seconds": round(chk.seconds, 3)}
    return result


def _json_scalar(v):
    """A JSON-able value: NumPy scalars as Python ones, floats rounded (NaN as None)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return round(v, 4) if math.isfinite(v) else None
    return v


def _ranges(mask: np.ndarray) -> list[list[int]]:
    """``[[first, last], ...]`` frame ranges (inclusive) where ``mask`` is true."""
    out: list[list[int]] = []
    for i in np.flatnonzero(mask):
        if out and out[-1][1] == i - 1:
            out[-1][1] = int(i)
        else:
            out.append([int(i), int(i)])
    return out


def _version() -> str:
    from .. import __version__

    return __version__


def _store(t, pose, skeleton, factor, c, rms, angles, root, keyp, resid, conf, lost) -> None:
    angles[t] = pose.angles
    r = pose.root_row()
    root[t] = [r[0] / factor, r[1] / factor, r[2], r[3] / factor]
    keyp[t] = skeleton.keypoints_at(pose) / factor
    resid[t] = rms
    conf[t] = c
    lost[t] = False
