"""Leg hypotheses scored on the person's foreground, one frame at a time (the leg-fit stage, :mod:`._legfit`).

With the root and trunk as tracked, each leg is a thigh, a shank and a foot swinging in the body's
sagittal plane. A grid of single-leg configurations (hip flexion x knee flexion, :class:`LegGrid`) is
drawn for both legs as anti-aliased capsules (the tracked skeleton's radii) on a crop of the frame below the
pelvis, and every pair of a left and a right configuration is scored against the foreground there at
once: the log-likelihood ratio of the mask's pixels under the two legs (a pixel covered by either is
the person's with probability :data:`P_LEG`, one covered by neither is with :data:`P_OTHER`). The
union of two soft masks is ``a + b - a b``, so the pair score is a matrix product
(:func:`pair_scores`). Pixels above the pelvis, off the chosen person's box and in the cast shadow
(:mod:`._shadow`) are not read as the legs' (above: the trunk; off the box: another person).

Convention: working pixels (the tracker's), angles in radians, ``JOINT_NAMES`` columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...body import Skeleton

__all__ = ["LegGrid", "LegFrame", "Crop", "leg_frames", "leg_points", "leg_crop", "draw_legs", "frame_masks",
           "leg_area",
           "pair_scores", "P_LEG",
           "P_OTHER", "TARGET_LEG_PX"]

#: a pixel inside a leg's capsules is on the foreground with this probability (the capsules are a model
#: of the leg: its rim and a loose trouser fold fall outside or inside by a pixel)
P_LEG = 0.9
#: a pixel below the pelvis covered by neither leg is on the foreground with this probability (the
#: shirt's hem, a hand, a shadow the colour rule misses)
P_OTHER = 0.2
#: the crop is sampled every this-many px so that the leg (thigh plus shank) is about this many samples
#: long: finer adds cost (the pair scores are a matrix product over the samples), not information
TARGET_LEG_PX = 24.0
#: the crop reaches this many leg lengths ahead of and behind the hips, and below them
_REACH_SIDE, _REACH_DOWN = 1.15, 1.25
#: the pelvis row less this share of a thigh: above it the trunk and the hem, not the legs
_ABOVE_HIP = 0.15
#: hip and knee flexion grids (degrees): the walking and running range of the mocap with a margin
#: (hips -25..50, knees 0..110 in the gait prior's takes), steps under half the 20-deg "wrong" limit
HIP_RANGE_DEG, HIP_STEP_DEG = (-42.0, 72.0), 6.0
KNEE_RANGE_DEG, KNEE_STEP_DEG = (0.0, 120.0), 10.0


@dataclass(frozen=True, eq=False)
class LegGrid:
    """Single-leg configurations: hip and knee flexion (radians) of each, ``(m,)`` each."""

    hip: np.ndarray
    knee: np.ndarray

    @classmethod
    def default(cls, coarse: int = 1) -> LegGrid:
        """The grid of :data:`HIP_STEP_DEG` by :data:`KNEE_STEP_DEG`, or ``coarse`` times both steps."""
        h = np.radians(np.arange(HIP_RANGE_DEG[0], HIP_RANGE_DEG[1] + 1e-9, coarse * HIP_STEP_DEG))
        k = np.radians(np.arange(KNEE_RANGE_DEG[0], KNEE_RANGE_DEG[1] + 1e-9, coarse * KNEE_STEP_DEG))
        hh, kk = np.meshgrid(h, k, indexing="ij")
        return cls(hh.ravel(), kk.ravel())

    def __len__(self) -> int:
        return len(self.hip)

    def distance_deg(self) -> np.ndarray:
        """``(m, m)``: how far two configurations' segments are apart in the image's sagittal plane,
        degrees: the larger of the thighs' and the shanks' angle differences."""
        thigh = np.degrees(self.hip)
        shank = np.degrees(self.hip - self.knee)
        return np.maximum(np.abs(thigh[:, None] - thigh[None]), np.abs(shank[:, None] - shank[None]))


@dataclass(frozen=True, eq=False)
class LegFrame:
    """One frame's legs as the image sees them: each leg's hip (2, 2: left, right; working px) and the
    map of the body's sagittal plane (forward, up; thigh lengths) to the image (2, 2, 2 per leg)."""

    hips: np.ndarray
    maps: np.ndarray

    @property
    def thigh_px(self) -> float:
        """The thigh's length in the image (px; the maps' mean gain)."""
        return float(np.sqrt(abs(np.linalg.det(self.maps[0]))))

    def moved(self, forward: float, scale: float) -> LegFrame:
        """The legs hung ``forward`` thigh lengths ahead of the hips as tracked (along the body's forward
        axis) and ``scale`` times as long: a root hypothesis (the tracked pelvis sits a few px off the
        person, and its scale drifts, on the renders)."""
        ahead = 0.5 * (self.maps[0][:, 0] + self.maps[1][:, 0])
        return LegFrame(self.hips + forward * ahead[None, :], self.maps * scale)


def leg_frames(skeleton: Skeleton, angles: np.ndarray, root: np.ndarray, *, facing: str, yaw: float,
               factor: float, frames: np.ndarray) -> list[LegFrame | None]:
    """Each frame's :class:`LegFrame` from the tracked root and trunk (None where the root is unknown).

    The legs hinge about the body's lateral axis, so a leg point ``(u, v)`` in the sagittal plane (thigh
    lengths, forward and up from the hip) lands at ``hip + M (u, v)`` under the scaled orthographic
    camera: ``M`` is read off two poses of the skeleton (thighs straight down, thighs forward)."""
    out: list[LegFrame | None] = [None] * len(angles)
    idx = [t for t in frames if np.all(np.isfinite(root[t]))]
    if not idx:
        return out
    a = np.repeat(np.nan_to_num(np.asarray(angles, float)[idx]), 2, axis=0)
    a[:, [2, 3, 6, 7]] = 0.0
    a[1::2, [2, 6]] = math.pi / 2
    kp = skeleton.pose_keypoints(a, np.repeat(np.asarray(root, float)[idx], 2, axis=0), facing=facing,
                                 yaw=yaw) * factor
    thigh = float(skeleton.geometry["thigh"])
    for n, t in enumerate(idx):
        down, fwd = kp[2 * n], kp[2 * n + 1]
        hips = np.array([down[6], down[12]])
        maps = np.empty((2, 2, 2))
        for s, (h, k) in enumerate(((6, 7), (12, 13))):
            maps[s, :, 0] = (fwd[k] - fwd[h]) / thigh
            maps[s, :, 1] = -(down[k] - down[h]) / thigh
        out[t] = LegFrame(hips, maps)
    return out


def leg_points(skeleton: Skeleton, hip: np.ndarray, knee: np.ndarray) -> np.ndarray:
    """``(m, 4, 2)``: the hip, knee, ankle and toe of legs at hip and knee flexions ``(m,)`` in the
    sagittal plane (forward, up; thigh lengths), the hip at the origin (the foot at right angles to the
    shank, as the skeleton's rest pose has it)."""
    g = skeleton.geometry
    lt, ls, lf = g["thigh"] / g["thigh"], g["shank"] / g["thigh"], g["foot"] / g["thigh"]
    shank = hip - knee
    pts = np.zeros((len(hip), 4, 2))
    pts[:, 1] = lt * np.stack([np.sin(hip), -np.cos(hip)], axis=1)
    pts[:, 2] = pts[:, 1] + ls * np.stack([np.sin(shank), -np.cos(shank)], axis=1)
    pts[:, 3] = pts[:, 2] + lf * np.stack([np.cos(shank), np.sin(shank)], axis=1)
    return pts


def _leg_radii(skeleton: Skeleton) -> np.ndarray:
    """The thigh, shank and foot capsule radii (thigh lengths)."""
    g = skeleton.geometry
    names = list(skeleton.segment_names)
    r = np.asarray(skeleton.capsule_radii, dtype=float)
    return np.array([r[names.index(f"left_{s}")] for s in ("thigh", "shank", "foot")]) / g["thigh"]


@dataclass(frozen=True, eq=False)
class Crop:
    """One frame's leg region sampled in cells of ``step`` px from ``origin`` (x, y working px), ``shape``
    (rows, columns) cells, and each cell's weight ``(rows * columns,)``: the log-likelihood ratio of its
    foreground share (0: not read)."""

    origin: tuple[int, int]
    step: int
    shape: tuple[int, int]
    weight: np.ndarray


def leg_crop(frame: LegFrame, legs_px: float, fg: np.ndarray, box: np.ndarray | None,
             thigh_px: float) -> Crop | None:
    """The cells of the region below the pelvis around the hips and their weights from the foreground
    ``fg`` (h, w bool, shadows out; a cell's share of it, area-averaged); ``box`` (x0, y0, x1, y1 working
    px): the person's, where known (cells outside it are not read); None where the region leaves the
    frame."""
    h, w = fg.shape
    step = max(int(round(legs_px / TARGET_LEG_PX)), 1)
    cx, cy = frame.hips.mean(axis=0)
    x0, x1 = int(cx - _REACH_SIDE * legs_px), int(cx + _REACH_SIDE * legs_px) + 1
    y0, y1 = int(cy - _ABOVE_HIP * thigh_px), int(cy + _REACH_DOWN * legs_px) + 1
    x0, y0 = max(x0, 0), max(y0, 0)
    nx, ny = (min(x1, w) - x0) // step, (min(y1, h) - y0) // step
    if nx < 4 or ny < 4:
        return None
    sub = fg[y0:y0 + ny * step, x0:x0 + nx * step].astype(np.float32)
    share = sub.reshape(ny, step, nx, step).mean(axis=(1, 3)).ravel()
    lo, hi = math.log(P_LEG / P_OTHER), math.log((1.0 - P_LEG) / (1.0 - P_OTHER))
    weight = (share * lo + (1.0 - share) * hi) * float(step * step)
    if box is not None:
        xs = x0 + step * (np.arange(nx) + 0.5) - 0.5
        ys = y0 + step * (np.arange(ny) + 0.5) - 0.5
        off = ((xs[None, :] < box[0]) | (xs[None, :] > box[2])
               | (ys[:, None] < box[1]) | (ys[:, None] > box[3]))
        weight[off.ravel()] = 0.0
    return Crop((x0, y0), step, (ny, nx), weight.astype(np.float32))


#: sub-pixel bits of the drawn capsules' ends (cv2's ``shift``)
_SHIFT = 4


def draw_legs(points: np.ndarray, radii_px: np.ndarray, crop: Crop) -> np.ndarray:
    """``(m, cells)`` float32: how much of each cell of ``crop`` the capsules of each leg cover
    (anti-aliased); ``points`` ``(m, 4, 2)`` hip, knee, ankle, toe in working px, ``radii_px`` ``(3,)``
    thigh, shank, foot."""
    import cv2

    ny, nx = crop.shape
    cells = (points - np.array(crop.origin, dtype=float) + 0.5) / crop.step - 0.5
    fixed = np.round(cells * (1 << _SHIFT)).astype(np.int64)
    widths = [max(int(round(2.0 * r / crop.step)), 1) for r in radii_px]
    out = np.empty((len(points), ny * nx), dtype=np.float32)
    canvas = np.zeros((ny, nx), np.uint8)
    for c in range(len(points)):
        canvas[:] = 0
        for s in range(3):
            a, b = fixed[c, s], fixed[c, s + 1]
            cv2.line(canvas, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 255, widths[s], cv2.LINE_AA,
                     _SHIFT)
        out[c] = canvas.ravel()
    out *= np.float32(1.0 / 255.0)
    return out


def frame_masks(skeleton: Skeleton, grid: LegGrid, frame: LegFrame, crop: Crop
                ) -> tuple[np.ndarray, np.ndarray]:
    """The left and right legs' soft masks ``(m, cells)`` of every grid configuration on ``crop``."""
    unit = leg_points(skeleton, grid.hip, grid.knee)
    radii = _leg_radii(skeleton)
    out = []
    for s in range(2):
        M = frame.maps[s]
        pts = frame.hips[s] + np.einsum("ij,mkj->mki", M, unit)
        scale = float(np.sqrt(abs(np.linalg.det(M))))  # px per thigh length (the map's mean gain)
        out.append(draw_legs(pts, radii * scale, crop))
    return out[0], out[1]


def leg_area(skeleton: Skeleton, frame: LegFrame) -> float:
    """The area (px) of a straight leg (thigh and shank) at the frame's scale: the unit of the scores
    (one frame's hypotheses of every root are scored in the same unit)."""
    g = skeleton.geometry
    radii = _leg_radii(skeleton)
    return 2.0 * float(radii[:2].mean()) * frame.thigh_px ** 2 * (g["thigh"] + g["shank"]) / g["thigh"]


def pair_scores(left: np.ndarray, right: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """``(m, m)``: the score of every (left, right) pair of configurations: the weights summed over the
    union of their soft masks (``a + b - a b``; less a constant, the same for every pair)."""
    w = weight.astype(np.float32)
    sl, sr = left @ w, right @ w
    both = (left * w[None]) @ right.T
    return (sl[:, None] + sr[None, :] - both).astype(np.float64)
