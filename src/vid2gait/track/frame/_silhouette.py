"""The silhouette term of the Gauss-Newton fit (issue 14): the model pulled onto the pixels that are the
person, from the static camera's background.

Per frame and pyramid level, the foreground is the frame against the clip's background
(:func:`vid2gait.track.foreground.background_levels`) beyond the automatic initialisation's
noise-adaptive threshold (:func:`vid2gait.track.foreground._background.threshold`: five noise levels
measured from the frame's own difference image, at least 12 grey levels), opened and closed
(:func:`~vid2gait.track.foreground._background.clean`), in a box around the model; its signed distance
(``cv2.distanceTransform`` of both sides, positive outside, 0 on the boundary) and the distance's
gradient are the field that :mod:`._silhouette_rows` samples. Two kinds of point read it: core points on
each segment's axis must lie on the foreground (inside rows), rim points of the model's outer outline
on the silhouette's boundary (outline rows, signed).

The term applies only to a run whose initial pose is on the person by the background (the
``evidence_min_share`` test of the likelihood reliability, :func:`keeps_silhouette`): a walker in place
is part of the median background.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import cv2
import numpy as np

from ..foreground._background import clean, threshold
from ._points import sample
from ._shape import gradient_weight, level_gradient, outline_points
from ._shape_rows import segment_runs
from ._silhouette_rows import CORE, RIM, RIM_IN

__all__ = ["SilhouettePoints", "silhouette_points", "silhouette_field", "SilhouetteLevel",
           "silhouette_level", "keeps_silhouette"]

#: an outline point counts where the model is background this far outward (level px; the shape term's)
_PROBE_PX = 1.5
#: the field is made in the model's box at the level's first pose grown by this (level px): more than a
#: frame's remaining motion after the prediction plus the rows' range; outside it no row reads it
_BOX_MARGIN_PX = 16
#: the frame's noise is measured on every this many pixels per axis (a median needs no more)
_NOISE_EVERY = 4
#: the distance transforms' 5x5 mask: within 2 % of the exact distance (0.08 px at the rows' 4-px range)
#: at a third of the exact transform's cost (1.4 against 4.1 ms for both on a 78x224 box at load 16)
_DT_MASK = 5
#: core and rim points this many working pixels apart (the outline points' spacing)
_SPACING_PX = 1.0


@dataclass(frozen=True, eq=False)
class SilhouettePoints:
    """The term's points in the rest frame, the core points first: ``rest_h`` (n, 4) homogeneous points,
    ``axis_h`` (n, 4) the axis point beside each (a core point's own), ``segments`` (n,), ``kind`` (n,)
    each one's (:data:`._silhouette_rows.CORE`, ``RIM_IN``, ``RIM``), ``mask`` (n, n_joints) whether each
    joint moves each point."""

    segments: np.ndarray
    rest_h: np.ndarray
    axis_h: np.ndarray
    kind: np.ndarray
    mask: np.ndarray


def silhouette_points(skeleton, spacing: float, arms: bool = True) -> SilhouettePoints:
    """Core points ``spacing`` units apart on every capsule's axis (the head's centre) and the rim points
    of :func:`._shape.outline_points` beside them; ``arms`` False: none on the arms."""
    rim = outline_points(skeleton, spacing)
    core_seg, core = [], []
    for k, (A, B) in enumerate(skeleton.capsule_ends):
        d = B - A
        L = float(np.linalg.norm(d))
        t = np.arange(0.5 * spacing, L, spacing) if L >= 1e-9 else np.zeros(1)
        u = d / L if L >= 1e-9 else np.zeros(3)
        core.append(A + t[:, None] * u)
        core_seg.append(np.full(len(t), k))
    c_seg = np.concatenate(core_seg).astype(np.int64)
    c_h = np.ones((len(c_seg), 4))
    c_h[:, :3] = np.concatenate(core)
    seg = np.concatenate([c_seg, rim.segments])
    names = skeleton.segment_names
    inward = np.array([nm == "head" or nm.endswith("_foot") for nm in names])
    kind = np.where(inward[seg], RIM_IN, RIM)
    kind[: len(c_seg)] = CORE
    keep = np.flatnonzero(arms | ~np.array(["_arm" in nm for nm in names])[seg])
    seg = seg[keep]
    return SilhouettePoints(segments=seg, rest_h=np.concatenate([c_h, rim.rest_h])[keep],
                            axis_h=np.concatenate([c_h, rim.axis_h])[keep], kind=kind[keep].astype(np.int64),
                            mask=skeleton.chain.chain_mask[seg].astype(float))


def silhouette_field(grey: np.ndarray, background: np.ndarray, box: tuple[int, int, int, int],
                     mask: np.ndarray | None = None) -> np.ndarray | None:
    """The signed distance to the foreground's boundary and its gradient, ``(H, W, 3)`` float32 (level px;
    NaN outside ``box`` = ``(x0, y0, x1, y1)``), for one level's ``grey`` image against ``background``,
    or of the given foreground ``mask`` of the level (the silhouette check's colour masks); None where
    the box holds no foreground or no background."""
    x0, y0, x1, y1 = box
    if mask is None:
        sub = np.abs(grey[::_NOISE_EVERY, ::_NOISE_EVERY] - background[::_NOISE_EVERY, ::_NOISE_EVERY])
        fg = clean(np.abs(grey[y0:y1, x0:x1] - background[y0:y1, x0:x1]) > threshold(sub, 1))
    else:
        fg = mask[y0:y1, x0:x1]
    fg = _filled(fg)
    if fg.all() or not fg.any():
        return None
    fg8 = fg.astype(np.uint8)
    outside = cv2.distanceTransform(1 - fg8, cv2.DIST_L2, _DT_MASK)
    inside = cv2.distanceTransform(fg8, cv2.DIST_L2, _DT_MASK)
    d = np.where(fg, 0.5 - inside, outside - 0.5).astype(np.float32)  # the boundary between pixel centres
    out = np.full(grey.shape[:2] + (3,), np.nan, dtype=np.float32)
    out[y0:y1, x0:x1, 0] = d
    out[y0:y1, x0:x1, 1] = cv2.Sobel(d, cv2.CV_32F, 1, 0, ksize=1, scale=0.5)  # central differences
    out[y0:y1, x0:x1, 2] = cv2.Sobel(d, cv2.CV_32F, 0, 1, ksize=1, scale=0.5)
    return out


def _filled(fg: np.ndarray) -> np.ndarray:
    """``fg`` with its holes filled: background not connected to the box's border is cloth of the
    background's grey level (a render-person trouser leg showed 3-5 holes, each pulling rims inward)."""
    bg = (~fg).astype(np.uint8)
    h, w = bg.shape
    pad = np.ones((h + 2, w + 2), np.uint8)
    pad[1:-1, 1:-1] = bg
    mask = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(pad, mask, (0, 0), 2)  # the background reached from the border (through the padding)
    return pad[1:-1, 1:-1] != 2


class _FieldCache:
    """The run's points (one set per tracker state) and the field of each level of the frame being fitted
    (made at the frame's first refinement, in the box of its pose then)."""

    def __init__(self) -> None:
        self._points: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._frame: tuple[weakref.ref, weakref.ref] | None = None
        self._fields: dict[int, np.ndarray | None] = {}

    def points(self, state, spacing: float) -> SilhouettePoints:
        hit = self._points.get(state)
        if hit is None:
            hit = self._points[state] = silhouette_points(state.sk, spacing, state.fit_opts.silhouette_arms)
        return hit

    def field(self, state, pyr, level: int, box: tuple[int, int, int, int]) -> np.ndarray | None:
        if self._frame is None or self._frame[0]() is not pyr or self._frame[1]() is not state:
            self._frame, self._fields = (weakref.ref(pyr), weakref.ref(state)), {}
        if level not in self._fields:
            m = state.silhouette_mask
            step = 2 ** level  # (pyrDown keeps every other pixel centre, as the support maps do)
            mask = None if m is None else m[::step, ::step]
            if mask is not None and mask.shape != pyr.grey[level].shape:
                mask = None  # (a mask of another size: not this clip's working frames)
            self._fields[level] = silhouette_field(pyr.grey[level], state.silhouette[level], box, mask)
        return self._fields[level]


_FIELDS = _FieldCache()


@dataclass(frozen=True, eq=False)
class SilhouetteLevel:
    """What one level's silhouette rows need: the points, each segment's run in the level's point set, the
    support map at the level's start pose, the field (:func:`silhouette_field`), the ground band's top
    row (outline points below it do not count: the person's shadow lies there), the rows' weight, their
    Tukey range, that of a rim inside the silhouette and the outer-outline probe (level px)."""

    points: SilhouettePoints
    seg_run: np.ndarray
    labels: np.ndarray
    field: np.ndarray
    ground_y: float
    weight: float
    max_px: float
    out_px: float
    probe_px: float


def _model_box(G: np.ndarray, pts: SilhouettePoints, s: float, ox: float, oy: float,
               shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """The box of the points' image positions grown by :data:`_BOX_MARGIN_PX`, within the level."""
    P = np.einsum("nab,nb->an", G[pts.segments, :2, :], pts.rest_h)
    x, y = P[0] * s + ox, P[1] * s + oy
    H, W = shape
    x0 = int(np.clip(np.floor(np.min(x)) - _BOX_MARGIN_PX, 0, W))
    x1 = int(np.clip(np.ceil(np.max(x)) + _BOX_MARGIN_PX + 1, 0, W))
    y0 = int(np.clip(np.floor(np.min(y)) - _BOX_MARGIN_PX, 0, H))
    y1 = int(np.clip(np.ceil(np.max(y)) + _BOX_MARGIN_PX + 1, 0, H))
    return x0, y0, x1, y1


def _ground_top(skeleton, G: np.ndarray, s: float, oy: float) -> float:
    """The top of the ground band (level px): the bottom of the lowest capsule (a stance foot) less a
    shank radius, as the silhouette check's ground rule (:mod:`vid2gait.track.post._silcheck`)."""
    radii = np.asarray(skeleton.capsule_radii, dtype=float)
    y = np.einsum("kj,kej->ke", G[:, 1, :3], skeleton.capsule_ends) + G[:, None, 1, 3]
    shank = radii[skeleton.segment_names.index("left_shank")]
    return float(np.max(y + radii[:, None])) * s + oy - shank * s


def silhouette_level(state, pyr, pose, level: int) -> SilhouetteLevel | None:
    """The silhouette rows of ``level`` of frame ``pyr`` at the level's start ``pose`` (None where
    ``silhouette_weight`` is 0, the run has no silhouette background or the box holds no foreground).
    The weight rule (the shape term's): a 1-px residual of a silhouette row costs ``silhouette_weight``
    times what a 1-px offset of a template point whose gradient is the model's median ``g`` costs in the
    keyframe and previous-frame rows at the run's noise: ``w (key + prev) (g / noise)^2``."""
    o = state.fit_opts
    if o.silhouette_weight <= 0.0 or state.silhouette is None:
        return None
    f = 0.5 ** level
    s, ox, oy = float(pose.scale) * f, float(pose.position[0]) * f, float(pose.position[1]) * f
    img = pyr.levels[level]
    gm = level_gradient(state, pyr, pose, level)
    if not gm > 0.0:
        return None
    pts = _FIELDS.points(state, _SPACING_PX / float(pose.scale))
    G = state.sk.chain.segment_poses(pose.root, pose.angles)
    field = _FIELDS.field(state, pyr, level, _model_box(G, pts, s, ox, oy, img.shape[:2]))
    if field is None:
        return None
    return SilhouetteLevel(points=pts, seg_run=segment_runs(state.kin_level[level]),
                           labels=state.labels(pose, level), field=field,
                           ground_y=_ground_top(state.sk, G, s, oy),
                           weight=gradient_weight(state, o.silhouette_weight, gm),
                           max_px=o.silhouette_max_px, out_px=o.silhouette_outward_px, probe_px=_PROBE_PX)


def keeps_silhouette(state, pyr, pose, vis: np.ndarray) -> bool:
    """Whether the background can say which pixels are the person for this run: at least
    ``evidence_min_share`` of the points seen at the initial ``pose`` are more than ``evidence_noise``
    noise levels off it (the likelihood reliability's test; a person in place is part of the median)."""
    if state.silhouette is None or not np.any(vis):
        return False
    o = state.fit_opts
    sigma = o.evidence_noise * max(float(state.noise), o.evidence_min_noise)
    uv = state.project(pose, 0)[vis]
    share = float(np.mean(np.abs(sample(pyr.grey[0], uv) - sample(state.silhouette[0], uv)) > sigma))
    return share >= o.evidence_min_share
