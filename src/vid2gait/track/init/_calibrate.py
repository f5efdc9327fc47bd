"""Self-calibration of an automatic initialisation over many tracked frames.

The tracker registers every frame to the initialisation frame's appearance, so it keeps whatever error
the initial pose has (per joint, nearly a constant offset) while following the relative motion
accurately. This module estimates that error from the clip itself: one correction, shared by all frames
(root offset, trunk lean, scale, yaw, the eight joint-angle offsets with a slope each, the body's
thickness and the silhouette's edge pad), is fitted so that the skeleton's capsules, posed at every
sampled frame's tracked pose plus the correction, have their outline on the foreground silhouette's
boundary. A single frame leaves much of the body ambiguous (limbs in front of the trunk, the far limbs
hidden); over many frames each limb leaves the trunk's outline in some of them, which pins its offset.
In an oblique view the yaw shows in the foreshortened stride and in the lateral offset of the near and
far hips and shoulders: the side-view silhouette fit starts at yaw 0 and the passes recover it (30 deg
measured back within 1 deg).

Private helper of :func:`vid2gait.track.track_video` (``refine_init``).

Convention
----------
Pixels are the tracker's working pixels (the input's times ``factor``), pixel centres at integer
coordinates. The silhouette boundary is sampled at the midpoints between 4-neighbour pixels of which
one is foreground and the other not; its distance to the model's outline (the union of the capsules,
radii grown by the fitted ``pad``) is the residual, in pixels.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from ...body import Pose, Skeleton
from ...body._skeleton import root_rotation
from ...conventions import JOINT_NAMES
from ...keypoints import Keypoints
from ..foreground import _background as sil_mod

__all__ = ["Calibration", "Silhouettes", "calibrate_init", "place_unseen_arms", "refine_auto_init"]

logger = logging.getLogger(__name__)

_N_BACKGROUND = 25  # frames of the background model (as the automatic initialisation)
_NOISY_THRESHOLD = 20.0  # above this foreground threshold the frames are blurred first (as _autoinit)
_MAX_POINTS = 600  # boundary points kept per frame
_N_FRAMES = 23  # frames fitted per calibration
_MIN_FRAMES = 5  # fewer usable frames: no calibration
_MIN_KNOWN = 0.4  # an arm measured in fewer of the fitted frames than this fraction keeps its angles
_ARM_JOINTS = np.array([name.split("_")[1] in ("shoulder", "elbow") for name in JOINT_NAMES])
_MAX_PASSES = 4  # tracking-and-calibration passes at most
# a correction under these ends the passes: joint angles, yaw (radians), pelvis offset (px)
_SMALL_ANGLE, _SMALL_YAW, _SMALL_SHIFT = math.radians(0.1), math.radians(0.5), 0.05
_START_PAD = 0.4  # px: a threshold of ~10 % of the contrast keeps ~0.4 px of an anti-aliased edge
_HUBER = 0.5  # pixels: boundary points further from the model's outline are down-weighted
#: Parameters of the correction: root offset (px), lean (rad), log scale, 8 joint offsets (rad), pad (px),
#: 8 joint slopes (per radian of the joint's tracked change from the initialisation frame), yaw (rad), and
#: the log of a factor on every radius but the head's (people are not built like the default skeleton).
PARAM_NAMES = ("dx", "dy", "lean", "log_scale", *(f"d_{i}" for i in range(8)), "pad",
               *(f"slope_{i}" for i in range(8)), "yaw", "log_thickness")
_N_PARAMS = len(PARAM_NAMES)
_PRIOR_INDEX = np.r_[4:12, 13:21]
#: Prior deviations of the joint offsets (radians) and slopes: 1 deg and 0.1.
_PRIOR_SIGMA = np.r_[[math.radians(1.0)] * 8, [0.1] * 8]
#: Grid of an arm's (shoulder, elbow) poses scored against the initialisation frame's silhouette
#: (:func:`place_unseen_arms`), radians.
_ARM_GRID = np.radians([(s, e) for s in np.arange(-70.0, 70.1, 5.0) for e in np.arange(0.0, 130.1, 5.0)])
_TIE = 0.01  # poses within this fraction of the arm's area (px) of the best explain the silhouette as well
_MIN_TIES = 20  # grid poses (5 x 5 deg each) that tie: the silhouette cannot place the arm (it is hidden)
_OVERHANG = 0.1  # the fitted arm explains the silhouette worse than the best by this fraction of its area
#: The fitted arm explains the silhouette worse than the best grid pose by this fraction of its area: the
#: fit is contradicted (measured 0.52-0.72 on four oblique walks whose far arm was fitted 8-15 / 10-25 deg
#: off; at most 0.25 with a side view's arm 5 deg off).
_CONTRADICTED = 0.4
_HIDDEN_SHOWING = 0.15  # at most this fraction of the arm outside the rest of the body: hidden
_ARMS = ((0, 1, ("left_upper_arm", "left_forearm")), (4, 5, ("right_upper_arm", "right_forearm")))


@dataclass(frozen=True)
class Calibration:
    """The fitted correction of an automatic initialisation (see :func:`calibrate_init`).

    Attributes
    ----------
    pose : Pose
        The corrected pose of the initialisation frame (working pixels).
    correction : ndarray of shape (23,)
        ``PARAM_NAMES`` values: pelvis offset (px), lean (rad), log scale, joint offsets (rad), edge pad
        (px), joint slopes, yaw (rad), log thickness.
    frames : list of int
        The frames fitted.
    n_points : int
        Silhouette boundary points used, all frames together.
    fixed : list of int
        Arm joints (``JOINT_NAMES`` indices) measured in too few frames to be corrected.
    rms_before, rms_after : float
        Robust RMS distance (px) of the boundary points to the model's outline before and after.
    seconds : float
        Wall time of the calibration.
    """

    pose: Pose
    correction: np.ndarray
    frames: list[int]
    n_points: int
    fixed: list[int]
    rms_before: float
    rms_after: float
    seconds: float
    extra: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-able summary (degrees for the angles, a ratio for the scale)."""
        c = self.correction
        return {"frames": len(self.frames), "points": self.n_points, "fixed_joints": self.fixed,
                "offset_px": [round(float(c[0]), 3), round(float(c[1]), 3)],
                "lean_deg": round(math.degrees(c[2]), 3), "scale_ratio": round(math.exp(c[3]), 5),
                "joint_offsets_deg": [round(math.degrees(v), 3) for v in c[4:12]],
                "edge_pad_px": round(float(c[12]), 3), "yaw_deg": round(math.degrees(c[21]), 3),
                "thickness_ratio": round(math.exp(c[22]), 4),
                "rms_px_before": round(self.rms_before, 3), "rms_px_after": round(self.rms_after, 3),
                "seconds": round(self.seconds, 3)}


def _working_colour(frames: np.ndarray, idx: np.ndarray, size: tuple[int, int], gain: float) -> np.ndarray:
    """Frames ``idx`` as float32 ``(k, h, w, c)`` times ``gain`` at the working ``size`` (width, height)."""
    out = []
    for i in idx:
        f = np.asarray(frames[i])
        if f.ndim == 3 and f.shape[2] == 1:
            f = f[:, :, 0]
        f = (f[:, :, :3] if f.ndim == 3 else f).astype(np.float32)
        if (f.shape[1], f.shape[0]) != size:
            f = cv2.resize(f, size, interpolation=cv2.INTER_AREA)
        out.append(f if f.ndim == 3 else f[:, :, None])
    arr = np.stack(out)
    return arr * np.float32(gain) if gain != 1.0 else arr


def _boundary_points(mask: np.ndarray) -> np.ndarray:
    """Midpoints ``(n, 2)`` (x, y) between 4-neighbour pixels of which exactly one is in ``mask``."""
    m = mask.astype(np.int8)
    ys, xs = np.nonzero(m[:, 1:] != m[:, :-1])
    h_pts = np.stack([xs + 0.5, ys.astype(float)], 1)
    ys, xs = np.nonzero(m[1:] != m[:-1])
    v_pts = np.stack([xs.astype(float), ys + 0.5], 1)
    return np.concatenate([h_pts, v_pts])


class Silhouettes:
    """Foreground masks of a clip at the tracker's working resolution, against a background model.

    The background is the per-pixel mode of 25 frames spread over the clip and the threshold the
    noise-adaptive one of the automatic initialisation (:mod:`._silhouette`); noisy clips are blurred
    first. Masks are computed on demand and kept.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The clip (input pixels).
    working_size : (width, height)
        The tracker's working frame size.
    """

    def __init__(self, frames: np.ndarray, working_size: tuple[int, int]) -> None:
        self.frames = frames
        self.size = (int(working_size[0]), int(working_size[1]))
        n = len(frames)
        idx = np.unique(np.linspace(0, n - 1, min(n, _N_BACKGROUND)).round().astype(int))
        unit = np.asarray(frames[:1]).dtype.kind == "f" and float(np.nanmax(np.asarray(frames)[idx])) <= 1.0
        self.gain = 255.0 if unit else 1.0  # float images in [0, 1] are scaled to 0-255
        work = _working_colour(frames, idx, self.size, self.gain)
        bg = sil_mod.background(work)
        thr = sil_mod.threshold(np.stack([sil_mod.difference(f, bg) for f in work])[:, ::4, ::4],
                                work.shape[-1])
        self.noisy = thr > _NOISY_THRESHOLD
        if self.noisy:
            work = sil_mod.denoise(work)
            bg = sil_mod.background(work)
            thr = sil_mod.threshold(np.stack([sil_mod.difference(f, bg) for f in work])[:, ::4, ::4],
                                    work.shape[-1])
        self.background = bg
        self.threshold = float(thr)
        self._masks: dict[int, np.ndarray] = {}

    def mask(self, k: int) -> np.ndarray:
        """Cleaned foreground mask (h, w) of frame ``k`` (:meth:`foreground`, kept)."""
        if k not in self._masks:
            self._masks[k] = self.foreground(k)
        return self._masks[k]

    def foreground(self, k: int) -> np.ndarray:
        """:meth:`mask` of frame ``k``, computed anew and not kept (for a pass over every frame)."""
        img = _working_colour(self.frames, np.array([k]), self.size, self.gain)
        if self.noisy:
            img = sil_mod.denoise(img)
        return sil_mod.clean(sil_mod.difference(img[0], self.background) > self.threshold)

    def person(self, k: int, near: np.ndarray) -> sil_mod.Blob | None:
        """The foreground blob of frame ``k`` nearest ``near`` (x, y: the pelvis), or None."""
        return sil_mod.pick(sil_mod.blobs(self.mask(k), min_area=20), near=np.asarray(near, float))


class _Model:
    """The skeleton posed at tracked poses plus one shared correction; capsule outlines in pixels."""

    def __init__(self, skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, facing: str, yaw: float,
                 ref: int):
        self.skeleton = skeleton
        self.angles = angles
        self.ref = angles[ref].copy()
        self.root = root
        self.facing = facing
        self.yaw = yaw
        self.cy = math.cos(yaw)
        #: (n_seg,): the segments whose radii the thickness factor scales (all but the head)
        self.body = np.array([name != "head" for name in skeleton.segment_names])
        #: (n_seg, 8): whether each joint moves each segment
        self.moved = skeleton.chain.chain_mask

    def pose(self, k: int, q: np.ndarray) -> Pose:
        r = self.root[k]
        lean0 = math.atan2(math.tan(r[2]), self.cy) if abs(self.cy) > 1e-9 else float(r[2])
        return Pose(position=r[:2] + q[:2], scale=float(r[3] * math.exp(q[3])),
                    rotation=root_rotation(lean0 + q[2], facing=self.facing, yaw=self.yaw + q[21]),
                    angles=self.angles[k] + q[4:12] + q[13:21] * (self.angles[k] - self.ref),
                    facing=self.facing, yaw=self.yaw + q[21])

    def capsules(self, k: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Capsule axis ends ``(n_seg, 2, 2)`` and radii ``(n_seg,)`` in pixels (radii with the pad)."""
        ends, radii, _ = self.capsules_3d(k, q)
        return ends, radii

    def capsules_3d(self, k: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`capsules` and the image velocity ``(8, n_seg, 2, 2)`` of the ends per joint angle."""
        pose = self.pose(k, q)
        sk = self.skeleton
        G = sk.segment_poses(pose)
        ends = np.einsum("kij,kej->kei", G[:, :3, :3], sk.capsule_ends) + G[:, None, :3, 3]
        s = float(pose.scale)
        axes, centres = sk.chain.current_axes(pose.root, pose.angles)
        rel = ends[None] - centres[:, None, None, :]  # (8, n_seg, 2, 3)
        w = axes[:, None, None, :]
        vel = np.stack([w[..., 1] * rel[..., 2] - w[..., 2] * rel[..., 1],
                        w[..., 2] * rel[..., 0] - w[..., 0] * rel[..., 2]], axis=-1)  # (w x rel)[:2]
        vel *= s * self.moved.T[:, :, None, None]
        radii = sk.capsule_radii * s * np.where(self.body, math.exp(q[22]), 1.0) + q[12]
        return ends[:, :, :2] * s + np.asarray(pose.position, float), radii, vel


def _nearest(ends: np.ndarray, radii: np.ndarray, pts: np.ndarray):
    """Signed distance of ``pts`` to the union of capsules, the nearest capsule, its axis parameter
    and the unit normal (point minus closest axis point)."""
    a = ends[:, 0, None, :]
    d = ends[:, 1, None, :] - a
    dd = np.maximum((d * d).sum(-1), 1e-12)
    t = np.clip(((pts[None] - a) * d).sum(-1) / dd, 0.0, 1.0)
    diff = pts[None] - (a + t[..., None] * d)
    dist = np.sqrt((diff * diff).sum(-1))
    sd = dist - radii[:, None]
    k = np.argmin(sd, axis=0)
    cols = np.arange(pts.shape[0])
    nrm = diff[k, cols] / np.maximum(dist[k, cols], 1e-9)[:, None]
    return sd[k, cols], k, t[k, cols], nrm


def calibrate_init(
    silhouettes: Silhouettes,
    skeleton: Skeleton,
    angles: np.ndarray,
    root: np.ndarray,
    *,
    facing: str,
    yaw: float,
    init_frame: int,
    known: np.ndarray | None = None,
    n_frames: int = _N_FRAMES,
    max_iter: int = 8,
) -> Calibration:
    """Fit one correction of the tracked poses to the silhouettes of ``n_frames`` frames.

    The correction is a pelvis offset, a trunk-lean offset, a scale factor and a yaw offset shared by
    all frames, per joint an offset plus a slope in the joint's tracked change from the initialisation
    frame (the tracker's error with a wrong skeleton grows with the angle travelled), the pad of the
    silhouette's edge over the capsules' radii and a factor on the radii (all but the head's; only the
    fit uses it, the tracker's skeleton keeps its radii). Gauss-Newton on the boundary points'
    distances, with Huber weights (0.5 px) and weak priors on the joint offsets (1 deg) and slopes (0.1).

    Parameters
    ----------
    silhouettes : Silhouettes
        The clip's foreground masks.
    skeleton : Skeleton
        The tracker's skeleton.
    angles : ndarray of shape (n, 8)
        Tracked joint angles (radians); NaN where unknown (interpolated from the joint's other frames).
    root : ndarray of shape (n, 4)
        Tracked ``[x_px, y_px, trunk, scale]`` in working pixels (NaN where lost; those frames are not
        fitted).
    facing : {'left', 'right'}
    yaw : float
        The tracker's yaw (radians).
    init_frame : int
        The initialisation frame (always fitted; the returned pose is its corrected pose).
    known : ndarray of bool, shape (n, 8), optional
        Which angles were measured (default: the finite ones); the others (a hidden limb's held or
        bridged values) place the limb but do not inform its correction.
    n_frames : int
        Frames fitted, spread evenly over the tracked frames.
    max_iter : int, default 8
        Gauss-Newton iterations at most.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        If the initialisation frame has no tracked pose, or fewer than 5 frames show a silhouette
        boundary near the tracked figure.
    """
    t0 = time.perf_counter()
    angles = np.asarray(angles, float)
    known = np.isfinite(angles) if known is None else np.asarray(known, bool) & np.isfinite(angles)
    angles = _interpolate_gaps(angles)
    root = np.asarray(root, float)
    ok = np.isfinite(root).all(axis=1) & np.isfinite(angles).all(axis=1)
    ok[:init_frame] = False
    if not ok[init_frame]:
        raise ValueError(f"the initialisation frame {init_frame} has no tracked pose")
    tracked = np.flatnonzero(ok)
    pick = np.unique(np.r_[init_frame, tracked[np.linspace(0, len(tracked) - 1, min(n_frames, len(tracked)))
                                             .round().astype(int)]])
    model = _Model(skeleton, np.nan_to_num(angles), np.nan_to_num(root), facing, yaw, init_frame)
    q0 = np.zeros(_N_PARAMS)
    q0[12] = _START_PAD
    h, w = silhouettes.background.shape[:2]
    points, frames_used = [], []
    for k in pick:
        ends, radii = model.capsules(int(k), q0)
        margin = 3.0 + 0.5 * float(radii.max())
        x0 = int(max(np.floor(ends[..., 0].min() - margin), 0))
        y0 = int(max(np.floor(ends[..., 1].min() - margin), 0))
        x1 = int(min(np.ceil(ends[..., 0].max() + margin), w))
        y1 = int(min(np.ceil(ends[..., 1].max() + margin), h))
        if x1 - x0 < 4 or y1 - y0 < 4:
            continue
        found = sil_mod.blobs(silhouettes.mask(int(k))[y0:y1, x0:x1], min_area=20)
        blob = sil_mod.pick(found, near=np.asarray(model.pose(int(k), q0).position) - [x0, y0])
        if blob is None:
            continue
        pts = _boundary_points(blob.mask)
        # drop points on the box's edge (the silhouette may go on beyond it) and far from the model
        inner = ((pts[:, 0] > 0.5) & (pts[:, 0] < x1 - x0 - 1.5) & (pts[:, 1] > 0.5)
                 & (pts[:, 1] < y1 - y0 - 1.5))
        pts = pts[inner] + [x0, y0]
        sd, *_ = _nearest(ends, radii, pts)
        pts = pts[np.abs(sd) < margin]
        if len(pts) > _MAX_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, _MAX_POINTS).round().astype(int)]
        if len(pts) >= 20:
            points.append(pts)
            frames_used.append(int(k))
    if not points:
        raise ValueError("no silhouette boundary found near the tracked figure in any calibration frame")
    if len(points) < _MIN_FRAMES:
        raise ValueError(f"the silhouette boundary was found in {len(points)} calibration frame(s); at least "
                         f"{_MIN_FRAMES} are needed to separate the pose error from the motion")
    h_fd = 1e-6
    fd_params = (2, 21)  # lean and yaw by finite differences of the capsule ends; the rest analytic
    rel = [model.angles[k] - model.ref for k in frames_used]
    # A hidden limb's angles are a guess: in those frames the limb neither informs its own correction nor,
    # through the boundary points nearest to it, any other. An arm measured in too few of the frames (a
    # far arm, behind the trunk most of the stride) is left as tracked: its few frames disagree (measured
    # up to 15 deg). A leg is hidden only where the legs cross; one flagged in most frames is misfit by
    # the start pose, which is what the correction mends.
    rare = (known[frames_used].sum(axis=0) < max(_MIN_FRAMES, _MIN_KNOWN * len(frames_used))) & _ARM_JOINTS
    known = known & ~rare[None, :]
    seen = [known[k].astype(float) for k in frames_used]
    guessed = [_segments_of_joints(skeleton, ~known[k]) for k in frames_used]

    def evaluate(q: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        res_l, jac_l = [], []
        for k, pts, dth, vis, off in zip(frames_used, points, rel, seen, guessed):
            if not with_jac:
                ends, radii = model.capsules(k, q)
            else:
                ends, radii, vel = model.capsules_3d(k, q)
            sd, seg, t, nrm = _nearest(ends, radii, pts)
            if off.any():
                sd = np.where(off[seg], 0.0, sd)
            res_l.append(sd)
            if not with_jac:
                continue
            J = np.empty((len(pts), _N_PARAMS))
            J[:, 0], J[:, 1] = -nrm[:, 0], -nrm[:, 1]  # the pelvis offset moves every end by one pixel
            pos = np.asarray(model.pose(k, q).position)
            de = ends[seg] - pos  # d ends / d log scale; d radii / d log scale = radii - pad
            dc = (1 - t)[:, None] * de[:, 0] + t[:, None] * de[:, 1]
            J[:, 3] = -(nrm * dc).sum(1) - (radii[seg] - q[12])
            J[:, 22] = -(radii[seg] - q[12]) * model.body[seg]
            vs = vel[:, seg]  # (8, n, 2, 2)
            dc8 = (1 - t)[None, :, None] * vs[:, :, 0] + t[None, :, None] * vs[:, :, 1]
            J[:, 4:12] = -(nrm[None] * dc8).sum(-1).T
            for j in fd_params:
                qj = q.copy()
                qj[j] += h_fd
                e2, r2 = model.capsules(k, qj)
                de = (e2 - ends)[seg] / h_fd  # (n, 2, 2)
                dr = (r2 - radii)[seg] / h_fd
                dc = (1 - t)[:, None] * de[:, 0] + t[:, None] * de[:, 1]
                J[:, j] = -(nrm * dc).sum(1) - dr
            J[:, 12] = -1.0
            J[:, 4:12] *= vis[None, :]
            if off.any():
                J[off[seg]] = 0.0
            J[:, 13:21] = J[:, 4:12] * dth[None, :]
            jac_l.append(J)
        return np.concatenate(res_l), (np.concatenate(jac_l) if with_jac else None)

    x_scale = np.r_[0.5, 0.5, 0.005, 0.005, [0.01] * 8, 0.1, [0.02] * 8, 0.02, 0.05]
    q = q0.copy()
    r0, _ = evaluate(q, False)
    n_iter = 0
    while n_iter < max_iter:
        n_iter += 1
        r, J = evaluate(q, True)
        assert J is not None
        wts = np.minimum(1.0, _HUBER / np.maximum(np.abs(r), 1e-12))
        Js = J * x_scale[None, :]
        A = (Js * wts[:, None]).T @ Js
        g = (Js * wts[:, None]).T @ r
        # weak priors on the joint offsets and slopes: a joint the silhouettes do not show stays put
        A[_PRIOR_INDEX, _PRIOR_INDEX] += (x_scale[_PRIOR_INDEX] / _PRIOR_SIGMA) ** 2
        g[_PRIOR_INDEX] += x_scale[_PRIOR_INDEX] * q[_PRIOR_INDEX] / _PRIOR_SIGMA**2
        A[np.diag_indices_from(A)] += 1e-6 * np.trace(A) / len(A) + 1e-9
        step = -np.linalg.solve(A, g) * x_scale
        q = q + step
        if np.all(np.abs(step) < 1e-3 * x_scale):
            break
    r_end, _ = evaluate(q, False)
    cal = Calibration(pose=model.pose(init_frame, q), correction=q, frames=frames_used,
                      n_points=int(sum(len(p) for p in points)), fixed=[int(j) for j in np.flatnonzero(rare)],
                      rms_before=_robust_rms(r0),
                      rms_after=_robust_rms(r_end), seconds=time.perf_counter() - t0,
                      extra={"iterations": n_iter, "threshold": silhouettes.threshold})
    logger.debug("init calibration: %s", cal.summary())
    return cal


def _draw_capsules(ends: np.ndarray, radii: np.ndarray, shape: tuple[int, int], origin: np.ndarray
                   ) -> np.ndarray:
    """Boolean mask ``shape`` of the capsules (pixel ends ``(k, 2, 2)`` and radii ``(k,)``) drawn from
    ``origin`` (x, y)."""
    canvas = np.zeros(shape, np.uint8)
    pts = np.round((ends - origin) * 16).astype(np.int64)
    for (a, b), r in zip(pts, radii):
        th = max(1, int(round(2 * float(r))))
        cv2.line(canvas, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, th, cv2.LINE_8, 4)
    return canvas.astype(bool)


def place_unseen_arms(
    silhouettes: Silhouettes,
    skeleton: Skeleton,
    pose: Pose,
    frame: int,
    arms: list[int],
    *,
    thickness: float = 1.0,
    pad: float = _START_PAD,
) -> tuple[Pose, list[dict]]:
    """Move an arm that the silhouette shows hidden, but the fit drew over the background, out of sight.

    The calibration cannot correct an arm seen in few of its frames (a far arm behind the trunk most of
    the stride), so such an arm keeps the silhouette fit's pose of the initialisation frame, which a
    side-view fit of an oblique view can place well off (a 150-frame walk at yaw 30 deg: 22 / 20 deg,
    the arm drawn over the background behind the trunk). The tracker takes the arm's appearance from
    that frame and follows the wrong template wherever the arm shows later (measured 9-10 deg off in 54
    % of the frames). Here each arm's (shoulder, elbow) poses on a 5-degree grid are scored by the
    pixels where the skeleton's capsules (the calibrated thickness and edge pad) and the silhouette
    disagree. When the poses that explain the silhouette as well as the best one (within 1 % of the
    arm's area) cover a wide region (at least 20 grid poses: the arm can be anywhere behind the trunk)
    and the fitted pose explains it worse by a tenth of the arm's area or more (it sticks out where
    there is no foreground), the arm is moved to the tie nearest their mean: hidden, so that the
    tracker learns no appearance for it and reports it unknown until it is seen. A visible arm (few
    ties) is left as fitted, this coarse score placing it less accurately (measured 2-8 deg) than the
    fit, unless the silhouette contradicts the fit (it explains it worse than the best grid pose by
    0.4 of the arm's area or more: measured 0.52-0.72 on four oblique walks whose far arm was fitted
    8-15 / 10-25 deg off, at most 0.25 for a side view's arm 5 deg off): then it is moved to the grid
    pose that shows least of it (at most 15 % outside the rest of the body), learned nowhere rather
    than from a wrong pose (those walks reported it 8-14 / 8-23 deg off in their first 2-4 frames).

    Parameters
    ----------
    silhouettes : Silhouettes
    skeleton : Skeleton
    pose : Pose
        The calibrated pose of the initialisation frame (working pixels).
    frame : int
        The initialisation frame.
    arms : list of int
        ``JOINT_NAMES`` index of each arm's shoulder to consider (the calibration's fixed arms).
    thickness : float, default 1
        Factor on every radius but the head's (the calibration's ``thickness_ratio``).
    pad : float
        Edge pad of the silhouette over the radii, pixels (the calibration's ``edge_pad_px``).

    Returns
    -------
    pose : Pose
        ``pose`` with the arms moved (the same object when none is).
    report : list of dict
        Per arm considered: its shoulder's name, the ties, the excess (pixels), the arm's area (pixels),
        whether it was moved and the angles before and after (degrees).
    """
    names = skeleton.segment_names
    body = np.array([nm != "head" for nm in names])
    blob = silhouettes.person(int(frame), pose.position)
    if blob is None:
        return pose, []

    def capsules(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                 facing=pose.facing, yaw=pose.yaw)
        G = skeleton.segment_poses(p)
        ends = np.einsum("kij,kej->kei", G[:, :3, :3], skeleton.capsule_ends) + G[:, None, :3, 3]
        s = float(pose.scale)
        radii = skeleton.capsule_radii * s * np.where(body, thickness, 1.0) + pad
        return ends[:, :, :2] * s + np.asarray(pose.position, float), radii

    ends, radii = capsules(pose.angles)
    h, w = blob.mask.shape
    report: list[dict] = []
    angles = pose.angles.copy()
    for j1, j2, segs in _ARMS:
        if j1 not in arms:
            continue
        ks = [names.index(nm) for nm in segs]
        m = float(sum(np.linalg.norm(ends[k, 1] - ends[k, 0]) + radii[k] for k in ks)) + 3.0  # its reach
        x0, y0 = int(max(np.floor(ends[..., 0].min() - m), 0)), int(max(np.floor(ends[..., 1].min() - m), 0))
        x1, y1 = int(min(np.ceil(ends[..., 0].max() + m), w)), int(min(np.ceil(ends[..., 1].max() + m), h))
        shape, origin = (y1 - y0, x1 - x0), np.array([x0, y0], float)
        target = blob.mask[y0:y1, x0:x1]
        others = [k for k in range(len(names)) if k not in ks]
        rest = _draw_capsules(ends[others], radii[others], shape, origin)

        def score(a: np.ndarray, ks: list[int] = ks, rest: np.ndarray = rest, target: np.ndarray = target,
                  shape: tuple[int, int] = shape, origin: np.ndarray = origin) -> tuple[int, float]:
            """Pixels where the model and the silhouette disagree; the arm's fraction outside the rest."""
            e, r = capsules(a)
            arm = _draw_capsules(e[ks], r[ks], shape, origin)
            showing = np.count_nonzero(arm & ~rest) / max(int(np.count_nonzero(arm)), 1)
            return int(np.count_nonzero((rest | arm) ^ target)), float(showing)

        scores = np.empty((len(_ARM_GRID), 2))
        for g, (u, v) in enumerate(_ARM_GRID):
            a = angles.copy()
            a[j1], a[j2] = u, v
            scores[g] = score(a)
        now, shows = score(angles)
        costs = scores[:, 0]
        best = min(float(costs.min()), float(now))
        area = float(sum(2 * radii[k] * np.linalg.norm(ends[k, 1] - ends[k, 0]) + math.pi * radii[k] ** 2
                         for k in ks))
        tie = costs <= best + _TIE * area
        ties = _ARM_GRID[tie]
        hideable = ties if len(ties) >= _MIN_TIES else np.zeros((0, 2))
        if not len(hideable) and now - best >= _CONTRADICTED * area:
            # the silhouette contradicts the fit, and this coarse score cannot place the arm well enough
            # (measured 2-8 deg off): hidden, the arm is learned nowhere rather than from a wrong pose
            least = scores[:, 1] <= scores[:, 1].min() + 0.02
            if scores[:, 1].min() <= _HIDDEN_SHOWING:
                hideable = _ARM_GRID[least][np.argsort(costs[least])[:1]]
        before = np.degrees(angles[[j1, j2]])
        moved = False
        if len(hideable) and now - best >= _OVERHANG * area:
            target = hideable[np.argmin(np.abs(hideable - hideable.mean(axis=0)).sum(axis=1))]
            moved = not np.allclose(target, angles[[j1, j2]])
            angles[j1], angles[j2] = target
        report.append({"shoulder": JOINT_NAMES[j1], "ties": int(len(ties)), "excess_px": round(now - best, 1),
                       "area_px": round(area, 1), "showing": round(shows, 3),
                       "least_showing_tie": round(float(scores[tie, 1].min()) if tie.any() else 1.0, 3),
                       "moved": bool(moved),
                       "before_deg": [round(float(v), 2) for v in before],
                       "after_deg": [round(float(v), 2) for v in np.degrees(angles[[j1, j2]])]})
    if not any(r["moved"] for r in report):
        return pose, report
    return Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                facing=pose.facing, yaw=pose.yaw), report


def _segments_of_joints(skeleton: Skeleton, joints: np.ndarray) -> np.ndarray:
    """Boolean (n_segments,): the segments moved by any of the flagged ``joints`` (8,)."""
    return np.any(skeleton.chain.chain_mask[:, np.asarray(joints, dtype=bool)], axis=1)


def _robust_rms(r: np.ndarray) -> float:
    """RMS with each residual capped at 2 px (outliers count as 2 px)."""
    return float(np.sqrt(np.mean(np.minimum(r * r, 4.0))))


def _interpolate_gaps(angles: np.ndarray) -> np.ndarray:
    """Each joint's NaN frames linearly interpolated (held at the ends) from its known frames."""
    out = angles.copy()
    t = np.arange(len(out))
    for j in range(out.shape[1]):
        known = np.isfinite(out[:, j])
        if known.any() and not known.all():
            out[~known, j] = np.interp(t[~known], t[known], out[known, j])
    return out


#: What one tracking pass returns to :func:`refine_auto_init`: the skeleton, the joint angles (n, 8),
#: which of them were measured (n, 8), the root (n, 4, working pixels), the yaw (radians), the facing.
TrackPass = tuple[Skeleton, np.ndarray, np.ndarray, np.ndarray, float, str]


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
        skeleton, angles, known, root, yaw, facing = track(kp, kp.frame + window)
        t_track = time.perf_counter() - t0
        cal = calibrate_init(silhouettes, skeleton, angles, root, facing=facing, yaw=yaw, init_frame=kp.frame,
                             known=known)
        summary = cal.summary() | {"track_seconds": round(t_track, 3)}
        if cal.rms_before > 1.2 * best_rms:  # the last correction made the tracking clearly worse: undo it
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
