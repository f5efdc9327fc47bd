"""The post stage that re-estimates both legs from the foreground and the gait prior (:mod:`._legfit`) on a
tracked clip, in place: each leg's hip and knee (and its keypoints, on the fit's root hypothesis) where
the image decides it, unknown where it does not; the facing mirrored where the legs' bend says so; near
and far from the image (:func:`._legfront.front_evidence`) per stretch between the legs' crossings, and
the gait prior across them (:func:`._legswap.stretch_labels`, as the leg-swap stage)."""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from .._options import PostOptions
from ._gaitprior import LEG_JOINTS, load_gait_prior
from ._legfit import LegFit, LegFitParams, fit_legs
from ._legfront import front_evidence
from ._legswap import _LEG_KP, _LEG_LIMBS, LegSwapParams, stretch_labels, swap_legs
from ._shadow import solid_foreground
from ._swapstage import SwapLegs, _frame_facing

if TYPE_CHECKING:
    from ._stages import Tracked

__all__ = ["FitLegs"]

logger = logging.getLogger(__name__)

_FIELDS = ("legfit_image_weight", "legfit_prior_weight", "legfit_noise_deg", "legfit_min_margin")


class FitLegs:
    """Both legs of every tracked frame fitted to the person's foreground below the pelvis over the clip
    (``report["leg_fit"]``: the legs reported, the mirror's gain, the runs relabelled); a leg the image
    does not decide is reported unknown, whatever the tracker had."""

    def __init__(self, params: LegFitParams, swaps: LegSwapParams) -> None:
        self.params = params
        self.swaps = swaps

    @classmethod
    def of(cls, options: PostOptions) -> FitLegs:
        """The stage with the ``legfit_*`` fields of ``options`` (``ValueError`` naming one out of range)."""
        for name in _FIELDS:
            v = float(getattr(options, name))
            positive = name == "legfit_noise_deg"
            if not math.isfinite(v) or v < 0 or (positive and v == 0):
                raise ValueError(f"PostOptions.{name} must be a {'positive' if positive else 'non-negative'} "
                                 f"finite number; got {v!r}")
        swaps = SwapLegs.of(options).params  # (the leg-swap stage's tuning, checked there)
        return cls(LegFitParams(*(float(getattr(options, name)) for name in _FIELDS)), swaps)

    def __call__(self, tracked: Tracked) -> None:
        t0 = time.perf_counter()
        b = tracked.buffers
        use = ~np.asarray(b.lost) & np.all(np.isfinite(b.root), axis=1)
        if tracked.skeleton is None or tracked.fps is None or not use.any():
            tracked.report["leg_fit"] = {"applies": False,
                                         "reason": "no skeleton, frame rate or tracked frame"}
            return
        fit = fit_legs(tracked.skeleton, b.angles, b.root, use, facing=tracked.facing, yaw=tracked.yaw,
                       factor=tracked.factor, fps=float(tracked.fps), foreground=_solid_foreground(tracked),
                       box=_person_box(tracked), prior=load_gait_prior(), params=self.params)
        if fit.mirrored:
            SwapLegs._mirror(tracked)  # (all keypoints redrawn under the other facing; the legs' next)
        reported = self._write(tracked, fit)
        relabelled = self._near_far(tracked, fit)
        m = np.where(np.isfinite(fit.margin), fit.margin, np.nan)[fit.fitted]
        tracked.report["leg_fit"] = {
            "applies": True, "fitted_frames": int(fit.fitted.sum()), "reported_legs": reported,
            "mirrored": fit.mirrored, "mirror_gain": round(fit.mirror_gain, 2),
            "frames_relabelled": relabelled,
            "margin_median": [round(float(v), 3) for v in np.nanmedian(m, axis=0)] if len(m) else None,
            "seconds": round(time.perf_counter() - t0, 3)}
        logger.info("leg fit: %s", tracked.report["leg_fit"])

    def _write(self, tracked: Tracked, fit: LegFit) -> list[int]:
        """The fitted legs into the buffers (hip, knee and the leg's keypoints; the leg unknown where its
        margin is short); returns the legs reported (left, right)."""
        b = tracked.buffers
        angles, keypoints, hidden = np.array(b.angles), np.array(b.keypoints), np.array(b.hidden)
        assert fit.points is not None
        counts = []
        for side, (jh, jk) in enumerate(LEG_JOINTS):
            ok = (fit.fitted & (fit.margin[:, side] >= self.params.min_margin)
                  & np.isfinite(fit.legs[:, 2 * side]))
            off = fit.fitted & ~ok
            angles[ok, jh], angles[ok, jk] = fit.legs[ok, 2 * side], fit.legs[ok, 2 * side + 1]
            angles[off, jh] = angles[off, jk] = np.nan
            hip, knee, ankle = _LEG_KP[side]
            keypoints[np.ix_(ok, _LEG_KP[side])] = fit.points[ok, side]
            keypoints[np.ix_(off, [knee, ankle])] = np.nan
            hidden[ok, _LEG_LIMBS[side]] = False
            counts.append(int(ok.sum()))
        b.angles, b.keypoints, b.hidden = angles, keypoints, hidden
        return counts

    def _near_far(self, tracked: Tracked, fit: LegFit) -> int:
        """The fitted legs' labels decided over the clip (:func:`._legswap.stretch_labels` on the fit's
        legs, reported or not: cut at the crossings, each stretch labelled by the image's front evidence,
        labels changing at a cut where the gait prior favours it); returns the frames relabelled."""
        b = tracked.buffers
        if tracked.skeleton is None or tracked.fps is None or fit.points is None or fit.fitted.sum() < 2:
            return 0
        legs = np.full((len(fit.fitted), 8), np.nan)
        legs[:, [2, 3, 6, 7]] = fit.legs
        kp = np.full(np.shape(b.keypoints), np.nan)
        kp[:, _LEG_KP[0]], kp[:, _LEG_KP[1]] = fit.points[:, 0], fit.points[:, 1]
        skeleton, fitted = tracked.skeleton, fit.fitted

        def evidence() -> np.ndarray:
            return front_evidence(tracked.frames, kp, b.root, skeleton, _frame_facing(tracked), fitted)

        swapped, _ = stretch_labels(load_gait_prior(), legs, evidence, kp, float(tracked.fps), self.swaps)
        swapped &= fitted  # (the frames not fitted keep the tracker's labels)
        if swapped.any():
            b.angles = swap_legs(b.angles, swapped)
            keypoints, hidden = np.array(b.keypoints), np.array(b.hidden)
            (lk, rk), (ll, rl) = _LEG_KP, _LEG_LIMBS
            keypoints[np.ix_(swapped, np.r_[lk, rk])] = b.keypoints[np.ix_(swapped, np.r_[rk, lk])]
            hidden[swapped, ll], hidden[swapped, rl] = b.hidden[swapped, rl], b.hidden[swapped, ll]
            b.keypoints, b.hidden = keypoints, hidden
        return int(swapped.sum())


def _person_box(tracked: Tracked):
    """``box(t)``: the chosen person's box at frame ``t`` in working px (None without a person)."""
    person = tracked.person

    def box(t: int) -> np.ndarray | None:
        got = None if person is None else person.box_at(t)
        return None if got is None else np.asarray(got, dtype=float) * tracked.factor

    return box


def _solid_foreground(tracked: Tracked):
    """``foreground(t)``: frame ``t``'s foreground mask (working size) less the cast shadows near the
    figure (:func:`._shadow.solid_foreground`)."""
    sil = tracked.silhouettes()
    b = tracked.buffers
    g = tracked.skeleton.geometry if tracked.skeleton is not None else {}
    reach = float(g.get("trunk", 1.35) + g.get("thigh", 1.0) + g.get("shank", 1.0))

    def foreground(t: int) -> np.ndarray:
        whole = tracked.masks(t) if tracked.masks is not None else sil.foreground(t)
        x, y, _, s = np.asarray(b.root[t], dtype=float) * [tracked.factor, tracked.factor, 1, tracked.factor]
        return solid_foreground(sil, t, whole, (x, y), int(reach * s) + 1)

    return foreground
