"""Per-limb misfit check of a tracked clip against its foreground silhouettes (static camera).

The articulated tracker registers every frame to the initialisation frame's appearance; when it drifts
(motion blur, interlacing, flat limbs, codec noise) it seldom knows. The silhouette is an independent
witness: a limb posed where the person is not leaves its rendered capsules over the background, and
the person's true limb, where the model does not put it, leaves foreground uncovered. This module
takes the tracked pose of every frame (:class:`TrackedPoses`), renders the skeleton's capsules
(:func:`vid2gait.body._support.rasterise`, nearest surface per pixel) and compares each limb with the
foreground mask of a background model over the clip (:class:`vid2gait.track.foreground.Silhouettes`).

Per frame and limb (``LIMBS`` order: left arm, left leg, right arm, right leg) two scores:

* ``on_foreground``: the share of the limb's visible *core* pixels (the capsules at half their radius,
  so that a body thinner than the skeleton does not count) that lie within 1 px of the foreground;
* ``uncovered``: foreground pixels that the model (grown by 2 px) leaves uncovered, opened with a disc
  of a third of the shank's radius (thin rims of a thicker body go) and given to the nearest limb or to
  the trunk and head, over the limb's capsule area; foreground lower than a shank radius above the
  ground (the bottom of the stance foot, :func:`_ground_row`) does not count: the person's shadow is
  there (a shadow on the ground under a rendered walk and run: 127 and 200 limb-frames flagged without
  this rule, 0 with it); and in a frame where an arm (a leg) is unknown (not drawn), its foreground is
  uncovered and would be given to its neighbours, so no arm (leg) is judged on this score there.

A limb is a misfit where ``on_foreground`` is below :data:`ON_FOREGROUND_MIN` or ``uncovered`` above
:data:`UNCOVERED_MAX`, in at least two of three consecutive frames. Limbs with under a quarter of their
area visible (behind the body), unknown angles (NaN) or lost frames get no decision.

The check applies only where the background model explains the clip: it declares itself not
applicable (and decides nothing) when the frames of a textured background do not register to its model
at zero shift (phase correlation: a shaking or panning camera, a scrolling backdrop), when the
foreground is mostly far from the model (clutter, heavy noise), when the trunk, the tracker's most
reliable part, is partly off the foreground (a treadmill: the person standing in the background
model), or when the foreground near the person is several times the model's area. "Far" is judged
within a person height of the figure (``region``): other people farther away do not switch it off.
Foreground that is only the background dimmed (a cast shadow, ``shadows``) does not count as the
person for the limbs' ``on_foreground``.

Measurements: ``docs/tracker.md``.

Convention
----------
Everything is computed at the tracker's working resolution (``info["working_factor"]`` times the
input's pixels), pixel centres at integer coordinates.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from ...body import Pose, Skeleton
from .._result import TrackResult
from .._shared import LIMBS
from ..foreground import Silhouettes, working_colour
from ._shadow import solid_foreground
from ._silscores import _Body, _judge_frame

__all__ = ["ON_FOREGROUND_MIN", "UNCOVERED_MAX", "SilhouetteCheck", "TrackedPoses", "limb_misfit"]

#: A limb whose visible core pixels lie on the foreground less than this share is a misfit. Calibrated on
#: the robustness bench (seeds 1-4, walk and run, keypoint init; limb-frames with both joints within 3 deg
#: "good", with a joint more than 10 deg off "bad"): the good limb-frames' 0.5 % quantile is 0.86 on the
#: clean cases, 0.97 on the hard ones, the bad ones' median 0.8; with the two-of-three rule 0.92 and
#: :data:`UNCOVERED_MAX` 0.2 flag at most 0.26 % of a clean case's good limb-frames (thin limbs) and 72 %
#: of the bad ones of the hard cases (0.90 / 0.25: 0.18 % and 69 %; 0.96 / 0.2: 0.35 % and 76 %).
ON_FOREGROUND_MIN = 0.92
#: A limb with more uncovered foreground next to it than this share of its capsule area is a misfit (good
#: limb-frames: 99 % quantile 0.15-0.21; bad ones: 75 % quantile 0.22).
UNCOVERED_MAX = 0.2
# applicability (medians over the checked frames)
_MAX_FAR = 0.3  # share of the foreground farther than half the person's height from the model
_MIN_TRUNK = 0.95  # share of the trunk's core pixels on the foreground (1.0 but on the treadmill: 0.78-0.87)
_MAX_AREA_RATIO = 3.0  # foreground area near the person over the model's area
_TEXTURED = 2.0  # grey levels per px: a background whose median gradient is above this can show motion
_MAX_SHIFT = 1.0  # px: median shift of the frames against a textured background model (static: 0.04;
#                  the bench's footage, +-1 px shake: 0.76; +-2 px: 1.45; +-3 px: 1.9-2.0)
_MIN_RESPONSE = 0.3  # phase-correlation peak: below it the frames do not register to the background
#                     (static textured: 0.78-0.84; scrolling by up to 38 px: 0.04)
_N_SHIFT_FRAMES = 25


@dataclass(frozen=True, eq=False)
class SilhouetteCheck:
    """Result of :func:`limb_misfit` (limbs in ``LIMBS`` order: left arm, left leg, right arm,
    right leg).

    Attributes
    ----------
    applies : bool
        Whether the background model explains the clip well enough to judge the track; where False,
        ``misfit`` is all False and the scores are informative only.
    reason : str
        Why the check does not apply ('' where it does).
    on_foreground : ndarray of shape (n_frames, 4)
        Share of the limb's visible core pixels on the foreground; NaN where not judged (lost frame,
        unknown angles, hidden limb, too few pixels).
    uncovered : ndarray of shape (n_frames, 4)
        Uncovered foreground given to the limb over its capsule area (pixels / pixels); NaN where not
        judged.
    visible : ndarray of shape (n_frames, 4)
        Share of the limb's capsule area visible in the rendering (the rest behind the body); NaN where
        not rendered.
    misfit : ndarray of bool, shape (n_frames, 4)
        The limb does not fit the silhouette (False wherever not judged or the check does not apply).
    stats : dict
        Clip statistics behind ``applies`` (medians over the frames) and the masks' ``noisy`` flag.
    seconds : float
        Wall time.
    """

    applies: bool
    reason: str
    on_foreground: np.ndarray
    uncovered: np.ndarray
    visible: np.ndarray
    misfit: np.ndarray
    stats: dict = field(default_factory=dict)
    seconds: float = 0.0

    def joint_misfit(self) -> np.ndarray:
        """Boolean (n_frames, 8): ``misfit`` spread to both joints of each limb (``JOINT_NAMES`` order)."""
        out = np.zeros((len(self.misfit), 8), dtype=bool)
        for i, (j1, j2, _) in enumerate(LIMBS):
            out[:, j1] = out[:, j2] = self.misfit[:, i]
        return out


@dataclass(frozen=True, eq=False)
class TrackedPoses:
    """The poses the check judges: the skeleton as drawn, each frame's pose in working pixels (None where
    lost), the known-angle mask (n, 8) and the working factor (working over input pixels)."""

    skeleton: Skeleton
    poses: list[Pose | None]
    known: np.ndarray
    factor: float

    @classmethod
    def build(cls, skeleton: Skeleton, values: np.ndarray, root: np.ndarray, lost: np.ndarray, *, facing: str,
              yaw: float, factor: float) -> TrackedPoses:
        """From the tracked angles (n, 8) and root (n, 4; input pixels)."""
        values = np.asarray(values, dtype=float)
        root = np.asarray(root, dtype=float).copy()
        root[:, [0, 1, 3]] *= factor
        poses: list[Pose | None] = []
        for k in range(len(values)):
            r = root[k]
            if lost[k] or not np.all(np.isfinite(r)) or r[3] <= 0:
                poses.append(None)
                continue
            poses.append(Pose.from_root_row(r, values[k], facing=facing, yaw=yaw))
        return cls(skeleton, poses, np.isfinite(values), float(factor))

    @classmethod
    def from_result(cls, result: TrackResult) -> TrackedPoses | None:
        """From a result read back (its ``info``: the skeleton as tracked, thickness applied, yaw, working
        factor); None without a tracked skeleton."""
        info = result.info
        if info.get("skeleton") is None:
            return None
        skeleton = Skeleton.from_dict(info["skeleton"])
        root = result.angles.root
        if root is None:
            return None
        return cls.build(skeleton, result.angles.values, root, result.lost,
                         facing=str(result.angles.facing or "right"),
                         yaw=math.radians(float(info.get("yaw_deg", 0.0))),
                         factor=float(info.get("working_factor", 1.0)))


def _camera_motion(sil: Silhouettes) -> dict:
    """How the frames sit on the background model: its median gradient (grey levels per px) and, where it
    is textured, the median shift (px) and phase-correlation peak of 25 frames spread over the clip
    against it (a static camera: ~0 px and a peak near 1; a plain background cannot show either)."""
    bg = sil.background.mean(axis=-1).astype(np.float32)
    gx, gy = cv2.Sobel(bg, cv2.CV_32F, 1, 0), cv2.Sobel(bg, cv2.CV_32F, 0, 1)
    texture = float(np.median(np.hypot(gx, gy))) / 8.0  # the Sobel kernel's gain
    out = {"background_gradient": round(texture, 3), "shift_px": math.nan, "registration": math.nan}
    if texture <= _TEXTURED:
        return out
    window = cv2.createHanningWindow((bg.shape[1], bg.shape[0]), cv2.CV_32F)
    n = len(sil.frames)
    found = []
    for k in np.unique(np.linspace(0, n - 1, min(n, _N_SHIFT_FRAMES)).round().astype(int)):
        img = working_colour(sil.frames, np.array([k]), sil.size, sil.gain)[0].mean(axis=-1)
        (dx, dy), peak = cv2.phaseCorrelate(bg, img.astype(np.float32), window)
        found.append((math.hypot(dx, dy), peak))
    shift, peak = np.median(np.array(found), axis=0)
    out["shift_px"], out["registration"] = round(float(shift), 3), round(float(peak), 3)
    return out


def _ground_row(skeleton: Skeleton, poses: list[Pose | None]) -> float:
    """The ground's image row (working px): the bottom of the lowest capsule in each frame (a stance
    foot), its 90th percentile over the frames (NaN without poses). A static camera's ground; the
    person's shadow lies on it."""
    radii = np.asarray(skeleton.capsule_radii, dtype=float)
    lowest = []
    for pose in poses:
        if pose is None:
            continue
        G = skeleton.segment_poses(pose)
        y = np.einsum("kj,kej->ke", G[:, 1, :3], skeleton.capsule_ends) + G[:, None, 1, 3]
        s = float(pose.scale)
        lowest.append(float(np.max(y * s + (radii * s)[:, None])) + float(pose.position[1]))
    return float(np.percentile(lowest, 90)) if lowest else math.nan


def _two_of_three(flags: np.ndarray) -> np.ndarray:
    """Frames flagged in at least two of the three frames centred on them (per column)."""
    f = flags.astype(np.int8)
    s = f.copy()
    s[1:] += f[:-1]
    s[:-1] += f[1:]
    return flags & (s >= 2)


def limb_misfit(frames: np.ndarray, track: TrackedPoses | TrackResult | None, *,
                silhouettes: Silhouettes | None = None,
                masks: Callable[[int], np.ndarray] | None = None, region: float = 1.0,
                shadows: bool = True) -> SilhouetteCheck:
    """Judge every tracked limb of every frame against the clip's foreground silhouettes.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, H, W[, 3])
        The clip the result was tracked on (input pixels).
    track : TrackedPoses or TrackResult
        The tracked poses (the tracker passes them), or a result to read them from
        (:meth:`TrackedPoses.from_result`).
    silhouettes : Silhouettes, optional
        The clip's masks at the working size, where already built.
    masks : callable, optional
        ``masks(k)``: frame ``k``'s foreground mask (:meth:`Silhouettes.foreground`), where computed ahead
        (the tracker computes them on a spare core while it tracks).
    region : float, default 1
        Person heights: where > 0, the applicability's far share counts only the foreground within the
        figure's box grown by this much (the person's surroundings: other people farther away do not make
        the check inapplicable; :attr:`PostOptions.silhouette_region`); 0: the whole frame.
    shadows : bool, default True
        Foreground that is only the background dimmed (a cast shadow, :func:`._shadow.shadow_mask`) is
        not the person: a limb posed into the shadow around the feet is not on the foreground there (the
        limbs' ``on_foreground`` only; the applicability and the uncovered share keep the whole mask).

    Returns
    -------
    SilhouetteCheck
    """
    t0 = time.perf_counter()
    if isinstance(track, TrackResult):
        track = TrackedPoses.from_result(track)
    n = len(frames) if track is None else len(track.poses)
    n_limbs = len(LIMBS)
    on_fg = np.full((n, n_limbs), np.nan)
    uncov = np.full((n, n_limbs), np.nan)
    visible = np.full((n, n_limbs), np.nan)
    none = np.zeros((n, n_limbs), dtype=bool)
    if track is None or len(frames) != n:
        return SilhouetteCheck(False, "no tracked skeleton" if len(frames) == n else "frames do not match",
                               on_fg, uncov, visible, none, {}, time.perf_counter() - t0)
    factor = track.factor
    H, W = np.asarray(frames[0]).shape[:2]
    size = (max(int(round(W * factor)), 1), max(int(round(H * factor)), 1))
    sil = silhouettes if silhouettes is not None else Silhouettes(frames, size)
    body = _Body.of(track.skeleton)
    clip_stats = np.full((3, n), np.nan)  # far share, trunk on the foreground, area ratio
    ground = _ground_row(track.skeleton, track.poses)
    for k, pose in enumerate(track.poses):
        if pose is None:
            continue
        whole = masks(k) if masks is not None else sil.foreground(k)
        solid = None
        if shadows:
            # (only around the figure: its limbs' cores lie within a person height of the pelvis)
            solid = solid_foreground(sil, k, whole, pose.position, int(body.reach_length * pose.scale))
        _judge_frame(body, k, pose, track.known[k], whole, size, ground, on_fg, uncov, visible, clip_stats,
                     region, solid)
    far_share, trunk_on, area_ratio = clip_stats
    with np.errstate(all="ignore"):
        stats = {"far_share": float(np.nanmedian(far_share)) if np.isfinite(far_share).any() else math.nan,
                 "trunk_on_foreground": float(np.nanmedian(trunk_on)) if np.isfinite(trunk_on).any()
                 else math.nan,
                 "area_ratio": float(np.nanmedian(area_ratio)) if np.isfinite(area_ratio).any() else math.nan,
                 "noisy": bool(sil.noisy), "threshold": round(float(sil.threshold), 2)}
    stats |= _camera_motion(sil)
    reason = _not_applicable(stats)
    applies = reason == ""
    with np.errstate(invalid="ignore"):
        raw = (on_fg < ON_FOREGROUND_MIN) | (uncov > UNCOVERED_MAX)
    misfit = _two_of_three(raw) if applies else none
    return SilhouetteCheck(applies, reason, on_fg, uncov, visible, misfit, stats, time.perf_counter() - t0)


def _not_applicable(stats: dict) -> str:
    """Why the background model does not explain the clip ("" where it does)."""
    if not np.isfinite(stats["far_share"]):
        return "no tracked frame"
    if stats["registration"] < _MIN_RESPONSE:
        return f"the frames do not register to the background (peak {stats['registration']:.2f})"
    if stats["shift_px"] > _MAX_SHIFT:
        return f"the camera moves (median {stats['shift_px']:.1f} px against the background)"
    if stats["far_share"] > _MAX_FAR:
        return f"foreground mostly far from the person ({stats['far_share']:.2f} of it)"
    if not stats["trunk_on_foreground"] >= _MIN_TRUNK:
        return f"the trunk is off the foreground ({stats['trunk_on_foreground']:.2f} on it)"
    if stats["area_ratio"] > _MAX_AREA_RATIO:
        return f"foreground {stats['area_ratio']:.1f} times the model's area"
    return ""
