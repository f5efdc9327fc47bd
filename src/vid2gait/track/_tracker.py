"""`track_video`: articulated tracking of one person, frame by frame (Bregler & Malik 1998)."""

from __future__ import annotations

import logging
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..body import Pose, Skeleton, render_support
from ..conventions import JOINT_NAMES, KEYPOINT_NAMES
from ..errors import InputShapeError, TrackingError, TrackingWarning
from ..keypoints import Keypoints, read_keypoints
from ..series import AngleSeries
from ._fill import fill_hidden as _fill_hidden
from ._input import load_clip, working_frames
from ._points import Pyramid, make_points, sample, visible
from ._result import TrackResult
from ._search import LIMBS, limb_search, limb_support
from ._solver import Prior, apply_update, flow_rows, photometric_rows, pose_difference, solve_rows

__all__ = ["track_video", "TrackOptions"]

logger = logging.getLogger(__name__)

_ROOT_ACTIVE = (0, 1, 2, 5)  # v_x, v_y, log-scale, in-plane rotation


@dataclass(frozen=True)
class TrackOptions:
    """Tuning of :func:`track_video` (defaults are the tested ones)."""

    working_height: int = 240
    pyramid_levels: int = 2
    iterations: tuple[int, ...] = (3, 4)  # Gauss-Newton steps per level, finest first
    flow_init: bool = False
    search: bool = True
    search_level: int = 1
    step_tol: float = 5e-4  # radians: stop a level when no joint moves more
    alt_iterations: tuple[int, ...] = (1, 2)  # for the unsearched hypothesis (a check, not the fit)
    freeze_support: float = 0.25
    key_weight: float = 1.0
    prev_weight: float = 0.5
    estimate_yaw: bool = False
    lost_threshold: float = 0.35
    lost_frames: int = 3
    max_points: int = 4000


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


def _auto_init(frames: np.ndarray, factor: float, offset: int = 0) -> Keypoints:
    try:
        from ._autoinit import auto_init
    except ImportError as exc:
        raise TrackingError("no init keypoints given and automatic initialisation is not available "
                            f"({exc}); pass init=KEYPOINTS") from exc
    kp = auto_init(frames)
    return Keypoints(kp.points * factor, frame=kp.frame + offset, facing=kp.facing)


class _Track:
    """State of one tracking run at the working resolution."""

    def __init__(self, skeleton: Skeleton, pose: Pose, shape: tuple[int, int], opts: TrackOptions) -> None:
        self.sk = skeleton
        self.opts = opts
        self.shape = shape
        area = float(np.sum(2 * skeleton.capsule_radii * (np.linalg.norm(
            skeleton.capsule_ends[:, 1] - skeleton.capsule_ends[:, 0], axis=1) + 2 * skeleton.capsule_radii)))
        spacing = max(1.0 / pose.scale, math.sqrt(area / opts.max_points))
        self.pts = make_points(skeleton, spacing=spacing, margin=1.0 / pose.scale, levels=opts.pyramid_levels)
        n = len(self.pts.rest)
        L = opts.pyramid_levels
        self.key = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.key_valid = np.zeros(n, dtype=bool)
        self.prev = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.prev_valid = np.zeros(n, dtype=bool)
        act = list(_ROOT_ACTIVE) + ([4] if opts.estimate_yaw else []) + list(range(6, 14))
        self.active = np.array(sorted(act))
        self.noise = 4.0
        self.level_sel = [self.pts.coarse >= lev for lev in range(L)]
        self._proj_cache: dict[bytes, np.ndarray] = {}
        self._label_cache: dict[bytes, np.ndarray] = {}

    @staticmethod
    def _key(pose: Pose, level: int) -> bytes:
        return (np.asarray(pose.position, dtype=float).tobytes() + pose.rotation.tobytes()
                + pose.angles.tobytes() + float(pose.scale).hex().encode() + bytes([level]))

    def _remember(self, cache: dict, key: bytes, value: np.ndarray) -> np.ndarray:
        if len(cache) >= 6:
            cache.pop(next(iter(cache)))
        cache[key] = value
        return value

    def project(self, pose: Pose, level: int = 0) -> np.ndarray:
        key = self._key(pose, level)
        if key in self._proj_cache:
            return self._proj_cache[key]
        f = 0.5 ** level
        P = self.sk.chain.points(pose.root, pose.angles, self.pts.segments, self.pts.rest)
        return self._remember(self._proj_cache, key, (P[:, :2] * pose.scale + np.asarray(pose.position)) * f)

    def labels(self, pose: Pose, level: int = 0) -> np.ndarray:
        key = self._key(pose, level)
        if key in self._label_cache:
            return self._label_cache[key]
        if level > 0:  # pyrDown keeps every other pixel centre: subsample the full-resolution map
            step = 2 ** level
            lab = self.labels(pose, 0)[::step, ::step]
        else:
            lab = render_support(self.sk, pose, self.shape, with_points=False).labels
        return self._remember(self._label_cache, key, lab)

    def visibility(self, pose: Pose, level: int = 0) -> np.ndarray:
        return visible(self.labels(pose, level), self.project(pose, level), self.pts.segments, ring=1.0)

    def sample_refs(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> list[np.ndarray]:
        return [sample(pyr.levels[lev][:, :, 0], self.project(pose, lev)) for lev in range(len(pyr.levels))]

    def set_prev(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> None:
        self.prev = self.sample_refs(pyr, pose, vis)
        self.prev_valid = vis.copy()

    def trusted(self, diag: dict) -> np.ndarray:
        """Per point: whether its segment (or, lacking a keyframe, its limb) fits the keyframe well."""
        seg = self.pts.segments
        chk, inl = diag["checked"], diag["inlier"]
        n_seg = self.sk.chain.n_segments
        n_chk = np.bincount(seg[chk], minlength=n_seg)
        n_inl = np.bincount(seg[chk & inl], minlength=n_seg)
        ok = (n_chk >= 15) & (n_inl >= 0.85 * n_chk)
        for _, _, names in LIMBS:
            ks = [self.sk.segment_names.index(nm) for nm in names]
            c, i = n_chk[ks].sum(), n_inl[ks].sum()
            limb_ok = c >= 30 and i >= 0.9 * c
            for k in ks:
                if n_chk[k] < 15:
                    ok[k] = limb_ok
        return ok[seg]

    def fill_key(self, pyr: Pyramid, pose: Pose, vis: np.ndarray, trusted: np.ndarray | None = None) -> int:
        new = vis & ~self.key_valid
        if trusted is not None:
            new &= trusted
        if np.any(new):
            vals = self.sample_refs(pyr, pose, vis)
            for lev in range(len(vals)):
                self.key[lev][new] = vals[lev][new]
            self.key_valid |= new
        return int(np.sum(new))

    def _refine(self, pyr: Pyramid, pose: Pose, prior: Prior, active: np.ndarray,
                iterations: tuple[int, ...] | None = None) -> Pose:
        """Gauss-Newton on the brightness residuals, coarse to fine."""
        o = self.opts
        its = o.iterations if iterations is None else iterations
        for level in reversed(range(o.pyramid_levels)):
            n_it = its[min(level, len(its) - 1)]
            sel = self.level_sel[level]
            seg, rest = self.pts.segments[sel], self.pts.rest[sel]
            labels = self.labels(pose, level)  # once per level
            for _ in range(n_it):
                vis = visible(labels, self.project(pose, level)[sel], seg, ring=1.0)
                refs = [(self.key[level][sel], self.key_valid[sel], o.key_weight),
                        (self.prev[level][sel], self.prev_valid[sel], o.prev_weight)]
                H, g, e, w = photometric_rows(self.sk, pose, pyr.levels[level], level, seg, rest, refs, vis,
                                              active, self.noise)
                if len(e) == 0:
                    break
                d = solve_rows(H, g, prior, pose, active)
                pose = apply_update(pose, d)
                if np.max(np.abs(d[6:])) < o.step_tol and np.max(np.abs(d[:2])) * pose.scale < 0.05:
                    break
        return pose

    def limb_costs(self, pyr: Pyramid, pose: Pose) -> np.ndarray:
        """Per limb, mean truncated squared keyframe residual at level 0 over its keyframe points, a hidden
        point costing as much as a mismatched one (so hiding a limb is no way to improve its fit)."""
        vis = self.visibility(pose, 0) & self.key_valid
        uv = self.project(pose, 0)
        tau2 = (4.0 * max(self.noise, 5.0)) ** 2
        out = np.full(len(LIMBS), np.inf)
        for i, (_, _, names) in enumerate(LIMBS):
            ks = [self.sk.segment_names.index(nm) for nm in names]
            limb = np.isin(self.pts.segments, ks) & self.key_valid
            m = vis & limb
            if np.sum(limb) >= 10:
                e = sample(pyr.levels[0][:, :, 0], uv[m]) - self.key[0][m]
                hidden = float(np.sum(limb) - np.sum(m))
                out[i] = (float(np.sum(np.minimum(e * e, tau2))) + tau2 * hidden) / float(np.sum(limb))
        return out

    def fit(self, pyr: Pyramid, pose: Pose, prior: Prior, wide: np.ndarray | None = None
            ) -> tuple[Pose, dict]:
        o = self.opts
        diag: dict = {}
        start = pose
        moved = np.zeros(len(LIMBS), dtype=bool)
        if o.search:
            lev = min(o.search_level, o.pyramid_levels - 1)
            new, gains = limb_search(self, pyr, pose, lev, tau=max(4.0 * self.noise, 20.0), wide=wide,
                                     labels=self.labels(pose, lev))
            diag["search_gain"] = gains
            moved = np.array([new[j1] != pose.angles[j1] or new[j2] != pose.angles[j2]
                              for j1, j2, _ in LIMBS])
            pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=new,
                        facing=pose.facing, yaw=pose.yaw)
        # limbs hidden at the start pose keep their angles (few points near an occluder's edge cannot
        # fix two coupled joints; the search re-acquires them when they come out)
        frozen = limb_support(self, self.visibility(pose, 0)) < o.freeze_support
        active = self.active
        for hide, (j1, j2, _) in zip(frozen, LIMBS):
            if hide:
                active = active[(active != 6 + j1) & (active != 6 + j2)]
        diag["frozen"] = frozen
        pose = self._refine(pyr, pose, prior, active)
        if np.any(moved & ~frozen):
            # the coarse search can be fooled by a look-alike limb: refine the unsearched start too and
            # keep, limb by limb, whichever fits the keyframe better at full resolution
            alt = self._refine(pyr, start, prior, active, iterations=o.alt_iterations)
            ca, cb = self.limb_costs(pyr, alt), self.limb_costs(pyr, pose)
            angles = pose.angles.copy()
            for i, (j1, j2, _) in enumerate(LIMBS):
                if moved[i] and ca[i] <= cb[i]:
                    angles[[j1, j2]] = alt.angles[[j1, j2]]
            diag["search_kept"] = [bool(moved[i] and ca[i] > cb[i]) for i in range(len(LIMBS))]
            pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                        facing=pose.facing, yaw=pose.yaw)
        # final residuals against the keyframe at level 0
        vis = self.visibility(pose, 0)
        uv = self.project(pose, 0)
        m = vis & self.key_valid
        diag["checked"] = m
        diag["inlier"] = np.zeros_like(m)
        if np.sum(m) > 10:
            e = sample(pyr.levels[0][:, :, 0], uv[m]) - self.key[0][m]
            good = np.abs(e) < max(3.0 * self.noise, 10.0)
            diag["inlier"][m] = good
            diag["rms"] = float(np.sqrt(np.mean(e ** 2)))
            diag["mad"] = float(1.4826 * np.median(np.abs(e)))
            diag["inliers"] = float(np.mean(good))
        else:
            diag.update(rms=math.nan, mad=math.nan, inliers=0.0)
        diag["visible"] = vis
        diag["support"] = float(np.mean(vis))
        bad = np.zeros(len(LIMBS), dtype=bool)
        for i, (_, _, names) in enumerate(LIMBS):
            for nm in names:  # a limb is bad when one of its segments mostly misfits the keyframe
                m = (self.pts.segments == self.sk.segment_names.index(nm)) & diag["checked"]
                if np.sum(m) >= 8 and np.mean(diag["inlier"][m]) < 0.5:
                    bad[i] = True
        diag["limb_bad"] = bad
        return pose, diag

    def flow_start(self, flow: np.ndarray, prev_pose: Pose, pose: Pose, prior: Prior) -> Pose:
        vis = self.prev_valid
        if np.sum(vis) < 50:
            return pose
        uv = self.project(prev_pose, 0)[vis]
        tgt = uv + sample(flow, uv)
        seg, rest = self.pts.segments[vis], self.pts.rest[vis]
        for _ in range(2):
            H, g = flow_rows(self.sk, pose, seg, rest, tgt, self.active, scale_px=1.0)
            d = solve_rows(H, g, prior, pose, self.active)
            pose = apply_update(pose, d)
        return pose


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
                fill_hidden: bool = True) -> TrackResult:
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
        Frames taller than this are tracked at this height (angles do not depend on it; keypoints and
        root positions are reported in input pixels).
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
        while hidden; with ``fill_hidden`` those frames are then bridged from the contralateral limb half
        a stride away (gait symmetry, when it fits the tracked frames) or by a cubic spline through the
        limb's tracked frames (:mod:`vid2gait.track._fill`; ranges in ``info["hidden_ranges"]``, counts
        in ``info["hidden_frames"]``); without it they hold the last tracked value.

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
    if working_height < 32:
        raise ValueError(f"working_height must be at least 32 pixels; got {working_height}")
    if pyramid_levels < 1:
        raise ValueError(f"pyramid_levels must be at least 1; got {pyramid_levels}")
    clip = load_clip(video_or_frames, fps=fps)
    opts = TrackOptions(working_height=working_height, pyramid_levels=pyramid_levels, flow_init=flow_init,
                        estimate_yaw=estimate_yaw, lost_threshold=lost_threshold)
    grey, factor = working_frames(clip, working_height)
    n = len(grey)
    h, w = grey[0].shape
    kp = _resolve_init(init, clip, factor)
    init_method = "keypoints"
    if kp is None:
        kp = _auto_init(clip.frames, factor)
        init_method = "auto"
    t_init = time.perf_counter()
    angles = np.full((n, len(JOINT_NAMES)), np.nan)
    root = np.full((n, 4), np.nan)
    keyp = np.full((n, len(KEYPOINT_NAMES), 2), np.nan)
    resid = np.full(n, np.nan)
    conf = np.zeros(n)
    lost = np.ones(n, dtype=bool)
    frozen = np.zeros((n, 4), dtype=bool)
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST) if flow_init else None
    skeleton, yaw, facing = None, 0.0, kp.facing
    start = kp.frame
    n_reinit = 0
    t = start
    while t < n:
        skeleton, pose = Skeleton.from_keypoints(kp)
        yaw, facing = pose.yaw, pose.facing
        tr = _Track(skeleton, pose, (h, w), opts)
        pyr = Pyramid(grey[t], opts.pyramid_levels)
        vis = tr.visibility(pose)
        tr.fill_key(pyr, pose, vis)
        tr.set_prev(pyr, pose, vis)
        _store(t, pose, skeleton, factor, 1.0, 0.0, angles, root, keyp, resid, conf, lost)
        prev, prev2 = pose, None
        hidden = limb_support(tr, vis) < opts.freeze_support
        hidden_before = hidden
        low = 0
        lost_at = None
        if progress is not None:
            progress(t + 1, n)
        for u in range(t + 1, n):
            pyr_u = Pyramid(grey[u], opts.pyramid_levels)
            pred = _extrapolate(prev, prev2, frozen=hidden | hidden_before)
            sig = np.r_[0.3, 0.3, 0.05, 0.1, 0.1, 0.3, np.full(8, math.radians(20.0))]
            prior = Prior(pred, sig)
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
    n_hidden = _fill_hidden(angles, frozen, lost) if fill_hidden else [0, 0, 0, 0]
    n_lost = int(np.sum(lost[start:]))
    if n_lost:
        warnings.warn(TrackingWarning(
            f"track lost in {n_lost} of {n - start} frames after the initialisation at frame {start}; "
            "those frames are NaN with confidence 0"), stacklevel=2)
    seconds = time.perf_counter() - t0
    tracked = max(n - start, 1)
    series = AngleSeries(values=angles, fps=clip.fps, joint_names=JOINT_NAMES, confidence=conf, root=root,
                         facing=facing)
    info = {"source": clip.source, "init": init_method, "init_frame": int(start), "reinit": n_reinit,
            "skeleton": skeleton.to_dict() if skeleton is not None else None,
            "yaw_deg": float(math.degrees(yaw)), "working_height": working_height,
            "working_factor": factor, "pyramid_levels": pyramid_levels, "flow_init": flow_init,
            "hidden_frames": {f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}": int(c)
                              for c, (j1, j2, _) in zip(n_hidden, LIMBS)},
            "hidden_filled": bool(fill_hidden),
            "hidden_ranges": {f"{JOINT_NAMES[j1]}+{JOINT_NAMES[j2].split('_')[1]}": _ranges(frozen[:, i])
                              for i, (j1, j2, _) in enumerate(LIMBS)},
            "version": _version()}
    timing = {"seconds": seconds, "fps": tracked / max(seconds, 1e-9),
              "init_seconds": t_init - t0, "track_fps": tracked / max(time.perf_counter() - t_init, 1e-9)}
    return TrackResult(angles=series, keypoints=keyp, residuals=resid, lost=lost,
                       frame_size=clip.frame_size, timing=timing, info=info)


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
