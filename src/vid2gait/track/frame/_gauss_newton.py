"""Gauss-Newton on the brightness residuals of the template points, coarse to fine (Bregler & Malik
1998): the image velocity of a body point is linear in the twist update, so each step solves one
robustly weighted least-squares problem for the root twist and the joint angles."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..._jit import compiled
from ...body import Pose
from ..foreground._layers import ownership
from ._moments import photometric_moments_jit, segment_gains
from ._points import Pyramid
from ._rows import (
    MAD_TO_SIGMA,
    TUKEY_C,
    PointSet,
    axes_cache,
    axes_terms,
    normal_equations,
    normal_from_moments_jit,
)
from ._sampling import sample_xy, visible_xy
from ._shape import ShapeLevel, shape_level
from ._shape_rows import shape_moments_jit, shape_normal_terms
from ._silhouette import SilhouetteLevel, silhouette_level
from ._silhouette_rows import silhouette_moments_jit, silhouette_normal_terms
from ._solver import Prior, abs_median, apply_update, solve_rows, tukey

if TYPE_CHECKING:
    from ._state import TrackState

__all__ = ["refine"]

#: a least-squares problem needs this many visible points per active parameter, at least
_POINTS_PER_PARAMETER = 3


def refine(state: TrackState, pyr: Pyramid, pose: Pose, prior: Prior, active: np.ndarray,
           iterations: tuple[int, ...] | None = None) -> Pose:
    """``pose`` refined on the keyframe and previous-frame residuals of frame ``pyr``, coarse to fine.

    One support map per level (at the level's start pose); each step's data terms come from one
    compiled loop over the points (:func:`._moments.photometric_moments_jit` and
    :func:`._rows.normal_from_moments_jit`; without Numba the batched NumPy expressions of
    :func:`data_terms`, the same terms); a level stops early when no joint moves more than ``step_tol``
    and the root less than ``root_step_tol_px``.
    """
    o = state.fit_opts
    its = o.iterations if iterations is None else iterations
    chain = state.sk.chain
    n_act = len(active)
    kernel = compiled(photometric_moments_jit)
    compose = compiled(normal_from_moments_jit)  # (compiled where the kernel is: both or neither)
    shape_kernel = compiled(shape_moments_jit)
    sil_kernel = compiled(silhouette_moments_jit)
    for level in reversed(range(o.pyramid_levels)):
        n_it = its[min(level, len(its) - 1)]
        if n_it <= 0:
            continue
        f = 0.5 ** level
        kin = state.kin_level[level]
        sel = state.level_idx[level]
        eroded = state.eroded(pose, level)  # once per level
        # the points with a reference intensity (keyframe or previous frame), both references as
        # the rows of one array (the residuals and their weights in one pass each)
        ref = np.flatnonzero(state.key_valid[sel] | state.prev_valid[sel])
        refs = np.stack([state.key[level][sel][ref], state.prev[level][sel][ref]])
        ref_ok = np.stack([state.key_valid[sel][ref], state.prev_valid[sel][ref]])
        ref_seg = kin.segments[ref]
        img = pyr.levels[level]
        bg, bg_sigma = state.background_at(level)
        shape = shape_level(state, pyr, pose, level)  # the outline rows (issue 14's shape term), or None
        sil = silhouette_level(state, pyr, pose, level)  # the silhouette rows (issue 14), or None
        for _ in range(n_it):
            G = chain.segment_poses(pose.root, pose.angles)
            s = float(pose.scale) * f
            if kernel is not None and compose is not None:  # the same terms, fused (compiled)
                M, v = state.moments[level]
                n_on = kernel(G, kin.rest_h, kin.segments, kin.run_of, ref, refs, ref_ok, eroded, img, bg,
                              bg_sigma, o.max_segment_gain, s, float(pose.position[0]) * f,
                              float(pose.position[1]) * f,
                              float(state.noise), o.key_weight, o.prev_weight, M, v)
                if n_on < _POINTS_PER_PARAMETER * n_act:
                    break
                if shape is not None and shape_kernel is not None:
                    _shape_moments(shape_kernel, shape, G, s, pose, f, M, v)
                if sil is not None and sil_kernel is not None:
                    _silhouette_moments(sil_kernel, sil, G, s, pose, f, M, v)
                H, g = np.empty((n_act, n_act)), np.empty(n_act)
                compose(G, *axes_cache(chain), kin.run_mask, active, M, v, H, g)
            else:
                terms = data_terms(state, kin, G, s, pose, f, ref, refs, ref_ok, ref_seg, eroded, img, active)
                if terms is None:
                    break
                H, g = terms
            if shape is not None and (shape_kernel is None or kernel is None or compose is None):
                H, g = _add_shape_terms(shape, chain, G, s, pose, f, active, H, g)
            if sil is not None and (sil_kernel is None or kernel is None or compose is None):
                H, g = _add_silhouette_terms(sil, chain, G, s, pose, f, active, H, g)
            d = solve_rows(H, g, prior, pose, active)
            pose = apply_update(pose, d)
            if np.max(np.abs(d[6:])) < o.step_tol and np.max(np.abs(d[:2])) * pose.scale < o.root_step_tol_px:
                break
    return pose


def _shape_moments(kernel, shape: ShapeLevel, G: np.ndarray, s: float, pose: Pose, f: float, M: np.ndarray,
                   v: np.ndarray) -> int:
    """The shape rows added into the run moments ``M``, ``v`` by the compiled kernel."""
    o = shape.points
    return kernel(G, o.rest_h, o.axis_h, o.segments, shape.seg_run, shape.labels, shape.image,
                  shape.threshold, s, float(pose.position[0]) * f, float(pose.position[1]) * f, shape.weight,
                  shape.max_px, shape.probe_px, M, v)


def _silhouette_moments(kernel, sil: SilhouetteLevel, G: np.ndarray, s: float, pose: Pose, f: float,
                        M: np.ndarray, v: np.ndarray) -> int:
    """The silhouette rows added into the run moments ``M``, ``v`` by the compiled kernel."""
    p = sil.points
    return kernel(G, p.rest_h, p.axis_h, p.segments, p.kind, sil.seg_run, sil.labels, sil.field,
                  sil.ground_y, s, float(pose.position[0]) * f, float(pose.position[1]) * f, sil.weight,
                  sil.max_px, sil.out_px, sil.probe_px, M, v)


def _add_silhouette_terms(sil: SilhouetteLevel, chain, G: np.ndarray, s: float, pose: Pose, f: float,
                          active: np.ndarray, H: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(H, g)`` plus the silhouette rows' terms in NumPy
    (:func:`._silhouette_rows.silhouette_normal_terms`)."""
    axes, wq = axes_terms(chain, G)
    Hs, gs, _ = silhouette_normal_terms(G, sil, s, float(pose.position[0]) * f, float(pose.position[1]) * f,
                                        active, axes, wq)
    return H + Hs, g + gs


def _add_shape_terms(shape: ShapeLevel, chain, G: np.ndarray, s: float, pose: Pose, f: float,
                     active: np.ndarray, H: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(H, g)`` plus the shape rows' terms in NumPy (:func:`._shape_rows.shape_normal_terms`)."""
    axes, wq = axes_terms(chain, G)
    Hs, gs, _ = shape_normal_terms(G, shape, s, float(pose.position[0]) * f, float(pose.position[1]) * f,
                                   active, axes, wq)
    return H + Hs, g + gs


def data_terms(state: TrackState, kin: PointSet, G: np.ndarray, s: float, pose: Pose, f: float,
               ref: np.ndarray, refs: np.ndarray, ref_ok: np.ndarray, ref_seg: np.ndarray, eroded: np.ndarray,
               img: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The data part ``(H, g)`` of one Gauss-Newton step of :func:`refine` in NumPy
    (:func:`._moments.photometric_moments_jit` is the compiled equivalent); None when fewer than three
    points per active parameter are visible."""
    o = state.fit_opts
    PT = kin.camera_points_T(G)
    PR = PT[:2, ref]  # (normal_equations gathers its own X, Y, Z)
    x = PR[0] * s + float(pose.position[0]) * f
    y = PR[1] * s + float(pose.position[1]) * f
    on = np.flatnonzero(visible_xy(eroded, x, y, ref_seg))
    if len(on) < _POINTS_PER_PARAMETER * len(active):
        return None
    idx = ref[on]
    smp = sample_xy(img, x[on], y[on])
    ok = ref_ok[:, on]
    seg = kin.segments[idx]
    k0 = ok[0]
    gain = segment_gains(smp[0][k0], refs[0, on][k0], seg[k0], state.sk.chain.n_segments, o.max_segment_gain)
    E = smp[0] - refs[:, on]  # (2, m): keyframe (times its segment's gain) and previous-frame residuals
    E[0] = smp[0] - gain[seg] * refs[0, on]
    # robust scale from the current residuals (wide while misaligned, the noise once converged)
    scale = max(state.noise, MAD_TO_SIGMA * float(abs_median(E[ok])))
    Wt = tukey(E, TUKEY_C * scale)
    fac = np.array([[o.key_weight / scale ** 2], [o.prev_weight / scale ** 2]], dtype=np.float32)
    Wt *= fac  # (the weights are float32, as the residuals)
    Wt *= ok
    bg, bg_sigma = state.background_at(round(math.log2(1.0 / f)))
    if bg_sigma > 0.0:  # the layers: the person's ownership against the background image
        Wt *= ownership(smp[0] - sample_xy(bg, x[on], y[on]), bg_sigma)
    axes, wq = axes_terms(state.sk.chain, G)
    return normal_equations(kin, PT, idx, smp[1], smp[2], s, axes, wq, Wt[0] + Wt[1],
                            Wt[0] * E[0] + Wt[1] * E[1], active)
