"""Per-run state of the tracker: the template points, their keyframe and previous-frame intensities,
the residual noise, and the cached projections and support maps (:class:`._maps.SupportMaps`)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from ...body import Pose, Skeleton
from .._options import TrackOptions
from .._shared import LIMBS
from ._maps import SupportMaps
from ._points import Pyramid, make_points, sample
from ._rows import PointSet
from ._solver import Prior, apply_update, flow_rows, solve_rows

__all__ = ["TrackState", "with_ankles"]

_ROOT_ACTIVE = (0, 1, 2, 5)  # v_x, v_y, log-scale, in-plane rotation
_YAW = 4  # the root's rotation about the vertical axis (estimate_yaw)
_NO_BACKGROUND = np.zeros((1, 1), dtype=np.float32)  # what the kernel gets where the layers are off


def with_ankles(skeleton: Skeleton, pose: Pose) -> tuple[Skeleton, Pose]:
    """``skeleton`` with ankle hinges (``FitOptions.ankles``) and ``pose`` with its ankles neutral (the
    initialisations give the eight output joints; the fit then turns the feet)."""
    sk = skeleton.with_ankles()
    extra = sk.chain.n_joints - len(pose.angles)
    if extra <= 0:
        return sk, pose
    return sk, replace(pose, angles=np.concatenate([pose.angles, np.zeros(extra)]))


class TrackState(SupportMaps):
    """State of one tracking run at the working resolution (from one initialisation to a loss)."""

    def __init__(self, skeleton: Skeleton, pose: Pose, shape: tuple[int, int], opts: TrackOptions) -> None:
        self.opts = opts
        fit = self.fit_opts = opts.fit
        area = float(np.sum(2 * skeleton.capsule_radii * (np.linalg.norm(
            skeleton.capsule_ends[:, 1] - skeleton.capsule_ends[:, 0], axis=1) + 2 * skeleton.capsule_radii)))
        spacing = max(1.0 / pose.scale, math.sqrt(area / fit.max_points))
        self.pts = make_points(skeleton, spacing=spacing, margin=1.0 / pose.scale, levels=fit.pyramid_levels)
        n = len(self.pts.rest)
        L = fit.pyramid_levels
        self.key = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.key_valid = np.zeros(n, dtype=bool)
        # each point's first keyframe intensity (the template update's re-registration target)
        self.key0 = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.prev = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.prev_valid = np.zeros(n, dtype=bool)
        chain = skeleton.chain
        act = list(_ROOT_ACTIVE) + ([_YAW] if fit.estimate_yaw else []) + list(range(6, 6 + chain.n_joints))
        self.active = np.array(sorted(act))
        self.root_active = self.active[self.active < 6]  # the root's parameters (root_align)
        self.noise = fit.initial_noise
        self.level_sel = [self.pts.coarse >= lev for lev in range(L)]
        self.level_idx = [np.flatnonzero(sel) for sel in self.level_sel]
        super().__init__(skeleton, PointSet(chain, self.pts.segments, self.pts.rest), self.pts.segments,
                         shape, fit.cache_size)
        self.kin_level = [PointSet(chain, self.pts.segments[i], self.pts.rest[i]) for i in self.level_idx]
        # per level, the run moments that the compiled Gauss-Newton step fills (M, v)
        self.moments = [(np.zeros((len(k.run_starts) - 1, 6, 6)), np.zeros((len(k.run_starts) - 1, 6)))
                        for k in self.kin_level]
        # per limb (LIMBS order): its points, and those of its proximal segment and of the rest
        segs = self.pts.segments
        self.limb_points = []
        self.limb_segments = [[skeleton.segment_names.index(nm) for nm in names] for _, _, names in LIMBS]
        #: per limb, the chain joints that move its segments (hip, knee and, where the foot turns, ankle)
        self.limb_joints = [[chain.joints[k] for k in ks if chain.joints[k] >= 0]
                            for ks in self.limb_segments]
        for ks in self.limb_segments:
            self.limb_points.append((np.isin(segs, ks), segs == ks[0], np.isin(segs, ks[1:])))
        self.segment_points = np.bincount(segs, minlength=skeleton.chain.n_segments)  # points per segment
        # per segment, its usual inlier share in this run (FitOptions.evidence_misfit_relative), NaN until
        # it is first measured
        self.segment_fit = np.full(skeleton.chain.n_segments, np.nan)
        self.lighting_taken = False  # whether the fit takes the lighting (take_lighting)
        # the clip's background per pyramid level (static camera; foreground.background_levels), or None
        self.background: list[np.ndarray] | None = None
        # ... the same for the likelihood reliability (FitOptions.likelihood_reliability), or None
        self.scene: list[np.ndarray] | None = None
        # ... the same for the silhouette rows (FitOptions.silhouette_weight; frame/_silhouette.py), or None
        self.silhouette: list[np.ndarray] | None = None
        # ... and the frame's colour foreground mask (the silhouette check's, level 0) where there is one
        self.silhouette_mask: np.ndarray | None = None

    def background_at(self, level: int) -> tuple[np.ndarray, float]:
        """The background image of ``level`` and its noise (grey levels) for the fit's layers; 0 (and a
        dummy image) where there is no background or the layers are off."""
        k = self.fit_opts.layer_noise
        if self.background is None or k <= 0.0:
            return _NO_BACKGROUND, 0.0
        return self.background[level], k * float(self.noise)

    def keep_background(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> bool:
        """Keep the background layer for this run only where it sees the person at the initial ``pose``:
        at least ``layer_min_share`` of the visible points off the background by two of its noise levels
        (a person who stays in place is part of the median background); drops it otherwise."""
        if self.background is None or not np.any(vis):
            return self.background is not None
        val = sample(pyr.grey[0], self.project(pose, 0)[vis])
        bg = sample(self.background[0], self.project(pose, 0)[vis])
        sigma = self.fit_opts.layer_noise * float(self.noise)
        share = float(np.mean(np.abs(val - bg) > 2.0 * sigma)) if sigma > 0 else 0.0
        if share < self.fit_opts.layer_min_share:
            self.background = None
        return self.background is not None

    def keep_scene(self, pyr: Pyramid, pose: Pose, vis: np.ndarray, sigma: float, check: bool = True) -> bool:
        """Keep the background for judging this run (:attr:`scene`) only where at least
        ``evidence_min_share`` of the points seen at the initial ``pose`` are more than ``sigma`` grey
        levels off it (a person who stays in place is part of the median background); drops it otherwise.
        Kept, the run's options take ``evidence_template_rate`` and ``evidence_fit_gain``; ``check``
        False: kept without the test (a re-acquired run of a clip whose first run passed it)."""
        if self.scene is None or not np.any(vis):
            self.scene = None
            return False
        uv = self.project(pose, 0)[vis]
        share = float(np.mean(np.abs(sample(pyr.grey[0], uv) - sample(self.scene[0], uv)) > sigma))
        fo = self.fit_opts
        if check and share < fo.evidence_min_share:
            self.scene = None
            return False
        # judged by the scene, the run's template follows the person and the fit takes the lighting (at
        # once, or with evidence_light_change once the light is seen to change: take_lighting)
        self.fit_opts = replace(fo, template_rate=fo.template_rate or fo.evidence_template_rate)
        if fo.evidence_light_change <= 0.0:
            self.take_lighting()
        return True

    def take_lighting(self) -> None:
        """From now on the run's fit takes each segment's lighting (``max_segment_gain`` at least
        ``evidence_fit_gain``)."""
        fo = self.fit_opts
        self.fit_opts = replace(fo, max_segment_gain=max(fo.max_segment_gain, fo.evidence_fit_gain))
        self.lighting_taken = True

    @contextmanager
    def registered_to(self, key: list[np.ndarray]) -> Iterator[None]:
        """Within the block, the fit's only reference is ``key`` (per level, for the keyframe points; the
        previous frame is left out): the re-registration of the template update."""
        saved = self.key, self.prev_valid
        self.key, self.prev_valid = key, np.zeros_like(self.prev_valid)
        try:
            yield
        finally:
            self.key, self.prev_valid = saved

    def sample_refs(self, pyr: Pyramid, pose: Pose) -> list[np.ndarray]:
        """The template points' intensities at ``pose``, one array per pyramid level."""
        return [sample(pyr.grey[lev], self.project(pose, lev)) for lev in range(len(pyr.levels))]

    def set_prev(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> None:
        """The previous-frame references: this frame at its fitted pose (``vis``: the points seen)."""
        self.prev = self.sample_refs(pyr, pose)
        self.prev_valid = vis.copy()

    def trusted(self, checked: np.ndarray, inlier: np.ndarray) -> np.ndarray:
        """Per point: whether its segment (or, lacking a keyframe, its limb) fits the keyframe well."""
        o = self.fit_opts
        seg = self.pts.segments
        n_seg = self.sk.chain.n_segments
        n_chk = np.bincount(seg[checked], minlength=n_seg).tolist()
        n_inl = np.bincount(seg[checked & inlier], minlength=n_seg).tolist()
        ok = [c >= o.trusted_segment_points and i >= o.trusted_segment_inliers * c
              for c, i in zip(n_chk, n_inl)]
        for ks in self.limb_segments:
            c, i = sum(n_chk[k] for k in ks), sum(n_inl[k] for k in ks)
            limb_ok = c >= o.trusted_limb_points and i >= o.trusted_limb_inliers * c
            for k in ks:
                if n_chk[k] < o.trusted_segment_points:
                    ok[k] = limb_ok
        return np.array(ok)[seg]

    def fill_key(self, pyr: Pyramid, pose: Pose, vis: np.ndarray, trusted: np.ndarray | None = None) -> int:
        """Add the points seen at ``pose`` (and ``trusted``) that have no keyframe intensity yet."""
        new = vis & ~self.key_valid
        if trusted is not None:
            new &= trusted
        if np.any(new):
            vals = self.sample_refs(pyr, pose)
            for lev in range(len(vals)):
                self.key[lev][new] = vals[lev][new]
                self.key0[lev][new] = vals[lev][new]
            self.key_valid |= new
        return int(np.sum(new))

    def on_person(self, pose: Pose, values: np.ndarray, min_grey: float) -> np.ndarray:
        """Per point, whether its level-0 intensity ``values`` at ``pose`` differs from the clip's background
        there by more than ``min_grey`` (all points where there is no background model)."""
        if self.background is None:
            return np.ones(len(values), dtype=bool)
        bg = sample(self.background[0], self.project(pose, 0))
        return np.abs(values - bg) > min_grey

    def learn_segment_fit(self, share: np.ndarray, misfit: np.ndarray, rate: float) -> None:
        """Move each measured segment's usual inlier share (:attr:`segment_fit`) ``rate`` of the way to
        this frame's ``share`` (the first measurement: all the way), except where it ``misfit``."""
        upd = np.isfinite(share) & ~misfit
        first = upd & ~np.isfinite(self.segment_fit)
        self.segment_fit[first] = share[first]
        again = upd & ~first
        self.segment_fit[again] += rate * (share[again] - self.segment_fit[again])

    def refresh_key(self, update: np.ndarray, rate: float) -> int:
        """Move the keyframe intensities of the points ``update`` this share of the way to the
        previous-frame references (this frame's, :meth:`set_prev`): the template follows the person's
        appearance where the frame's fit is trusted (issue 14's template update)."""
        upd = update & self.key_valid & self.prev_valid
        if np.any(upd):
            for lev in range(len(self.key)):
                k = self.key[lev]
                k[upd] += np.float32(rate) * (self.prev[lev][upd] - k[upd])
        return int(np.sum(upd))

    def limb_costs(self, pyr: Pyramid, pose: Pose) -> np.ndarray:
        """Per limb, mean truncated squared keyframe residual at level 0 over its keyframe points, a hidden
        point costing as much as a mismatched one (so hiding a limb is no way to improve its fit)."""
        o = self.fit_opts
        vis = self.visibility(pose, 0) & self.key_valid
        uv = self.project(pose, 0)
        tau2 = (o.cost_tau_noise * max(self.noise, o.cost_min_noise)) ** 2
        out = np.full(len(LIMBS), np.inf)
        for i, (in_limb, _, _) in enumerate(self.limb_points):
            limb = in_limb & self.key_valid
            m = vis & limb
            if np.sum(limb) >= o.cost_min_points:
                e = sample(pyr.grey[0], uv[m]) - self.key[0][m]
                hidden = float(np.sum(limb)) - float(np.sum(m))
                out[i] = (float(np.sum(np.minimum(e * e, tau2))) + tau2 * hidden) / float(np.sum(limb))
        return out

    def flow_start(self, flow: np.ndarray, prev_pose: Pose, pose: Pose, prior: Prior) -> Pose:
        """``pose`` moved by a few Gauss-Newton steps of the chain onto the dense ``flow`` of the previous
        frame's visible points (``FitOptions.flow_init``)."""
        o = self.fit_opts
        vis = self.prev_valid
        if np.sum(vis) < o.flow_min_points:
            return pose
        uv = self.project(prev_pose, 0)[vis]
        tgt = uv + sample(flow, uv)
        seg, rest = self.pts.segments[vis], self.pts.rest[vis]
        for _ in range(o.flow_iterations):
            H, g = flow_rows(self.sk, pose, seg, rest, tgt, self.active, scale_px=1.0)
            d = solve_rows(H, g, prior, pose, self.active)
            pose = apply_update(pose, d)
        return pose
