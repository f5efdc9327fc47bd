"""The shape term of the Gauss-Newton fit (issue 14): the model's outline against the frame's edges.

Convention
----------
Outline points are fixed in the rest (body) frame on each capsule's rim in its sagittal plane (the axis
direction and the in-plane normal, as the template points of :mod:`._points`), one working pixel apart,
each with its point on the axis (the image normal at the point is the direction from the axis point).
Each step searches the frame along each counted outline point's normal, within
``FitOptions.shape_max_px`` level pixels, for the strongest edge across the normal (the image
gradient's component along it, at least ``shape_edge_gain`` times the model's median gradient: her
outline has 2-3x the gradient of the clothing); the point's residual is its offset from that edge
along the normal (sub-pixel) and its row the normal times the point's image Jacobian (RAPiD-style
edge rows, :mod:`._shape_rows`). A chamfer distance to the frame's Canny edges was tried first: the
texture edges inside the body pulled the outline inward (docs/tracker.md).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ._shape_rows import segment_runs

__all__ = ["OutlinePoints", "outline_points", "ShapeLevel", "shape_level", "model_gradient",
           "level_gradient", "gradient_weight"]


@dataclass(frozen=True, eq=False)
class OutlinePoints:
    """Rim points of the body model in the rest frame, grouped by segment (non-decreasing).

    ``rest_h`` and ``axis_h`` (n, 4): homogeneous rest points on the rim and on the axis beside them;
    ``segments`` (n,) their segment; ``mask`` (n, n_joints) whether each joint moves each point.
    """

    segments: np.ndarray
    rest_h: np.ndarray
    axis_h: np.ndarray
    mask: np.ndarray


def outline_points(skeleton, spacing: float) -> OutlinePoints:
    """Rim points ``spacing`` units apart on both sides of every capsule (and round the head's disc)."""
    segs, rim, axis = [], [], []
    for k, ((A, B), r) in enumerate(zip(skeleton.capsule_ends, skeleton.capsule_radii)):
        d = B - A
        L = float(np.linalg.norm(d))
        if L < 1e-9:  # the head: a circle in the x-y plane
            n_round = max(8, int(np.ceil(2.0 * np.pi * r / spacing)))
            a = np.arange(n_round) * (2.0 * np.pi / n_round)
            off = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1) * r
            on_axis = np.repeat(A[None, :], n_round, axis=0)
        else:
            u = d / L
            n = np.cross([0.0, 0.0, 1.0], u)
            n /= np.linalg.norm(n)
            t = np.arange(0.5 * spacing, L, spacing)
            on_axis = np.concatenate([A + t[:, None] * u] * 2)
            off = np.concatenate([np.outer(np.ones_like(t), n) * r, -np.outer(np.ones_like(t), n) * r])
        segs.append(np.full(len(off), k))
        rim.append(on_axis + off)
        axis.append(on_axis)
    seg = np.concatenate(segs).astype(np.int64)
    rest_h = np.ones((len(seg), 4))
    rest_h[:, :3] = np.concatenate(rim)
    axis_h = np.ones((len(seg), 4))
    axis_h[:, :3] = np.concatenate(axis)
    return OutlinePoints(segments=seg, rest_h=rest_h, axis_h=axis_h,
                         mask=skeleton.chain.chain_mask[seg].astype(float))


class _OutlineCache:
    """The run's outline points, one set per tracker state (made on first use), and the model's median
    gradient per level of the frame being fitted (measured at the frame's first refinement)."""

    def __init__(self) -> None:
        self._points: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._frame: tuple[weakref.ref, weakref.ref] | None = None
        self._gradient: dict[int, float] = {}

    def gradient(self, state, pyr, level: int, measure) -> float:
        """The model's median gradient on ``level`` of frame ``pyr`` fitted by ``state`` (``measure()``
        on the first call per frame and level)."""
        if self._frame is None or self._frame[0]() is not pyr or self._frame[1]() is not state:
            self._frame, self._gradient = (weakref.ref(pyr), weakref.ref(state)), {}
        hit = self._gradient.get(level)
        if hit is None:
            hit = self._gradient[level] = measure()
        return hit

    def points(self, state, spacing: float) -> OutlinePoints:
        """The outline points of ``state``'s skeleton, ``spacing`` units apart (made once per state)."""
        hit = self._points.get(state)
        if hit is None:
            hit = self._points[state] = outline_points(state.sk, spacing)
        return hit


_OUTLINES = _OutlineCache()
#: the model's median gradient from every this many seen template points (a median needs no more)
_GRADIENT_EVERY = 4
#: outline points this many working pixels apart along each rim (the template points' spacing)
_OUTLINE_SPACING_PX = 1.0


@dataclass(frozen=True, eq=False)
class ShapeLevel:
    """What one level's shape rows need: the outline points, each segment's run in the level's point
    set, the support map at the level's start pose, the level's ``(I, I_x, I_y)`` image, the edge
    threshold (grey levels per pixel), the rows' weight, the search range and the probe (level px)."""

    points: OutlinePoints
    seg_run: np.ndarray
    labels: np.ndarray
    image: np.ndarray
    threshold: float
    weight: float
    max_px: float
    probe_px: float


def model_gradient(image: np.ndarray, uv: np.ndarray, seen: np.ndarray) -> float:
    """The median gradient magnitude (grey levels per pixel) of level ``image`` (H, W, 3) at the template
    points' positions ``uv`` (n, 2) that are ``seen`` (every fourth of them); 0 where none is."""
    p = uv[np.flatnonzero(seen)[::_GRADIENT_EVERY]]
    if len(p) == 0:
        return 0.0
    xi = np.clip(np.rint(p[:, 0]).astype(np.int64), 0, image.shape[1] - 1)
    yi = np.clip(np.rint(p[:, 1]).astype(np.int64), 0, image.shape[0] - 1)
    return float(np.median(np.hypot(image[yi, xi, 1], image[yi, xi, 2])))


def shape_level(state, pyr, pose, level: int) -> ShapeLevel | None:
    """The shape rows of ``level`` of frame ``pyr`` at the level's start ``pose`` (None where
    ``shape_weight`` is 0 or the model shows no gradient). The weight rule: a 1-px offset of an outline
    point costs ``shape_weight`` times what a 1-px offset of a template point costs whose gradient is the
    model's median ``g``, in both the keyframe and previous-frame rows at the run's noise:
    ``w (key + prev) (g / noise)^2``."""
    o = state.fit_opts
    if o.shape_weight <= 0.0:
        return None
    pts = _OUTLINES.points(state, _OUTLINE_SPACING_PX / float(pose.scale))
    gm = level_gradient(state, pyr, pose, level)
    if not gm > 0.0:
        return None
    return ShapeLevel(points=pts, seg_run=segment_runs(state.kin_level[level]),
                      labels=state.labels(pose, level), image=pyr.levels[level],
                      threshold=o.shape_edge_gain * gm, weight=gradient_weight(state, o.shape_weight, gm),
                      max_px=o.shape_max_px, probe_px=o.shape_probe_px)


def level_gradient(state, pyr, pose, level: int) -> float:
    """The model's median gradient on ``level`` of frame ``pyr`` at ``pose`` (once per frame and level,
    shared by the shape and silhouette rows)."""
    img = pyr.levels[level]

    def measure() -> float:
        return model_gradient(img, state.project(pose, level), state.visibility(pose, level))

    return _OUTLINES.gradient(state, pyr, level, measure)


def gradient_weight(state, weight: float, gm: float) -> float:
    """The shape terms' weight rule: a 1-px offset costs ``weight`` times a 1-px offset of a template
    point of the model's median gradient ``gm`` in the keyframe and previous-frame rows at the run's
    noise, ``weight (key + prev) (gm / noise)^2``."""
    o = state.fit_opts
    return float(weight * (o.key_weight + o.prev_weight) * (gm / float(state.noise)) ** 2)
