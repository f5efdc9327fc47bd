"""The per-frame step of the tracker: predict -> start -> align the root -> search the limbs -> refine by
Gauss-Newton -> check the search -> assess; one method per stage (docs/tracker.md has the diagram)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...body import Pose
from .._options import TrackOptions
from .._shared import LIMBS
from ._evidence import behind_residual, light_changed, lighting, person_posterior, segment_evidence
from ._gauss_newton import refine
from ._moments import segment_gains
from ._points import Pyramid, sample
from ._rows import MAD_TO_SIGMA
from ._search import limb_search, limb_support
from ._solver import Prior, abs_median, apply_update, pose_difference
from ._state import TrackState

if TYPE_CHECKING:
    from ..run._rootbox import RootMeasure as RootPrior

__all__ = ["FrameFit", "FrameStep"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class FrameFit:
    """One frame's fit: the pose and how well the template matches there.

    ``frozen`` (4,): limbs hidden at the start of the refinement (kept their angles); ``limb_bad`` (4,):
    limbs with a segment that mostly misfits the keyframe; ``visible``, ``checked``, ``inlier``
    (n_points,): template points seen at the pose, compared with the keyframe, and within the inlier
    band; ``rms`` and ``mad`` (grey levels) of the keyframe residuals, ``inliers`` their inlier share,
    ``support`` the visible share of the template; ``confidence`` in [0, 1]; ``search_gain`` the limb
    search's cost ratios, ``search_kept`` per limb whether the search's move beat the unsearched start;
    ``evidence`` (n_segments,): each segment's mean person posterior against the background (None where
    the run has no background to judge by: the grey-level inlier rule judges); ``sure`` (n_points,):
    the checked points whose pixel the person explains better than the background and the model's parts
    behind them (posterior at least ``template_point_evidence``; None without ``evidence``);
    ``segment_share`` (n_segments,): each segment's inlier share where it has ``bad_segment_points``
    checked points (NaN elsewhere; None without ``evidence``).
    """

    pose: Pose
    frozen: np.ndarray
    limb_bad: np.ndarray
    visible: np.ndarray
    checked: np.ndarray
    inlier: np.ndarray
    rms: float
    mad: float
    inliers: float
    support: float
    confidence: float
    search_gain: list[float] | None = None
    search_kept: list[bool] | None = None
    evidence: np.ndarray | None = None
    sure: np.ndarray | None = None
    segment_share: np.ndarray | None = None

    @property
    def hidden(self) -> np.ndarray:
        """Limbs not measured in this frame (4,): frozen or misfit."""
        return self.frozen | self.limb_bad


@dataclass(frozen=True, eq=False)
class _Searched:
    """The limb search's result: the pose, the cost ratios, and per limb whether it moved (at all, and
    by more than ``SearchOptions.alt_min_move``)."""

    pose: Pose
    gains: list[float] | None
    moved: np.ndarray
    jumped: np.ndarray


def _with_angles(pose: Pose, angles: np.ndarray) -> Pose:
    return Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                facing=pose.facing, yaw=pose.yaw)


class FrameStep:
    """Fits frame after frame of one tracking run (a :class:`TrackState` from one initialisation on).

    Parameters
    ----------
    state : TrackState
        The run's template, keyframe and previous-frame references.
    options : TrackOptions
        ``fit`` and ``search`` tuning.
    flow : cv2.DISOpticalFlow, optional
        Dense flow for the start (``FitOptions.flow_init``); None: the prediction is the start.
    """

    def __init__(self, state: TrackState, options: TrackOptions, flow=None) -> None:
        # (the run's fit options: those of ``options``, or as the state's judging background set them)
        self.state, self.fit_opts, self.search_opts = state, state.fit_opts, options.search
        self.flow = flow
        extra = state.sk.chain.n_joints - (len(options.fit.prior_sigma) - 6)  # (the ankles, where present)
        self.prior_sigma = np.array(tuple(options.fit.prior_sigma) + (options.fit.ankle_prior_sigma,) * extra)
        self.neutral_sigma = options.fit.ankle_neutral_sigma
        # a measurement of the root for the next frame (issue 13: the person's box, run/_rootbox.py)
        self.root_measure: RootPrior | None = None

    def __call__(self, pyr: Pyramid, grey_prev: np.ndarray, grey: np.ndarray, prev: Pose, prev2: Pose | None,
                 hidden: np.ndarray, hidden_before: np.ndarray) -> FrameFit:
        """Fit frame ``pyr`` (grey image ``grey``; the previous one ``grey_prev``) given the two poses
        before it and the limbs hidden in them (held by the prediction, searched wide)."""
        pred = self.predict(prev, prev2, hidden | hidden_before)
        if self.root_measure is None:
            prior = self.prior_at(pred)
        else:  # the prediction corrected by the measurement (the start too where they disagree)
            pred, prior = self.root_measure.prior(pred, self.prior_sigma, self.neutral_sigma)
        start = self.start(grey_prev, grey, prev, pred, prior)
        st, clock = self.state.stage_s, time.perf_counter
        t0 = clock()
        pose = self.align_root(pyr, start, prior)
        ta = clock()
        searched = self.search_limbs(pyr, pose, hidden)
        t1 = clock()
        frozen, active = self.freeze(searched.pose)
        pose = self.refine(pyr, searched, prior, active)
        t2 = clock()
        pose, kept = self.check_search(pyr, start, pose, prior, active, searched, frozen)
        t3 = clock()
        fit = self.assess(pyr, pose, frozen, searched.gains, kept)
        t4 = clock()
        for name, a, b in (("align", t0, ta), ("search", ta, t1), ("refine", t1, t2), ("check", t2, t3),
                           ("final", t3, t4)):
            st[name] += b - a
        return fit

    def prior_at(self, pose: Pose) -> Prior:
        """The fit's prior around ``pose`` (the ankles, where the skeleton has them, pulled to neutral)."""
        return Prior(pose, self.prior_sigma, neutral_sigma=self.neutral_sigma)

    def predict(self, prev: Pose, prev2: Pose | None, hold: np.ndarray | None = None) -> Pose:
        """Constant-velocity prediction (damped); limbs flagged in ``hold`` (4,) keep their angles."""
        if prev2 is None:
            return prev
        d = self.fit_opts.damping * pose_difference(prev, prev2)
        if hold is not None:
            for hide, joints in zip(hold, self.state.limb_joints):
                if hide:
                    d[[6 + j for j in joints]] = 0.0
        return apply_update(prev, d)

    def start(self, grey_prev: np.ndarray, grey: np.ndarray, prev: Pose, pred: Pose, prior: Prior) -> Pose:
        """Where the fit starts: the prediction, or its fit to the dense flow (``flow_init``)."""
        if self.flow is None:
            return pred
        flow = self.flow.calc(grey_prev, grey, None)
        return self.state.flow_start(flow, prev, pred, prior)

    def align_root(self, pyr: Pyramid, pose: Pose, prior: Prior) -> Pose:
        """A few steps on the root alone, kept where they move the pelvis more than ``root_align_px``."""
        o = self.fit_opts
        if not o.root_align:
            return pose
        aligned = refine(self.state, pyr, pose, prior, self.state.root_active, iterations=o.root_align)
        return aligned if float(np.max(np.abs(aligned.position - pose.position))) > o.root_align_px else pose

    def search_limbs(self, pyr: Pyramid, pose: Pose, wide: np.ndarray) -> _Searched:
        """The discrete search over each limb's angles (:func:`._search.limb_search`)."""
        none = np.zeros(len(LIMBS), dtype=bool)
        so = self.search_opts
        if not so.enabled:
            return _Searched(pose, None, none, none)
        tr = self.state
        lev = min(so.level, self.fit_opts.pyramid_levels - 1)
        new, gains = limb_search(tr, pyr, pose, lev, tau=max(so.tau_noise * tr.noise, so.min_tau), wide=wide,
                                 options=so, labels=tr.labels(pose, lev))
        step = np.abs(new - pose.angles)
        moved = np.array([step[j1] > 0 or step[j2] > 0 for j1, j2, _ in LIMBS])
        jumped = np.array([max(step[j1], step[j2]) > so.alt_min_move for j1, j2, _ in LIMBS])
        return _Searched(_with_angles(pose, new), gains, moved, jumped)

    def freeze(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """The limbs hidden at ``pose`` (they keep their angles: few points near an occluder's edge cannot
        fix two coupled joints; the search re-acquires them) and the parameters left to refine."""
        tr = self.state
        frozen = limb_support(tr, tr.visibility(pose, 0)) < self.fit_opts.freeze_support
        active = tr.active
        for hide, joints in zip(frozen, tr.limb_joints):
            if hide:
                active = active[~np.isin(active, [6 + j for j in joints])]
        return frozen, active

    def refine(self, pyr: Pyramid, searched: _Searched, prior: Prior, active: np.ndarray) -> Pose:
        """Gauss-Newton coarse to fine; fewer coarse steps where every limb fits at the prediction."""
        easy = self.search_opts.enabled and all(g == 1.0 for g in searched.gains or [0.0])
        its = self.fit_opts.easy_iterations if easy else None
        return refine(self.state, pyr, searched.pose, prior, active, iterations=its)

    def check_search(self, pyr: Pyramid, start: Pose, pose: Pose, prior: Prior, active: np.ndarray,
                     searched: _Searched, frozen: np.ndarray) -> tuple[Pose, list[bool] | None]:
        """Where the search moved a limb far: refine the unsearched start too and keep, limb by limb,
        whichever fits the keyframe better (the coarse search can be fooled by a look-alike limb)."""
        if not np.any(searched.jumped & ~frozen):
            return pose, None
        tr = self.state
        alt = refine(tr, pyr, start, prior, active, iterations=self.fit_opts.alt_iterations)
        ca, cb = tr.limb_costs(pyr, alt), tr.limb_costs(pyr, pose)
        angles = pose.angles.copy()
        moved = searched.moved
        for i, joints in enumerate(tr.limb_joints):
            if moved[i] and ca[i] <= cb[i]:
                angles[joints] = alt.angles[joints]
        kept = [bool(moved[i] and ca[i] > cb[i]) for i in range(len(LIMBS))]
        return _with_angles(pose, angles), kept

    def assess(self, pyr: Pyramid, pose: Pose, frozen: np.ndarray, gains: list[float] | None,
               kept: list[bool] | None) -> FrameFit:
        """The final residuals against the keyframe at level 0: inliers, noise, bad limbs, confidence
        (from the person's likelihood against the background's where the run has one, :meth:`judge`)."""
        o, tr = self.fit_opts, self.state
        vis = tr.visibility(pose, 0)  # exact: it picks the previous-frame and keyframe points
        uv = tr.project(pose, 0)
        m = vis & tr.key_valid
        inlier = np.zeros_like(m)
        rms, mad, inliers, evidence, inliers_q = math.nan, math.nan, 0.0, None, 0.0
        veto_evidence = sure = seg_share = None
        n_seg = tr.sk.chain.n_segments
        if np.sum(m) > o.min_checked:
            val, key, seg = sample(pyr.grey[0], uv[m]), tr.key[0][m], tr.pts.segments[m]
            if tr.scene is not None:  # (the lit residuals give the noise: sun and shade are no noise)
                hid = tr.key_valid & ~vis if o.evidence_behind else None
                behind = None if hid is None else (uv[hid], tr.pts.segments[hid], tr.key[0][hid])
                e, good, q, q_veto = self.judge(val, key, seg, uv[m], behind)
                evidence = segment_evidence(q, seg, n_seg)[0]
                veto_evidence = segment_evidence(q_veto, seg, n_seg)[0]
                sure = np.zeros_like(m)
                sure[m] = q_veto >= o.template_point_evidence
                inliers_q = float(np.mean(q))
                self.watch_light(val, tr.key0[0][m], seg)
            else:
                e = val - segment_gains(val, key, seg, n_seg, o.max_segment_gain)[seg] * key
                good = np.abs(e) < max(o.inlier_noise * tr.noise, o.min_inlier_grey)
            inlier[m] = good
            rms = float(np.sqrt(np.mean(e ** 2)))
            mad = float(MAD_TO_SIGMA * abs_median(e))
            inliers = float(np.mean(good))
        support = float(np.mean(vis))
        n_chk = np.bincount(tr.pts.segments[m], minlength=n_seg).tolist()
        n_inl = np.bincount(tr.pts.segments[m & inlier], minlength=n_seg).tolist()
        # a limb is bad when one of its first veto_segments segments mostly misfits the keyframe
        seg_bad = [c >= o.bad_segment_points and i < o.bad_segment_inliers * c for c, i in zip(n_chk, n_inl)]
        share, veto = inliers, o.veto_segments
        if veto_evidence is not None:  # ... (lit) or the background (or the part behind) explains its
            if not o.evidence_misfit:  # pixels better than the person (with evidence_misfit, the grey-level
                seg_bad = [False] * n_seg  # misfits above stay bad)
            seg_share = self.segment_share(n_chk, n_inl)
            seg_bad = [sb or (c >= o.bad_segment_points and ev < o.evidence_bad) or bool(mf)
                       for sb, c, ev, mf in zip(seg_bad, n_chk, veto_evidence, self.misfits(seg_share))]
            share, veto = inliers_q, o.evidence_veto_segments
        bad = np.array([any(seg_bad[k] for k in ks[:veto]) for ks in tr.limb_segments])
        confidence = share * min(1.0, support / o.full_support)
        return FrameFit(pose=pose, frozen=frozen, limb_bad=bad, visible=vis, checked=m, inlier=inlier,
                        rms=rms, mad=mad, inliers=inliers, support=support, confidence=float(confidence),
                        search_gain=gains, search_kept=kept, evidence=evidence, sure=sure,
                        segment_share=seg_share)

    def watch_light(self, val: np.ndarray, key0: np.ndarray, seg: np.ndarray) -> None:
        """Where the fit does not take the lighting yet (``evidence_light_change``): from the next frame
        on it does once the light on the person differs from the *first* keyframe's ``key0`` (the
        updated template follows a slow change of light, so it cannot tell)."""
        o, tr = self.fit_opts, self.state
        if tr.lighting_taken:
            return
        shift = o.evidence_light_change * max(float(tr.noise), o.evidence_min_noise)
        if light_changed(val, key0, seg, tr.sk.chain.n_segments, o.evidence_light_points, shift,
                         o.evidence_light_segments):
            tr.take_lighting()
            self.fit_opts = tr.fit_opts

    def segment_share(self, n_chk: list[int], n_inl: list[int]) -> np.ndarray:
        """Per segment, the share of its checked points that are inliers (NaN with fewer than
        ``bad_segment_points`` checked)."""
        c, i = np.array(n_chk, dtype=float), np.array(n_inl, dtype=float)
        return np.where(c >= self.fit_opts.bad_segment_points, i / np.maximum(c, 1.0), np.nan)

    def misfits(self, share: np.ndarray) -> np.ndarray:
        """Per segment, whether its inlier share ``share`` fell below ``evidence_misfit_relative`` of what
        is usual for it in this run (:attr:`TrackState.segment_fit`): a painted limb that fits 100 % of
        the time misfits at 60 %, loose trousers that fit half the time only at 30 % (their folds are
        no evidence that the model left them; a model slid along the limb's texture is)."""
        ratio, usual = self.fit_opts.evidence_misfit_relative, self.state.segment_fit
        if ratio <= 0.0:
            return np.zeros(len(share), dtype=bool)
        with np.errstate(invalid="ignore"):
            return np.isfinite(share) & np.isfinite(usual) & (share < ratio * usual)

    def judge(self, val: np.ndarray, key: np.ndarray, seg: np.ndarray, uv: np.ndarray,
              behind: tuple[np.ndarray, np.ndarray, np.ndarray] | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Reliability from likelihoods (:mod:`._evidence`): the residuals of the points' intensities
        ``val`` against their keyframe ``key`` under each segment's lighting (gain and bias), the inliers
        (within ``evidence_noise`` noise levels), each point's person posterior against the clip's
        background at ``uv``, and the same against the better of the background and the model's hidden
        points ``behind`` (image positions, segments, keyframe intensities: the veto's posterior; given
        with ``evidence_behind`` only)."""
        o, tr = self.fit_opts, self.state
        assert tr.scene is not None
        sigma = max(float(tr.noise), o.evidence_min_noise)
        g, b = lighting(val, key, seg, tr.sk.chain.n_segments, o.lighting_gain, o.lighting_bias,
                        o.lighting_ridge)
        e = val - (g[seg] * key + b[seg])
        e_bg = np.abs(val - sample(tr.scene[0], uv))
        q = person_posterior(e, e_bg, sigma, o.evidence_noise)
        q_veto = q
        if behind is not None:
            uv_h, seg_h, key_h = behind
            band = o.evidence_noise * sigma  # (the part behind tells apart only what differs by more)
            e_h = behind_residual(val, val - e, uv, seg, uv_h, seg_h, g[seg_h] * key_h + b[seg_h], tr.shape,
                                  o.evidence_behind_px, band)
            q_veto = person_posterior(e, np.minimum(e_bg, e_h), sigma, o.evidence_noise)
        return e, np.abs(e) < o.evidence_noise * sigma, q, q_veto

    def learn(self, pyr: Pyramid, fit: FrameFit, *, first: bool) -> None:
        """After a frame is accepted: the noise (from the run's first fitted frame), the keyframe's new
        trusted points (a confident frame), the previous-frame references, the template update."""
        o, tr = self.fit_opts, self.state
        if first and math.isfinite(fit.mad):
            tr.noise = max(fit.mad, o.min_noise)
        if fit.confidence > o.key_fill_confidence:
            tr.fill_key(pyr, fit.pose, fit.visible, tr.trusted(fit.checked, fit.inlier))
        tr.set_prev(pyr, fit.pose, fit.visible)
        if fit.segment_share is not None and o.evidence_misfit_relative > 0.0:  # what is usual for each
            # segment (misfits: not learnt; read only by the relative misfit rule)
            tr.learn_segment_fit(fit.segment_share, self.misfits(fit.segment_share), o.evidence_misfit_rate)
        if o.template_rate > 0.0 and fit.confidence > o.template_confidence:
            upd = fit.checked & fit.inlier & tr.trusted(fit.checked, fit.inlier)
            if fit.evidence is not None:  # (a point whose pixel the part behind explains is held too)
                upd &= self.undrifted(pyr, fit)
                if fit.sure is not None:
                    upd &= fit.sure
                if fit.segment_share is not None:  # (a template that still explains its segment is kept)
                    with np.errstate(invalid="ignore"):
                        stale = ~(fit.segment_share >= o.template_stale_share)
                    upd &= stale[tr.pts.segments]
            else:
                upd &= tr.on_person(fit.pose, tr.prev[0], o.template_person_noise * tr.noise)
            tr.refresh_key(upd, o.template_rate)

    def undrifted(self, pyr: Pyramid, fit: FrameFit) -> np.ndarray:
        """Per point, whether its segment may update the template (Matthews, Ishikawa & Baker's rule):
        surely on the person (mean posterior at least ``template_evidence``) and where the pose
        re-registered to the first keyframe (under each segment's lighting) moves its points less than
        ``template_drift_px``: the updated template agrees with the original one, so it has not drifted."""
        o, tr = self.fit_opts, self.state
        assert fit.evidence is not None
        seg_all, n_seg = tr.pts.segments, tr.sk.chain.n_segments
        sure = fit.evidence >= o.template_evidence
        m = fit.checked & sure[seg_all]
        if not np.any(m):
            return m
        uv = tr.project(fit.pose, 0)
        g, b = lighting(sample(pyr.grey[0], uv[m]), tr.key0[0][m], seg_all[m], n_seg, o.lighting_gain,
                        o.lighting_bias, o.lighting_ridge)
        lit = [g[seg_all].astype(np.float32) * k + b[seg_all].astype(np.float32) for k in tr.key0]
        with tr.registered_to(lit):
            again = refine(tr, pyr, fit.pose, self.prior_at(fit.pose), tr.active,
                           iterations=o.template_drift_iterations)
        moved = np.linalg.norm(tr.project(again, 0) - uv, axis=1)
        drift = np.zeros(n_seg)
        for k in np.flatnonzero(sure):
            pts = m & (seg_all == k)
            drift[k] = float(np.median(moved[pts])) if np.any(pts) else np.inf
        return m & (drift < o.template_drift_px)[seg_all]
