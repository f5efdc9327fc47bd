"""Interlaced video: detect the combing, split each frame into its two fields, track the fields.

An interlaced frame holds two images taken half a frame apart: the even rows from one field, the odd
rows from the next. Where something moves fast (a runner's shank and foot), its two images are far
apart and the frame shows both, comb-like, which breaks the tracker's brightness constancy.
:func:`track_interlaced` tracks the 2n fields instead, each brought back to full height with its own
vertical phase (:func:`split_fields`), at twice the frame rate, and folds the fields' result back to the
n frames (:func:`fold_fields`). :func:`detect_interlaced` tells whether a clip needs it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ...errors import InputShapeError
from ...keypoints import Keypoints
from .._result import TrackResult

if TYPE_CHECKING:
    from .._options import TrackOptions

__all__ = ["detect_interlaced", "split_fields", "fold_fields", "track_interlaced"]

#: frame pairs sampled (evenly through the clip) and about how many columns of each
_PAIRS = 32
_COLUMNS = 160
#: grey-level difference between consecutive frames above which a pixel counts as moving: this, or 5
#: times the difference's noise (its median absolute value as a Gaussian's sigma) where that is more
_MOVING = 20.0
_MOVING_NOISE = 5.0
#: fewer moving samples than this in all the sampled pairs: no motion to judge by (never interlaced)
_MIN_MOVING = 200
#: the combing score (:func:`detect_interlaced`) above which a clip is interlaced
_THRESHOLD = 1.2


def _grey(frames: np.ndarray) -> np.ndarray:
    f = np.asarray(frames)
    if f.ndim == 4:
        return f[..., :3].astype(np.float32).mean(axis=-1)
    return f.astype(np.float32)


def detect_interlaced(frames: np.ndarray) -> tuple[bool, float]:
    """Whether a clip is interlaced, and the combing score that decided it.

    Interlacing shows where things move. In the moving pixels of up to 32 evenly spaced frames (those
    whose grey level differs from the next frame's by more than 20, or 5 times the difference's noise
    where that is more; about 160 columns of each), the energy of the row-alternating pattern
    ``|I[y] - (I[y-1] + I[y+1]) / 2|`` is compared with the same measure two rows apart,
    ``|I[y] - (I[y-2] + I[y+2]) / 2|``, within one field. Across a moving edge of an interlaced frame the
    first is the gap between the two fields' images and the second is small; in a progressive frame the
    edge is smooth on the scale of a row, and the first is at most about half the second (white noise
    makes them equal). The score is the ratio of their sums; above 1.2 the clip is interlaced
    (measurements: ``docs/tracker.md``).

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The clip (uint8, grey or BGR).

    Returns
    -------
    interlaced : bool
        Whether the score is above 1.2.
    score : float
        The ratio of the one-row to the two-row comb energy in moving pixels; NaN where fewer than 200
        pixels move (a static clip, or fewer than 2 frames: never interlaced).
    """
    from ...video import Frames

    f = frames if isinstance(frames, Frames) else np.asarray(frames)  # (streamed: read frame by frame)
    if f.ndim not in (3, 4) or f.shape[0] < 2 or f.shape[1] < 8:
        return False, math.nan
    n = f.shape[0]
    starts = np.unique(np.linspace(0, n - 2, min(_PAIRS, n - 1)).round().astype(int))
    step = max(1, f.shape[2] // _COLUMNS)
    e1 = e2 = 0.0
    moving = 0
    for t in starts:
        a = _grey(f[t, :, ::step])
        b = _grey(f[t + 1, :, ::step])
        d = np.abs(a - b)[2:-2]
        mask = d > max(_MOVING, _MOVING_NOISE * 1.4826 * float(np.median(d)))
        c1 = np.abs(a[2:-2] - 0.5 * (a[1:-3] + a[3:-1]))
        c2 = np.abs(a[2:-2] - 0.5 * (a[:-4] + a[4:]))
        e1 += float(c1[mask].sum())
        e2 += float(c2[mask].sum())
        moving += int(mask.sum())
    if moving < _MIN_MOVING or e2 <= 0.0:
        return False, math.nan
    score = e1 / e2
    return bool(score > _THRESHOLD), float(score)


def _field_to_full(field: np.ndarray, phase: int, height: int) -> np.ndarray:
    """One field (rows ``phase, phase + 2, ...`` of a frame ``height`` rows high) resampled to full
    height on its rows' exact positions: output row ``y`` reads field row ``(y - phase) / 2``."""
    import cv2

    w = field.shape[1]
    # the inverse map (output -> field): x' = x, y' = (y - phase) / 2
    m = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, -0.5 * phase]])
    out = cv2.warpAffine(np.ascontiguousarray(field), m, (w, height),
                         flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    return out.reshape((height, w) + field.shape[2:])


def split_fields(frames: np.ndarray, *, top_first: bool = True) -> np.ndarray:
    """The two fields of every frame, each brought back to full height, in time order.

    The even rows of a frame are one field (its row ``i`` at ``y = 2 i``), the odd rows the other
    (``y = 2 i + 1``). Each is resampled to the frame's height on those exact positions (linear
    interpolation between the field's rows, the border rows repeated), so that both fields put a
    still edge where the frame has it; ``cv2.resize`` would move the two half a row apart, in opposite
    directions.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The interlaced clip (uint8).
    top_first : bool, default True
        The even rows (the top field) are the earlier field; False: the odd rows are.

    Returns
    -------
    ndarray of shape (2 n_frames, H, W[, 3])
        The fields, same dtype: frame ``k``'s earlier field at ``2 k``, its later one at ``2 k + 1``.
    """
    from ...video import Frames, spool_frames

    f = frames if isinstance(frames, Frames) else np.asarray(frames)
    if f.ndim not in (3, 4) or f.shape[1] < 2:
        raise ValueError(f"frames must have shape (n_frames, H, W[, 3]) with H >= 2; got {f.shape}")
    n, h = f.shape[0], f.shape[1]
    phases = (0, 1) if top_first else (1, 0)
    if isinstance(f, Frames):  # streamed: the fields go to a spool, made a frame at a time
        made = (_field_to_full(frame[phase::2], phase, h) for frame in f for phase in phases)
        return spool_frames(made, 2.0 * f.fps, f.path)  # type: ignore[return-value]
    out = np.empty((2 * n,) + f.shape[1:], dtype=f.dtype)
    for k in range(n):
        for j, phase in enumerate(phases):
            out[2 * k + j] = _field_to_full(f[k, phase::2], phase, h)
    return out


def _pair_mean(a: np.ndarray) -> np.ndarray:
    """Mean of consecutive pairs along the first axis (NaN where either is NaN)."""
    return a.reshape((a.shape[0] // 2, 2) + a.shape[1:]).mean(axis=1)


def _fold_ranges(ranges: list[list[int]]) -> list[list[int]]:
    """Inclusive field ranges -> the frame ranges they touch (merged)."""
    out: list[list[int]] = []
    for a, b in ranges:
        a, b = int(a) // 2, int(b) // 2
        if out and a <= out[-1][1] + 1:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def fold_fields(result: TrackResult, fps: float, info: dict | None = None) -> TrackResult:
    """A result tracked on the 2n fields of a clip, folded back to its n frames.

    Each frame's angles, root and keypoints are the mean of its two fields' (NaN where either is NaN),
    its confidence the smaller of the two, its residual the mean, and it is lost where either field is.
    Timing is kept; ``info`` is kept, with ``init_frame`` and ``hidden_ranges`` turned into frame
    indices (the counts ``hidden_frames`` and ``unobserved_frames`` stay counts of fields), and the
    entries of ``info`` (the argument) added. ``init_frame`` is the first frame whose two fields are
    tracked: an initialisation on a frame's later field (automatic initialisation may pick any field)
    leaves that frame lost, and the tracked frames start with the next.

    Parameters
    ----------
    result : TrackResult
        The fields' result (an even number of frames, at ``2 * fps``).
    fps : float
        The frame rate of the interlaced clip.
    info : dict, optional
        Entries to add to the result's ``info`` (for example ``{"interlaced": {...}}``).

    Returns
    -------
    TrackResult
        ``n_frames`` = half the fields, at ``fps``, same frame size.
    """
    m = result.n_frames
    if m % 2:
        raise ValueError(f"a result on fields has an even number of frames; got {m}")
    s = result.angles
    root = None if s.root is None else _pair_mean(np.asarray(s.root, dtype=float))
    conf = result.confidence.reshape(m // 2, 2).min(axis=1)
    lost: np.ndarray = np.any(np.asarray(result.lost, dtype=bool).reshape(m // 2, 2), axis=1)
    series = replace(s, values=_pair_mean(np.asarray(s.values, dtype=float)), fps=float(fps),
                     confidence=conf, root=root, start_frame=s.start_frame // 2)
    new_info = dict(result.info)
    if "init_frame" in new_info:
        new_info["init_frame"] = (int(new_info["init_frame"]) + 1) // 2
    if isinstance(new_info.get("hidden_ranges"), dict):
        new_info["hidden_ranges"] = {k: _fold_ranges(v) for k, v in new_info["hidden_ranges"].items()}
    new_info.update(info or {})
    return TrackResult(angles=series, keypoints=_pair_mean(np.asarray(result.keypoints, dtype=float)),
                       residuals=_pair_mean(np.asarray(result.residuals, dtype=float)),
                       lost=lost, frame_size=result.frame_size,
                       timing=dict(result.timing), info=new_info)


def _flow_motion(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pyramidal Lucas-Kanade motion (pixels) of ``points`` from image ``a`` to ``b``; NaN where lost."""
    import cv2

    ga, gb = (np.ascontiguousarray(_grey(x[None])[0]).astype(np.uint8) if x.ndim == 3 else x for x in (a, b))
    p = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 1, 2)
    q, status, _ = cv2.calcOpticalFlowPyrLK(ga, gb, p, None, winSize=(11, 11), maxLevel=2)
    motion = (q - p).reshape(-1, 2).astype(float)
    motion[status.ravel() == 0] = np.nan
    return motion


#: the type of the tracker's inner run that :func:`track_interlaced` calls on the fields:
#: ``track(fields, init, fps, options, progress) -> TrackResult``
FieldTracker = Callable[[np.ndarray, "Keypoints | None", float, "TrackOptions | None",
                         "Callable[[int, int], None] | None"], TrackResult]


def _field_init(fields: np.ndarray, kp: Keypoints, phase: float, fps: float, track: FieldTracker,
                options: TrackOptions | None) -> Keypoints:
    """Keypoints of a frame's pose ``phase`` fields after its earlier field (field ``kp.frame``), moved
    back to that field: by ``-phase`` times the keypoints' motion to the next field.

    The motion is that of a two-field pilot track from ``kp`` on field ``kp.frame`` (no re-acquisition,
    no silhouette check): keypoints ``d`` pixels off their field's pose mis-sample the tracker's
    appearance template by about ``d``, so the fit keeps them ``d`` off and the pilot's first step
    measures the motion between the fields without that offset. Where the pilot does not report a
    keypoint (a limb hidden or misfit in the second field), its motion is the Lucas-Kanade flow at the
    point (:func:`_flow_motion`); where neither measures it, it is not moved.
    """
    if phase == 0.0:
        return kp
    import warnings

    from ...errors import TrackingWarning
    from .._options import TrackOptions

    part = fields[kp.frame:kp.frame + 2]
    if len(part) < 2:
        return kp
    base = options or TrackOptions()
    pilot_options = replace(base, loss=replace(base.loss, reacquire=False),
                            post=replace(base.post, silhouette_check=False, leg_fit=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrackingWarning)
        pilot = track(part, Keypoints(kp.points, frame=0, facing=kp.facing), 2.0 * float(fps), pilot_options,
                      None)
    motion = pilot.keypoints[1] - pilot.keypoints[0]
    unknown = ~np.isfinite(motion).all(axis=1)
    if unknown.any():
        motion[unknown] = _flow_motion(part[0], part[1], kp.points[unknown])
    motion = np.nan_to_num(motion)
    h, w = fields.shape[1:3]
    points = np.clip(kp.points - phase * motion, 0.0, [w - 1.0, h - 1.0])
    return Keypoints(points, frame=kp.frame, facing=kp.facing)


def track_interlaced(frames: np.ndarray, fps: float, init: Keypoints | None, track: FieldTracker, *,
                     options: TrackOptions | None = None, progress: Callable[[int, int], None] | None = None,
                     top_first: bool = True, init_phase: float = 0.5, score: float | None = None
                     ) -> TrackResult:
    """Track an interlaced clip on its fields, and report the result per frame.

    The 2n fields (:func:`split_fields`) are tracked at ``2 * fps`` with
    ``track(fields, init, 2 * fps, options, progress)`` (the tracker's inner run), the keypoints of
    frame ``k`` given for field ``2 k`` (its earlier field), and the result is folded back to the n
    frames (:func:`fold_fields`): frames before the initialisation frame are lost, as with a progressive
    clip. Automatic initialisation (``init=None``) runs on the fields.

    The keypoints of an interlaced frame show the pose between its two fields (``init_phase=0.5``):
    the pose the folded result reports for that frame. Given as they are to the earlier field, they
    would be half a field's motion off it, and the tracker keeps such an offset through the clip; so
    they are moved back by ``init_phase`` times the keypoints' motion between the two fields, measured
    by a two-field pilot track (:func:`_field_init`). Measurements: ``docs/tracker.md``.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The interlaced clip (uint8).
    fps : float
        Its frame rate (frames, not fields, per second).
    init : Keypoints or None
        The initial pose at its ``frame`` (input pixels), or None: automatic initialisation.
    track : callable
        ``track(fields, init, fps, options, progress) -> TrackResult``.
    options : TrackOptions, optional
        Passed on to ``track``.
    progress : callable(done, total), optional
        Called with frames, not fields.
    top_first : bool, default True
        The even rows are the earlier field.
    init_phase : float, default 0.5
        When the pose of ``init`` is, in fields after the frame's earlier field: 0.5 halfway to the
        later field (keypoints of the whole frame), 0 the earlier field's, 1 the later field's.
    score : float, optional
        The combing score of :func:`detect_interlaced`, for ``info``; None: measured here.

    Returns
    -------
    TrackResult
        n frames at ``fps``, the clip's frame size; ``info["interlaced"]`` holds ``detected``, ``score``,
        ``fields`` (2n), ``top_first`` and ``init_field``.
    """
    from ...video import Frames

    f = frames if isinstance(frames, Frames) else np.asarray(frames)  # (streamed: read frame by frame)
    detected = True
    if score is None:
        detected, score = detect_interlaced(f)
    fields = split_fields(f, top_first=top_first)
    field_init = None
    if init is not None:
        if not 0 <= init.frame < f.shape[0]:
            raise InputShapeError(
                f"init keypoints are for frame {init.frame} but the clip has {f.shape[0]} frames")
        field_init = Keypoints(init.points, frame=2 * init.frame, facing=init.facing)
        field_init = _field_init(fields, field_init, init_phase, fps, track, options)
    on_fields = None
    if progress is not None:
        def on_fields(done: int, total: int) -> None:
            progress((done + 1) // 2, total // 2)
    res = track(fields, field_init, 2.0 * float(fps), options, on_fields)
    extra = {"interlaced": {"detected": bool(detected), "score": None if not math.isfinite(score) else
                            round(float(score), 3), "fields": int(fields.shape[0]),
                            "top_first": bool(top_first), "init_field": res.info.get("init_frame")}}
    return fold_fields(res, fps, extra)
