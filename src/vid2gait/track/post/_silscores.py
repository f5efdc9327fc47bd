"""Per-frame scores of the silhouette check (:mod:`._silcheck`): each limb's share of its core pixels on
the foreground, and of its area in foreground that the model leaves uncovered."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ...body import Pose, Skeleton
from ...body._support import rasterise
from .._shared import LIMBS

_CORE = 0.5  # the core pixels: capsules at this fraction of their radius
_FG_TOLERANCE = 1  # px: a core pixel this close to the foreground is on it
_COVER_GROW = 2  # px: the model grown by this covers the foreground
_MIN_VISIBLE = 0.25  # a limb with less of its area visible is hidden: no decision
_MIN_CORE_PX = 12  # fewer visible core pixels: no on-foreground decision
_OPEN_DIVISOR = 3.0  # the uncovered foreground is opened with a disc of the shank radius over this


def _with_radii(skeleton: Skeleton, radii: np.ndarray) -> Skeleton:
    """A shallow copy of ``skeleton`` drawing ``radii`` (0: the segment is not drawn)."""
    out = copy.copy(skeleton)
    out.capsule_radii = radii
    return out


@dataclass(frozen=True, eq=False)
class _Body:
    """The skeleton's parts as the check sees them: segment classes (0..3 the limbs, 4 the trunk and
    head), each limb's segments and kind, capsule lengths, radii and areas at scale 1."""

    skeleton: Skeleton
    limb_segs: list[np.ndarray]
    limb_kind: list[str]
    seg_class: np.ndarray
    trunk: int
    shank: int
    reach_length: float
    radii: np.ndarray
    area_unit: np.ndarray

    @classmethod
    def of(cls, skeleton: Skeleton) -> _Body:
        names = list(skeleton.segment_names)
        limb_segs = [np.array([names.index(nm) for nm in segs]) for _, _, segs in LIMBS]
        seg_class = np.full(len(names) + 1, -1, dtype=np.int16)  # index -1 (background) -> -1
        seg_class[:len(names)] = len(LIMBS)
        for i, ks in enumerate(limb_segs):
            seg_class[ks] = i
        ends3 = skeleton.capsule_ends
        lengths = np.linalg.norm(ends3[:, 1] - ends3[:, 0], axis=1)
        radii = np.asarray(skeleton.capsule_radii, dtype=float)
        trunk, shank = names.index("trunk"), names.index("left_shank")
        reach = float(lengths[trunk] + lengths[names.index("left_thigh")] + lengths[shank])
        return cls(skeleton, limb_segs, ["arm" if "upper_arm" in segs[0] else "leg" for _, _, segs in LIMBS],
                   seg_class, trunk, shank, reach, radii, 2.0 * radii * lengths + math.pi * radii ** 2)


def _judge_frame(body: _Body, k: int, pose: Pose, known: np.ndarray, whole: np.ndarray,
                 size: tuple[int, int], ground: float, on_fg: np.ndarray, uncov: np.ndarray,
                 visible: np.ndarray, clip_stats: np.ndarray, region: float = 0.0,
                 solid: np.ndarray | None = None) -> None:
    """Frame ``k``'s scores (in place): each limb's ``on_foreground``, ``uncovered`` and visible share,
    and the clip statistics (far share, trunk on the foreground, area ratio) of the frame. ``region``
    (person heights, > 0): the far share counts only the foreground within the figure's box grown by this
    (the person's surroundings; 0: the whole frame). ``solid``: the foreground less its cast shadows,
    where given, for the limbs' ``on_foreground`` (a limb posed into the shadow is not on the person);
    the clip statistics and the uncovered share keep ``whole``."""
    unknown_limb = [not known[[j1, j2]].all() for j1, j2, _ in LIMBS]
    drawn = body.radii.copy()
    for i, ks in enumerate(body.limb_segs):
        if unknown_limb[i]:
            drawn[ks] = 0.0
    full, _, fbox = rasterise(_with_radii(body.skeleton, drawn), pose, (size[1], size[0]))
    core, _, _ = rasterise(_with_radii(body.skeleton, drawn * _CORE), pose, (size[1], size[0]))
    s = float(pose.scale)
    reach = 0.5 * body.reach_length * s  # about half the person's height
    if fbox[2] <= fbox[0] or fbox[3] <= fbox[1]:
        return
    # the foreground the far share is taken over: the whole frame, or the person's surroundings
    fg_area = (int(np.count_nonzero(whole)) if region <= 0
               else _count_around(whole, fbox, max(2.0 * reach * region, reach + 1)))
    # everything on the box of the figure grown by the reach: the foreground outside it is far
    g = int(math.ceil(reach)) + 1
    x0, y0 = max(fbox[0] - g, 0), max(fbox[1] - g, 0)
    x1, y1 = min(fbox[2] + g, size[0]), min(fbox[3] + g, size[1])
    mask, full, core = whole[y0:y1, x0:x1], full[y0:y1, x0:x1], core[y0:y1, x0:x1]
    model = full >= 0
    tol_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * _FG_TOLERANCE + 1,) * 2)
    near_fg = cv2.dilate(mask.astype(np.uint8), tol_k).astype(bool)
    near_solid = near_fg if solid is None else cv2.dilate(solid[y0:y1, x0:x1].astype(np.uint8), tol_k) > 0
    # clip statistics: foreground far from the model, the trunk on the foreground, the areas
    dist = cv2.distanceTransform((~model).astype(np.uint8), cv2.DIST_L2, 3)
    near = mask & (dist <= reach)
    n_near = int(np.count_nonzero(near))
    if fg_area:
        clip_stats[0, k] = (fg_area - n_near) / fg_area
    model_area = int(np.count_nonzero(model))
    if model_area:
        clip_stats[2, k] = n_near / model_area
    tc = core == body.trunk
    if np.count_nonzero(tc) >= _MIN_CORE_PX:
        clip_stats[1, k] = float(np.count_nonzero(tc & near_fg)) / np.count_nonzero(tc)
    cls_map = body.seg_class[full]
    counts = _uncovered_counts(body, model, near, cls_map, s, ground, y0)
    core_cls = body.seg_class[core]
    for i, ks in enumerate(body.limb_segs):
        if unknown_limb[i]:
            continue
        limb_area = float(body.area_unit[ks].sum()) * s * s
        vis = np.count_nonzero(cls_map == i)
        visible[k, i] = min(vis / max(limb_area, 1.0), 1.0)
        if visible[k, i] < _MIN_VISIBLE:
            continue
        # an undrawn limb's foreground would be blamed on its neighbours: the other arm, or leg
        if not any(u for u, kind in zip(unknown_limb, body.limb_kind) if kind == body.limb_kind[i]):
            uncov[k, i] = counts[i] / max(limb_area, 1.0)
        lc = core_cls == i
        n_core = int(np.count_nonzero(lc))
        if n_core >= _MIN_CORE_PX:
            on_fg[k, i] = float(np.count_nonzero(lc & near_solid)) / n_core


def _count_around(mask: np.ndarray, box: tuple, grow: float) -> int:
    """Foreground pixels of ``mask`` within ``box`` (x0, y0, x1, y1) grown by ``grow`` px."""
    g = int(math.ceil(grow))
    x0, y0 = max(box[0] - g, 0), max(box[1] - g, 0)
    return int(np.count_nonzero(mask[y0:box[3] + g, x0:box[2] + g]))


def _uncovered_counts(body: _Body, model: np.ndarray, near: np.ndarray, cls_map: np.ndarray, s: float,
                      ground: float, y0: int) -> np.ndarray:
    """The foreground near the person that the model (grown) leaves uncovered, opened, and given to the
    nearest class (the limbs, then the trunk and head): pixels per class."""
    n_limbs = len(LIMBS)
    grow_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * _COVER_GROW + 1,) * 2)
    covered = cv2.dilate(model.astype(np.uint8), grow_k).astype(bool)
    open_r = max(int(round(body.radii[body.shank] * s / _OPEN_DIVISOR)), 1)
    ok = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * open_r + 1,) * 2)
    loose = cv2.morphologyEx((near & ~covered).astype(np.uint8), cv2.MORPH_OPEN, ok).astype(bool)
    if math.isfinite(ground):
        # the ground below the stance feet, less a shank radius: a shadow there is no limb
        cut = int(math.floor(ground - body.radii[body.shank] * s)) - y0
        loose[max(cut, 0):] = False
    counts = np.zeros(n_limbs + 1, dtype=int)
    if loose.any():
        ys, xs = np.nonzero(loose)
        # nearest class: distance to each class's pixels
        best = np.full(len(xs), np.inf)
        owner = np.full(len(xs), -1)
        for c in range(n_limbs + 1):
            cm = cls_map == c
            if not cm.any():
                continue
            dc = cv2.distanceTransform((~cm).astype(np.uint8), cv2.DIST_L2, 3)[ys, xs]
            closer = dc < best
            best[closer], owner[closer] = dc[closer], c
        counts = np.bincount(owner[owner >= 0], minlength=n_limbs + 1)
    return counts
