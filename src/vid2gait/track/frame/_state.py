"""Per-run state of the tracker: template points, keyframe and previous-frame intensities, the fit of
one frame (limb search, Gauss-Newton coarse to fine, hypothesis check, reliability flags)."""

from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from ..._jit import compiled
from ...body import Pose, Skeleton
from ...body._support import rasterise
from ._points import Pyramid, make_points, sample
from ._rows import (
    PointSet,
    axes_cache,
    axes_terms,
    eroded_labels,
    lookup_visible,
    normal_equations,
    normal_from_moments_jit,
    photometric_moments_jit,
    sample_xy,
    visible_xy,
)
from ._search import LIMBS, limb_search, limb_support
from ._solver import Prior, abs_median, apply_update, flow_rows, solve_rows, tukey

__all__ = ["TrackOptions", "TrackState"]

_ROOT_ACTIVE = (0, 1, 2, 5)  # v_x, v_y, log-scale, in-plane rotation


@dataclass(frozen=True)
class TrackOptions:
    """Tuning of :func:`track_video` (defaults are the tested ones)."""

    working_height: int = 240
    pyramid_levels: int = 2
    iterations: tuple[int, ...] = (3, 4)  # Gauss-Newton steps per level, finest first
    flow_init: bool = False
    search: bool = True
    search_level: int = 1
    # limb search over every other grid node, then around the best (7 % faster; run knees 0.47 -> 0.43
    # deg, but the half-hidden far arm of a run 2.0 -> 2.5 deg): off by default
    search_coarse_to_fine: bool = False
    step_tol: float = 5e-4  # radians: stop a level when no joint moves more
    alt_iterations: tuple[int, ...] = (1, 2)  # for the unsearched hypothesis (a check, not the fit)
    # Gauss-Newton steps per level when every limb fits at the prediction (None: as `iterations`).
    # Skipping the coarse level there, (3, 0), lagged fast knee extensions at the end of a real swing
    # by up to 9 deg: on mocap walks and runs rendered as stick figures (scripts/bench_track_mocap.py,
    # 34 clips) legs + near arm median 0.88 deg, 14 clips above 1; (3, 2): 0.51, 7 clips (None: 0.50,
    # 7). Synthetic clips unchanged (the side-view walk's far arm 0.41 -> 0.40 deg).
    easy_iterations: tuple[int, ...] | None = (3, 2)
    freeze_support: float = 0.25
    key_weight: float = 1.0
    prev_weight: float = 0.5
    estimate_yaw: bool = False
    lost_threshold: float = 0.35
    lost_frames: int = 3
    max_points: int = 4000
    # > 0: a support map also serves (refinement starts, limb costs) poses whose points all lie within
    # this many level-0 px of the rendered one; off: measured no faster once the final map is exact, and
    # the hidden far arm of a cluttered walk drifts with it (7.7 -> 12-19 deg RMSE)
    map_reuse_px: float = 0.0
    alt_min_move: float = math.radians(4.5)  # a search move this large (either joint) is double-checked
    # build the next frame's pyramid on a worker thread while the current frame is fitted (the same
    # values). It pays only where a core is free (~0.4 ms per frame at 320x240); on a loaded machine
    # the worker competes with the fit (measured at load 5-7 on 2 cores: 12.0 -> 14.9 ms per frame on
    # the run). None: when the 1-minute load average leaves a core free (below cores - 0.5); the
    # environment variable VID2GAIT_NO_PREFETCH turns it off.
    prefetch: bool | None = None
    # Gauss-Newton steps per level (finest first) on the root alone before the limb search, kept where
    # they move the pelvis more than ``root_align_px`` (working px): a camera shake or a jerky root puts
    # the constant-velocity prediction pixels off, and the limb search then bends the limbs to make up
    # for it. Measured (scripts/bench_track_robustness.py cases, keypoint init, 150 frames, worst joint
    # of legs and near arm, deg): seeds 2-4 of the baseline, motion-blur, whole-pixel-shake and
    # textured-background walks and runs, median 2.15 -> 0.50, above 3 deg in 10 -> 4 of 24 clips (shake
    # runs 25-52 -> 1.7-6.6, baseline runs 3.2 / 3.6 -> 1.6 / 1.2); seed 1: shake 3.40 / 6.11 -> 0.16 /
    # 1.30, subpixel shake 1.46 / 4.70 -> 0.32 / 0.66, the motion-blurred run 3.42 -> 10.4 (the one clip
    # made clearly worse). Kept at any move: baseline run 0.40 -> 0.87; on the trunk's points alone:
    # worse on most clips.
    root_align: tuple[int, ...] = (0, 2)
    root_align_px: float = 1.0



class TrackState:
    """State of one tracking run at the working resolution."""

    def __init__(self, skeleton: Skeleton, pose: Pose, shape: tuple[int, int], opts: TrackOptions) -> None:
        self.sk = skeleton
        self.opts = opts
        self.shape = shape
        area = float(np.sum(2 * skeleton.capsule_radii * (np.linalg.norm(
            skeleton.capsule_ends[:, 1] - skeleton.capsule_ends[:, 0], axis=1) + 2 * skeleton.capsule_radii)))
        spacing = max(1.0 / pose.scale, math.sqrt(area / opts.max_points))
        self.pts = make_points(skeleton, spacing=spacing, margin=1.0 / pose.scale, levels=opts.pyramid_levels)
        n = len(self.pts.rest)
        L = opts.pyramid_levels
        self.key = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.key_valid = np.zeros(n, dtype=bool)
        self.prev = [np.zeros(n, dtype=np.float32) for _ in range(L)]
        self.prev_valid = np.zeros(n, dtype=bool)
        act = list(_ROOT_ACTIVE) + ([4] if opts.estimate_yaw else []) + list(range(6, 14))
        self.active = np.array(sorted(act))
        self.root_active = self.active[self.active < 6]  # the root's parameters (root_align)
        self.noise = 4.0
        self.level_sel = [self.pts.coarse >= lev for lev in range(L)]
        self.level_idx = [np.flatnonzero(sel) for sel in self.level_sel]
        chain = skeleton.chain
        self.kin_all = PointSet(chain, self.pts.segments, self.pts.rest)
        self.kin_level = [PointSet(chain, self.pts.segments[i], self.pts.rest[i]) for i in self.level_idx]
        # per level, the run moments that the compiled Gauss-Newton step fills (M, v)
        self.moments = [(np.zeros((len(k.run_starts) - 1, 6, 6)), np.zeros((len(k.run_starts) - 1, 6)))
                        for k in self.kin_level]
        self._cam_cache: dict[bytes, np.ndarray] = {}
        self._proj_cache: dict[bytes, np.ndarray] = {}
        self._label_cache: dict[bytes, np.ndarray] = {}
        self._eroded_cache: dict[bytes, np.ndarray] = {}
        self._box_cache: dict[bytes, tuple] = {}  # the box of each support map that holds the figure
        self._rendered: dict[bytes, np.ndarray] = {}  # level-0 projections of the poses rendered last
        self.map_hits = [0, 0]  # support maps (reused from a nearby pose, rendered)
        # per limb (LIMBS order): its points, and those of its proximal segment and of the rest
        segs = self.pts.segments
        self.limb_points = []
        self.limb_segments = [[skeleton.segment_names.index(nm) for nm in names] for _, _, names in LIMBS]
        for ks in self.limb_segments:
            self.limb_points.append((np.isin(segs, ks), segs == ks[0], np.isin(segs, ks[1:])))
        self.segment_points = np.bincount(segs, minlength=skeleton.chain.n_segments)  # points per segment
        self.stage_s: defaultdict[str, float] = defaultdict(float)  # seconds spent per stage of fit

    @staticmethod
    def _key(pose: Pose, level: int) -> bytes:
        return (np.asarray(pose.position, dtype=float).tobytes() + pose.rotation.tobytes()
                + pose.angles.tobytes() + float(pose.scale).hex().encode() + bytes([level]))

    def _remember(self, cache: dict, key: bytes, value):
        if len(cache) >= 6:
            cache.pop(next(iter(cache)))
        cache[key] = value
        return value

    def project(self, pose: Pose, level: int = 0) -> np.ndarray:
        key = self._key(pose, level)
        if key in self._proj_cache:
            return self._proj_cache[key]
        f = 0.5 ** level
        key0 = key[:-1]
        uv = self._cam_cache.get(key0)
        if uv is None:
            # rows X, Y (the same values as the (n, 3) points; a (2, n) expression is cheaper); the (n, 2)
            # result is its transpose (a view in column order)
            PT = self.kin_all.camera_points_T(self.sk.chain.segment_poses(pose.root, pose.angles))
            pos = np.asarray(pose.position, dtype=float)
            uv = self._remember(self._cam_cache, key0, (PT[:2] * float(pose.scale) + pos[:, None]).T)
        return self._remember(self._proj_cache, key, uv * f if level else uv)

    def labels(self, pose: Pose, level: int = 0) -> np.ndarray:
        key = self._key(pose, level)
        if key in self._label_cache:
            return self._label_cache[key]
        if level > 0:  # pyrDown keeps every other pixel centre: subsample the full-resolution map
            step = 2 ** level
            lab = self.labels(pose, 0)[::step, ::step]
            b = self._box_cache[key[:-1] + bytes([0])]
            box = (-(-b[0] // step), -(-b[1] // step), -(-b[2] // step), -(-b[3] // step))
        else:
            t0 = time.perf_counter()
            lab, _, box = rasterise(self.sk, pose, self.shape)
            if self.opts.map_reuse_px > 0:  # (the projections that map reuse compares)
                self._remember(self._rendered, key, self.project(pose, 0))
            self.stage_s["maps (part of the above)"] += time.perf_counter() - t0
        self._remember(self._box_cache, key, box)
        return self._remember(self._label_cache, key, lab)

    def eroded(self, pose: Pose, level: int = 0) -> np.ndarray:
        """The support map at ``pose`` kept where a point one pixel away in x or y has the same label."""
        key = self._key(pose, level)
        hit = self._eroded_cache.get(key)
        if hit is None:
            lab = self.labels(pose, level)
            t0 = time.perf_counter()
            hit = self._remember(self._eroded_cache, key, eroded_labels(lab, self._box_cache[key]))
            self.stage_s["maps (part of the above)"] += time.perf_counter() - t0
        return hit

    def eroded_near(self, pose: Pose, level: int = 0) -> np.ndarray:
        """:meth:`eroded`, or the map of a pose rendered before whose template points all lie within
        ``opts.map_reuse_px`` (level-0 pixels) of this pose's: a support map changes only at its rims,
        which the visibility ring (1 px) already keeps points away from."""
        key0 = self._key(pose, 0)
        tol = self.opts.map_reuse_px
        if tol > 0 and key0 not in self._label_cache:
            uv = self.project(pose, 0)
            for k, uv_r in reversed(self._rendered.items()):
                if (k in self._label_cache and float(np.max(np.abs(uv[::32] - uv_r[::32]))) < tol
                        and float(np.max(np.abs(uv - uv_r))) < tol):  # a sparse look first: cheap misses
                    self.map_hits[0] += 1
                    kl = k[:-1] + bytes([level])
                    hit = self._eroded_cache.get(kl)
                    if hit is None:
                        lab = self._label_cache[k]
                        if level:
                            lab = lab[::2 ** level, ::2 ** level]
                        hit = self._remember(self._eroded_cache, kl, eroded_labels(lab))
                    return hit
        if key0 not in self._label_cache:
            self.map_hits[1] += 1
        return self.eroded(pose, level)

    def visibility(self, pose: Pose, level: int = 0, *, near: bool = False) -> np.ndarray:
        """Per template point: the nearest surface at its pixel and one pixel around (ring 1); with
        ``near``, from the map of a nearby pose when there is one (:meth:`eroded_near`)."""
        m = self.eroded_near(pose, level) if near else self.eroded(pose, level)
        return lookup_visible(m, self.project(pose, level), self.pts.segments)

    def sample_refs(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> list[np.ndarray]:
        return [sample(pyr.grey[lev], self.project(pose, lev)) for lev in range(len(pyr.levels))]

    def set_prev(self, pyr: Pyramid, pose: Pose, vis: np.ndarray) -> None:
        self.prev = self.sample_refs(pyr, pose, vis)
        self.prev_valid = vis.copy()

    def trusted(self, diag: dict) -> np.ndarray:
        """Per point: whether its segment (or, lacking a keyframe, its limb) fits the keyframe well."""
        seg = self.pts.segments
        chk, inl = diag["checked"], diag["inlier"]
        n_seg = self.sk.chain.n_segments
        n_chk = np.bincount(seg[chk], minlength=n_seg).tolist()
        n_inl = np.bincount(seg[chk & inl], minlength=n_seg).tolist()
        ok = [c >= 15 and i >= 0.85 * c for c, i in zip(n_chk, n_inl)]
        for ks in self.limb_segments:
            c, i = sum(n_chk[k] for k in ks), sum(n_inl[k] for k in ks)
            limb_ok = c >= 30 and i >= 0.9 * c
            for k in ks:
                if n_chk[k] < 15:
                    ok[k] = limb_ok
        return np.array(ok)[seg]

    def fill_key(self, pyr: Pyramid, pose: Pose, vis: np.ndarray, trusted: np.ndarray | None = None) -> int:
        new = vis & ~self.key_valid
        if trusted is not None:
            new &= trusted
        if np.any(new):
            vals = self.sample_refs(pyr, pose, vis)
            for lev in range(len(vals)):
                self.key[lev][new] = vals[lev][new]
            self.key_valid |= new
        return int(np.sum(new))

    def _refine(self, pyr: Pyramid, pose: Pose, prior: Prior, active: np.ndarray,
                iterations: tuple[int, ...] | None = None) -> Pose:
        """Gauss-Newton on the brightness residuals (keyframe and previous frame), coarse to fine.

        One support map per level (at the level's start pose); each step's data terms come from one
        compiled loop over the points (:func:`._rows.photometric_moments_jit` and
        :func:`._rows.normal_from_moments_jit`; without Numba the batched NumPy expressions of
        :meth:`_data_terms`, the same terms); a level stops early when no joint moves more than
        ``step_tol`` and the root less than 0.05 px.
        """
        o = self.opts
        its = o.iterations if iterations is None else iterations
        chain = self.sk.chain
        n_act = len(active)
        kernel = compiled(photometric_moments_jit)
        compose = compiled(normal_from_moments_jit)  # (compiled where the kernel is: both or neither)
        for level in reversed(range(o.pyramid_levels)):
            n_it = its[min(level, len(its) - 1)]
            if n_it <= 0:
                continue
            f = 0.5 ** level
            kin = self.kin_level[level]
            sel = self.level_idx[level]
            eroded = self.eroded_near(pose, level)  # once per level
            # the points with a reference intensity (keyframe or previous frame), both references as
            # the rows of one array (the residuals and their weights in one pass each)
            ref = np.flatnonzero(self.key_valid[sel] | self.prev_valid[sel])
            refs = np.stack([self.key[level][sel][ref], self.prev[level][sel][ref]])
            ref_ok = np.stack([self.key_valid[sel][ref], self.prev_valid[sel][ref]])
            ref_seg = kin.segments[ref]
            img = pyr.levels[level]
            for _ in range(n_it):
                G = chain.segment_poses(pose.root, pose.angles)
                s = float(pose.scale) * f
                if kernel is not None and compose is not None:  # the same terms, fused (compiled)
                    M, v = self.moments[level]
                    n_on = kernel(G, kin.rest_h, kin.segments, kin.run_of, ref, refs, ref_ok, eroded, img, s,
                                  float(pose.position[0]) * f, float(pose.position[1]) * f, float(self.noise),
                                  o.key_weight, o.prev_weight, M, v)
                    if n_on < 3 * n_act:
                        break
                    H, g = np.empty((n_act, n_act)), np.empty(n_act)
                    compose(G, *axes_cache(chain), kin.run_mask, active, M, v, H, g)
                else:
                    terms = self._data_terms(kin, G, s, pose, f, ref, refs, ref_ok, ref_seg, eroded, img,
                                             active)
                    if terms is None:
                        break
                    H, g = terms
                d = solve_rows(H, g, prior, pose, active)
                pose = apply_update(pose, d)
                if np.max(np.abs(d[6:])) < o.step_tol and np.max(np.abs(d[:2])) * pose.scale < 0.05:
                    break
        return pose

    def _data_terms(self, kin: PointSet, G: np.ndarray, s: float, pose: Pose, f: float, ref: np.ndarray,
                    refs: np.ndarray, ref_ok: np.ndarray, ref_seg: np.ndarray, eroded: np.ndarray,
                    img: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The data part ``(H, g)`` of one Gauss-Newton step of :meth:`_refine` in NumPy
        (:func:`._rows.photometric_moments_jit` is the compiled equivalent); None when fewer than three
        points per active parameter are visible."""
        o = self.opts
        PT = kin.camera_points_T(G)
        PR = PT[:2, ref]  # (normal_equations gathers its own X, Y, Z)
        x = PR[0] * s + float(pose.position[0]) * f
        y = PR[1] * s + float(pose.position[1]) * f
        on = np.flatnonzero(visible_xy(eroded, x, y, ref_seg))
        if len(on) < 3 * len(active):
            return None
        idx = ref[on]
        smp = sample_xy(img, x[on], y[on])
        ok = ref_ok[:, on]
        E = smp[0] - refs[:, on]  # (2, m): keyframe and previous-frame residuals
        # robust scale from the current residuals (wide while misaligned, the noise once converged)
        scale = max(self.noise, 1.4826 * float(abs_median(E[ok])))
        Wt = tukey(E, 4.685 * scale)
        fac = np.array([[o.key_weight / scale ** 2], [o.prev_weight / scale ** 2]], dtype=np.float32)
        Wt *= fac  # (the weights are float32, as the residuals)
        Wt *= ok
        axes, wq = axes_terms(self.sk.chain, G)
        return normal_equations(kin, PT, idx, smp[1], smp[2], s, axes, wq, Wt[0] + Wt[1],
                                Wt[0] * E[0] + Wt[1] * E[1], active)

    def limb_costs(self, pyr: Pyramid, pose: Pose) -> np.ndarray:
        """Per limb, mean truncated squared keyframe residual at level 0 over its keyframe points, a hidden
        point costing as much as a mismatched one (so hiding a limb is no way to improve its fit)."""
        vis = self.visibility(pose, 0, near=True) & self.key_valid
        uv = self.project(pose, 0)
        tau2 = (4.0 * max(self.noise, 5.0)) ** 2
        out = np.full(len(LIMBS), np.inf)
        for i, (in_limb, _, _) in enumerate(self.limb_points):
            limb = in_limb & self.key_valid
            m = vis & limb
            if np.sum(limb) >= 10:
                e = sample(pyr.grey[0], uv[m]) - self.key[0][m]
                hidden = float(np.sum(limb)) - float(np.sum(m))
                out[i] = (float(np.sum(np.minimum(e * e, tau2))) + tau2 * hidden) / float(np.sum(limb))
        return out

    def fit(self, pyr: Pyramid, pose: Pose, prior: Prior, wide: np.ndarray | None = None
            ) -> tuple[Pose, dict]:
        o = self.opts
        diag: dict = {}
        start = pose
        moved = jumped = np.zeros(len(LIMBS), dtype=bool)
        clock = time.perf_counter
        t0 = clock()
        if o.root_align:
            aligned = self._refine(pyr, pose, prior, self.root_active, iterations=o.root_align)
            if float(np.max(np.abs(aligned.position - pose.position))) > o.root_align_px:
                pose = aligned
        ta = clock()
        if o.search:
            lev = min(o.search_level, o.pyramid_levels - 1)
            new, gains = limb_search(self, pyr, pose, lev, tau=max(4.0 * self.noise, 20.0), wide=wide,
                                     coarse_to_fine=o.search_coarse_to_fine,
                                     labels=self.labels(pose, lev))
            diag["search_gain"] = gains
            step = np.abs(new - pose.angles)
            moved = np.array([step[j1] > 0 or step[j2] > 0 for j1, j2, _ in LIMBS])
            jumped = np.array([max(step[j1], step[j2]) > o.alt_min_move for j1, j2, _ in LIMBS])
            pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=new,
                        facing=pose.facing, yaw=pose.yaw)
        # limbs hidden at the start pose keep their angles (few points near an occluder's edge cannot
        # fix two coupled joints; the search re-acquires them when they come out)
        t1 = clock()
        frozen = limb_support(self, self.visibility(pose, 0)) < o.freeze_support
        active = self.active
        for hide, (j1, j2, _) in zip(frozen, LIMBS):
            if hide:
                active = active[(active != 6 + j1) & (active != 6 + j2)]
        diag["frozen"] = frozen
        easy = o.search and all(g == 1.0 for g in diag.get("search_gain", [0.0]))
        # every limb already fits at the prediction: skip the coarse level
        pose = self._refine(pyr, pose, prior, active, iterations=o.easy_iterations if easy else None)
        t2 = clock()
        if np.any(jumped & ~frozen):
            # the coarse search can be fooled by a look-alike limb: refine the unsearched start too and
            # keep, limb by limb, whichever fits the keyframe better at full resolution (a move of one
            # grid step stays in the refinement's basin from either start: no check)
            alt = self._refine(pyr, start, prior, active, iterations=o.alt_iterations)
            ca, cb = self.limb_costs(pyr, alt), self.limb_costs(pyr, pose)
            angles = pose.angles.copy()
            for i, (j1, j2, _) in enumerate(LIMBS):
                if moved[i] and ca[i] <= cb[i]:
                    angles[[j1, j2]] = alt.angles[[j1, j2]]
            diag["search_kept"] = [bool(moved[i] and ca[i] > cb[i]) for i in range(len(LIMBS))]
            pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                        facing=pose.facing, yaw=pose.yaw)
        t3 = clock()
        # final residuals against the keyframe at level 0
        vis = self.visibility(pose, 0)  # exact: it picks the previous-frame and keyframe points
        uv = self.project(pose, 0)
        m = vis & self.key_valid
        diag["checked"] = m
        diag["inlier"] = np.zeros_like(m)
        if np.sum(m) > 10:
            e = sample(pyr.grey[0], uv[m]) - self.key[0][m]
            good = np.abs(e) < max(3.0 * self.noise, 10.0)
            diag["inlier"][m] = good
            diag["rms"] = float(np.sqrt(np.mean(e ** 2)))
            diag["mad"] = float(1.4826 * abs_median(e))
            diag["inliers"] = float(np.mean(good))
        else:
            diag.update(rms=math.nan, mad=math.nan, inliers=0.0)
        diag["visible"] = vis
        diag["support"] = float(np.mean(vis))
        n_seg = self.sk.chain.n_segments
        n_chk = np.bincount(self.pts.segments[diag["checked"]], minlength=n_seg).tolist()
        n_inl = np.bincount(self.pts.segments[diag["checked"] & diag["inlier"]], minlength=n_seg).tolist()
        # a limb is bad when one of its segments mostly misfits the keyframe
        diag["limb_bad"] = np.array([any(n_chk[k] >= 8 and n_inl[k] < 0.5 * n_chk[k] for k in ks)
                                     for ks in self.limb_segments])
        t4 = clock()
        st = self.stage_s
        st["align"] += ta - t0
        st["search"] += t1 - ta
        st["refine"] += t2 - t1
        st["check"] += t3 - t2
        st["final"] += t4 - t3
        return pose, diag

    def flow_start(self, flow: np.ndarray, prev_pose: Pose, pose: Pose, prior: Prior) -> Pose:
        vis = self.prev_valid
        if np.sum(vis) < 50:
            return pose
        uv = self.project(prev_pose, 0)[vis]
        tgt = uv + sample(flow, uv)
        seg, rest = self.pts.segments[vis], self.pts.rest[vis]
        for _ in range(2):
            H, g = flow_rows(self.sk, pose, seg, rest, tgt, self.active, scale_px=1.0)
            d = solve_rows(H, g, prior, pose, self.active)
            pose = apply_update(pose, d)
        return pose


