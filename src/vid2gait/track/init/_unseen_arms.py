"""An arm that the initialisation frame's silhouette shows hidden, but the fit drew over the background,
moved out of sight (after the calibration passes; :func:`place_unseen_arms`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...body import Pose, Skeleton
from ...conventions import JOINT_NAMES
from .._shared import draw_capsules
from ._calibrate import START_PAD

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["place_unseen_arms"]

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



def place_unseen_arms(
    silhouettes: Silhouettes,
    skeleton: Skeleton,
    pose: Pose,
    frame: int,
    arms: list[int],
    *,
    thickness: float = 1.0,
    pad: float = START_PAD,
) -> tuple[Pose, list[dict]]:
    """Move an arm that the silhouette shows hidden, but the fit drew over the background, out of sight.

    The calibration cannot correct an arm seen in few of its frames (a far arm behind the trunk most of
    the stride), and the tracker would learn its appearance from a wrong pose. Each arm's (shoulder,
    elbow) poses on a 5-degree grid are scored by the pixels where the capsules and the silhouette
    disagree; where many poses explain the silhouette as well as the best (the arm can be anywhere
    behind the trunk) and the fitted one sticks out, or where the silhouette contradicts the fit, the arm
    is moved out of sight, learned nowhere rather than from a wrong pose. Measurements:
    ``docs/tracker.md``.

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
    blob = silhouettes.person(int(frame), pose.position)
    if blob is None:
        return pose, []
    capsules = _ArmCapsules(skeleton, pose, thickness, pad)
    ends, radii = capsules(pose.angles)
    report: list[dict] = []
    angles = pose.angles.copy()
    for j1, j2, segs in _ARMS:
        if j1 in arms:
            report.append(_place_arm(capsules, blob.mask, ends, radii, angles, j1, j2, segs))
    if not any(r["moved"] for r in report):
        return pose, report
    return Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                facing=pose.facing, yaw=pose.yaw), report


class _ArmCapsules:
    """Capsule ends (n_seg, 2, 2) and radii (thickened, padded) in pixels at ``pose`` with other angles."""

    def __init__(self, skeleton: Skeleton, pose: Pose, thickness: float, pad: float) -> None:
        self.skeleton, self.pose, self.thickness, self.pad = skeleton, pose, thickness, pad
        self.names = skeleton.segment_names
        self.body = np.array([nm != "head" for nm in self.names])

    def __call__(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pose, skeleton = self.pose, self.skeleton
        p = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                 facing=pose.facing, yaw=pose.yaw)
        G = skeleton.segment_poses(p)
        ends = np.einsum("kij,kej->kei", G[:, :3, :3], skeleton.capsule_ends) + G[:, None, :3, 3]
        s = float(pose.scale)
        radii = skeleton.capsule_radii * s * np.where(self.body, self.thickness, 1.0) + self.pad
        return ends[:, :, :2] * s + np.asarray(pose.position, float), radii


_REACH_PX = 3.0  # px beyond an arm's reach that its scoring box extends
_LEAST_SHOWING = 0.02  # grid poses showing at most this much more of the arm than the least are as hidden


def _place_arm(capsules: _ArmCapsules, silhouette: np.ndarray, ends: np.ndarray, radii: np.ndarray,
               angles: np.ndarray, j1: int, j2: int, segs: tuple[str, ...]) -> dict:
    """Score one arm's grid poses against the silhouette and move it (``angles``, in place) where the
    silhouette shows it hidden; its report."""
    names = capsules.names
    h, w = silhouette.shape
    ks = [names.index(nm) for nm in segs]
    m = float(sum(np.linalg.norm(ends[k, 1] - ends[k, 0]) + radii[k] for k in ks)) + _REACH_PX  # its reach
    x0, y0 = int(max(np.floor(ends[..., 0].min() - m), 0)), int(max(np.floor(ends[..., 1].min() - m), 0))
    x1, y1 = int(min(np.ceil(ends[..., 0].max() + m), w)), int(min(np.ceil(ends[..., 1].max() + m), h))
    shape, origin = (y1 - y0, x1 - x0), np.array([x0, y0], float)
    target = silhouette[y0:y1, x0:x1]
    others = [k for k in range(len(names)) if k not in ks]
    rest = draw_capsules(ends[others], radii[others], shape, origin=origin)

    def score(a: np.ndarray) -> tuple[int, float]:
        """Pixels where the model and the silhouette disagree; the arm's fraction outside the rest."""
        e, r = capsules(a)
        arm = draw_capsules(e[ks], r[ks], shape, origin=origin)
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
        least = scores[:, 1] <= scores[:, 1].min() + _LEAST_SHOWING
        if scores[:, 1].min() <= _HIDDEN_SHOWING:
            hideable = _ARM_GRID[least][np.argsort(costs[least])[:1]]
    before = np.degrees(angles[[j1, j2]])
    moved = False
    if len(hideable) and now - best >= _OVERHANG * area:
        goal = hideable[np.argmin(np.abs(hideable - hideable.mean(axis=0)).sum(axis=1))]
        moved = not np.allclose(goal, angles[[j1, j2]])
        angles[j1], angles[j2] = goal
    return {"shoulder": JOINT_NAMES[j1], "ties": int(len(ties)), "excess_px": round(now - best, 1),
            "area_px": round(area, 1), "showing": round(shows, 3),
            "least_showing_tie": round(float(scores[tie, 1].min()) if tie.any() else 1.0, 3),
            "moved": bool(moved), "before_deg": [round(float(v), 2) for v in before],
            "after_deg": [round(float(v), 2) for v in np.degrees(angles[[j1, j2]])]}
