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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..._jit import compiled
from ...body import Pose, Skeleton
from ...conventions import JOINT_NAMES
from ..foreground import _background as sil_mod
from ._corrected import (
    CorrectedPoses,
    compiled_frame_terms,
    frame_terms_jit,
    nearest_capsule,
    signed_distances,
)

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["Calibration", "calibrate_init", "PARAM_NAMES", "START_PAD"]

logger = logging.getLogger(__name__)

_MAX_POINTS = 600  # boundary points kept per frame
_MIN_BLOB_AREA = 20  # px: smaller foreground blobs are not a person
_N_FRAMES = 23  # frames fitted per calibration
_MIN_FRAMES = 5  # fewer usable frames: no calibration
_MIN_KNOWN = 0.4  # an arm measured in fewer of the fitted frames than this fraction keeps its angles
_ARM_JOINTS = np.array([name.split("_")[1] in ("shoulder", "elbow") for name in JOINT_NAMES])
START_PAD = 0.4  # px: a threshold of ~10 % of the contrast keeps ~0.4 px of an anti-aliased edge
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


def _boundary_points(mask: np.ndarray) -> np.ndarray:
    """Midpoints ``(n, 2)`` (x, y) between 4-neighbour pixels of which exactly one is in ``mask``."""
    m = mask.astype(np.int8)
    ys, xs = np.nonzero(m[:, 1:] != m[:, :-1])
    h_pts = np.stack([xs + 0.5, ys.astype(float)], 1)
    ys, xs = np.nonzero(m[1:] != m[:-1])
    v_pts = np.stack([xs.astype(float), ys + 0.5], 1)
    return np.concatenate([h_pts, v_pts])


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

    The correction (:data:`PARAM_NAMES`): pelvis offset, lean, scale and yaw offsets shared by all frames,
    per joint an offset plus a slope in its tracked change from the initialisation frame, the edge pad
    and a factor on the radii. Gauss-Newton on the boundary points' distances, Huber weights (0.5 px),
    weak priors on the joint offsets (1 deg) and slopes (0.1).

    Parameters
    ----------
    silhouettes : Silhouettes
        The clip's foreground masks.
    skeleton : Skeleton
        The tracker's skeleton.
    angles, root : ndarray of shape (n, 8), (n, 4)
        Tracked joint angles (radians; NaN where unknown: interpolated) and ``[x_px, y_px, trunk,
        scale]`` in working pixels (NaN where lost: not fitted).
    facing, yaw, init_frame : str, float, int
        The tracker's facing and yaw (radians), and the initialisation frame (always fitted; the
        returned pose is its corrected pose).
    known : ndarray of bool, shape (n, 8), optional
        Which angles were measured (default: the finite ones); the others place a limb but do not
        inform its correction.
    n_frames, max_iter : int
        Frames fitted (spread evenly over the tracked frames); Gauss-Newton iterations at most.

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
    pick = _picked_frames(root, angles, init_frame, n_frames)
    model = CorrectedPoses(skeleton, np.nan_to_num(angles), np.nan_to_num(root), facing, yaw, init_frame)
    q0 = np.zeros(_N_PARAMS)
    q0[12] = START_PAD
    points, frames_used = _boundary_samples(silhouettes, model, pick, q0)
    rel = [model.angles[k] - model.ref for k in frames_used]
    rare, seen, guessed = _measured(skeleton, known, frames_used)

    def evaluate(q: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        res_l, jac_l = [], []
        for k, pts, dth, vis, off in zip(frames_used, points, rel, seen, guessed):
            r, J = _frame_terms(model, k, pts, dth, vis, off, q, with_jac)
            res_l.append(r)
            if J is not None:
                jac_l.append(J)
        return np.concatenate(res_l), (np.concatenate(jac_l) if with_jac else None)

    r0, _ = evaluate(q0, False)
    q, n_iter = _solve(evaluate, q0, max_iter)
    r_end, _ = evaluate(q, False)
    cal = Calibration(pose=model.pose(init_frame, q), correction=q, frames=frames_used,
                      n_points=int(sum(len(p) for p in points)), fixed=[int(j) for j in np.flatnonzero(rare)],
                      rms_before=_robust_rms(r0),
                      rms_after=_robust_rms(r_end), seconds=time.perf_counter() - t0,
                      extra={"iterations": n_iter, "threshold": silhouettes.threshold})
    logger.debug("init calibration: %s", cal.summary())
    return cal


def _picked_frames(root: np.ndarray, angles: np.ndarray, init_frame: int, n_frames: int) -> np.ndarray:
    """The initialisation frame and ``n_frames`` tracked frames from it on, spread evenly."""
    ok = np.isfinite(root).all(axis=1) & np.isfinite(angles).all(axis=1)
    ok[:init_frame] = False
    if not ok[init_frame]:
        raise ValueError(f"the initialisation frame {init_frame} has no tracked pose")
    tracked = np.flatnonzero(ok)
    return np.unique(np.r_[init_frame, tracked[np.linspace(0, len(tracked) - 1, min(n_frames, len(tracked)))
                                               .round().astype(int)]])


def _measured(skeleton: Skeleton, known: np.ndarray, frames_used: list[int]
              ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """The arms left as tracked (measured in too few frames), and per fitted frame the joints that inform
    the correction and the segments whose boundary points do not count.

    A hidden limb's angles are a guess: in those frames the limb neither informs its own correction nor,
    through the boundary points nearest to it, any other. An arm measured in too few of the frames (a far
    arm, behind the trunk most of the stride) is left as tracked: its few frames disagree (measured up to
    15 deg). A leg is hidden only where the legs cross; one flagged in most frames is misfit by the start
    pose, which is what the correction mends.
    """
    rare = (known[frames_used].sum(axis=0) < max(_MIN_FRAMES, _MIN_KNOWN * len(frames_used))) & _ARM_JOINTS
    known = known & ~rare[None, :]
    seen = [known[k].astype(float) for k in frames_used]
    guessed = [_segments_of_joints(skeleton, ~known[k]) for k in frames_used]
    return rare, seen, guessed


#: parameter scales of the Gauss-Newton step (px, rad, log units; see :data:`PARAM_NAMES`)
_X_SCALE = np.r_[0.5, 0.5, 0.005, 0.005, [0.01] * 8, 0.1, [0.02] * 8, 0.02, 0.05]
_FD_STEP = 1e-6  # finite-difference step of the lean and the yaw
_FD_PARAMS = (2, 21)  # lean and yaw by finite differences of the capsule ends; the rest analytic
_FD_COLS = np.array(_FD_PARAMS, dtype=np.int64)
_MIN_BOUNDARY = 20  # a frame needs this many boundary points near the model to be fitted
_BOX_MARGIN = 3.0  # px (plus half the largest radius) around the model where the boundary is taken


def _boundary_samples(silhouettes: Silhouettes, model: CorrectedPoses, pick: np.ndarray, q0: np.ndarray
                      ) -> tuple[list[np.ndarray], list[int]]:
    """Per picked frame with a silhouette blob at the model: its boundary points near the model."""
    h, w = silhouettes.background.shape[:2]
    points, frames_used = [], []
    for k in pick:
        ends, radii = model.capsules(int(k), q0)
        margin = _BOX_MARGIN + 0.5 * float(radii.max())
        x0 = int(max(np.floor(ends[..., 0].min() - margin), 0))
        y0 = int(max(np.floor(ends[..., 1].min() - margin), 0))
        x1 = int(min(np.ceil(ends[..., 0].max() + margin), w))
        y1 = int(min(np.ceil(ends[..., 1].max() + margin), h))
        if x1 - x0 < 4 or y1 - y0 < 4:
            continue
        found = sil_mod.blobs(silhouettes.mask(int(k))[y0:y1, x0:x1], min_area=_MIN_BLOB_AREA)
        blob = sil_mod.pick(found, near=np.asarray(model.pose(int(k), q0).position) - [x0, y0])
        if blob is None:
            continue
        pts = _boundary_points(blob.mask)
        # drop points on the box's edge (the silhouette may go on beyond it) and far from the model
        inner = ((pts[:, 0] > 0.5) & (pts[:, 0] < x1 - x0 - 1.5) & (pts[:, 1] > 0.5)
                 & (pts[:, 1] < y1 - y0 - 1.5))
        pts = pts[inner] + [x0, y0]
        sd = signed_distances(ends, radii, pts)
        pts = pts[np.abs(sd) < margin]
        if len(pts) > _MAX_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, _MAX_POINTS).round().astype(int)]
        if len(pts) >= _MIN_BOUNDARY:
            points.append(pts)
            frames_used.append(int(k))
    if not points:
        raise ValueError("no silhouette boundary found near the tracked figure in any calibration frame")
    if len(points) < _MIN_FRAMES:
        raise ValueError(f"the silhouette boundary was found in {len(points)} calibration frame(s); at least "
                         f"{_MIN_FRAMES} are needed to separate the pose error from the motion")
    return points, frames_used


def _frame_terms(model: CorrectedPoses, k: int, pts: np.ndarray, dth: np.ndarray, vis: np.ndarray,
                 off: np.ndarray, q: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Frame ``k``'s residuals (signed distances of its boundary points to the model's outline; 0 near a
    guessed limb) and, ``with_jac``, their Jacobian in the correction ``q`` (compiled where Numba is:
    :func:`._corrected.frame_terms_jit`, the same values)."""
    kernel = compiled(frame_terms_jit)
    if kernel is not None:
        return compiled_frame_terms(kernel, model, k, pts, (dth, vis, off), q, with_jac, _FD_COLS, _FD_STEP)
    if not with_jac:
        ends, radii = model.capsules(k, q)
    else:
        ends, radii, vel = model.capsules_3d(k, q)
    sd, seg, t, nrm = nearest_capsule(ends, radii, pts)
    if off.any():
        sd = np.where(off[seg], 0.0, sd)
    if not with_jac:
        return sd, None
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
    for j in _FD_PARAMS:
        qj = q.copy()
        qj[j] += _FD_STEP
        e2, r2 = model.capsules(k, qj)
        de = (e2 - ends)[seg] / _FD_STEP  # (n, 2, 2)
        dr = (r2 - radii)[seg] / _FD_STEP
        dc = (1 - t)[:, None] * de[:, 0] + t[:, None] * de[:, 1]
        J[:, j] = -(nrm * dc).sum(1) - dr
    J[:, 12] = -1.0
    J[:, 4:12] *= vis[None, :]
    if off.any():
        J[off[seg]] = 0.0
    J[:, 13:21] = J[:, 4:12] * dth[None, :]
    return sd, J


def _solve(evaluate, q0: np.ndarray, max_iter: int) -> tuple[np.ndarray, int]:
    """Gauss-Newton with Huber weights and the weak priors on the joint offsets and slopes (a joint the
    silhouettes do not show stays put); the correction and the iterations taken."""
    x_scale = _X_SCALE
    q = q0.copy()
    n_iter = 0
    while n_iter < max_iter:
        n_iter += 1
        r, J = evaluate(q, True)
        assert J is not None
        wts = np.minimum(1.0, _HUBER / np.maximum(np.abs(r), 1e-12))
        Js = J * x_scale[None, :]
        A = (Js * wts[:, None]).T @ Js
        g = (Js * wts[:, None]).T @ r
        A[_PRIOR_INDEX, _PRIOR_INDEX] += (x_scale[_PRIOR_INDEX] / _PRIOR_SIGMA) ** 2
        g[_PRIOR_INDEX] += x_scale[_PRIOR_INDEX] * q[_PRIOR_INDEX] / _PRIOR_SIGMA**2
        A[np.diag_indices_from(A)] += 1e-6 * np.trace(A) / len(A) + 1e-9
        step = -np.linalg.solve(A, g) * x_scale
        q = q + step
        if np.all(np.abs(step) < 1e-3 * x_scale):
            break
    return q, n_iter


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


