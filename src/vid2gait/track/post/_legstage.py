"""The post stage that re-estimates both legs from the foreground and the gait prior (:mod:`._legfit`) on a
tracked clip, in place: each leg's hip and knee (and its keypoints, on the fit's root hypothesis) where
the image decides it, unknown where it does not; the facing mirrored where the legs' bend says so; near
and far from the image (:func:`._legfront.front_evidence`, one decision per run of fitted frames: the
prior keeps the legs' identities within a run)."""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from .._options import PostOptions
from ._gaitprior import LEG_JOINTS, load_gait_prior
from ._legfit import LegFit, LegFitParams, _runs, fit_legs
from ._legfront import front_evidence
from ._legswap import _LEG_KP, _LEG_LIMBS, COLOUR_WEIGHT, swap_legs
from ._shadow import frame_shadows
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

    def __init__(self, params: LegFitParams) -> None:
        self.params = params

    @classmethod
    def of(cls, options: PostOptions) -> FitLegs:
        """The stage with the ``legfit_*`` fields of ``options`` (``ValueError`` naming one out of range)."""
        for name in _FIELDS:
            v = float(getattr(options, name))
            positive = name == "legfit_noise_deg"
            if not math.isfinite(v) or v < 0 or (positive and v == 0):
                raise ValueError(f"PostOptions.{name} must be a {'positive' if positive else 'non-negative'} "
                                 f"finite number; got {v!r}")
        return cls(LegFitParams(*(float(getattr(options, name)) for name in _FIELDS)))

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
        relabelled = self._near_far(tracked, fit.fitted)
        m = np.where(np.isfinite(fit.margin), fit.margin, np.nan)[fit.fitted]
        tracked.report["leg_fit"] = {
            "applies": True, "fitted_frames": int(fit.fitted.sum()), "reported_legs": reported,
            "mirrored": fit.mirrored, "mirror_gain": round(fit.mirror_gain, 2), "runs_relabelled": relabelled,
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

    @staticmethod
    def _near_far(tracked: Tracked, fitted: np.ndarray) -> int:
        """Each run of fitted frames relabelled where the image says its leg labelled near is behind
        (the colour and outline cues summed over the run's frames with both legs); returns how many."""
        b = tracked.buffers
        both = fitted & np.isfinite(b.angles[:, [2, 3, 6, 7]]).all(axis=1)
        if tracked.skeleton is None or not both.any():
            return 0
        ev = front_evidence(tracked.frames, b.keypoints, b.root, tracked.skeleton, _frame_facing(tracked),
                            both)
        front = COLOUR_WEIGHT * ev[:, 0] + ev[:, 1]
        n = 0
        for a, e in _runs(fitted):
            if front[a:e].sum() < 0:
                mask = np.zeros(len(fitted), dtype=bool)
                mask[a:e] = True
                b.angles = swap_legs(b.angles, mask)
                keypoints, hidden = np.array(b.keypoints), np.array(b.hidden)
                (lk, rk), (ll, rl) = _LEG_KP, _LEG_LIMBS
                keypoints[np.ix_(mask, np.r_[lk, rk])] = b.keypoints[np.ix_(mask, np.r_[rk, lk])]
                hidden[mask, ll], hidden[mask, rl] = b.hidden[mask, rl], b.hidden[mask, ll]
                b.keypoints, b.hidden = keypoints, hidden
                n += 1
        return n


def _person_box(tracked: Tracked):
    """``box(t)``: the chosen person's box at frame ``t`` in working px (None without a person)."""
    person = tracked.person

    def box(t: int) -> np.ndarray | None:
        got = None if person is None else person.box_at(t)
        return None if got is None else np.asarray(got, dtype=float) * tracked.factor

    return box


def _solid_foreground(tracked: Tracked):
    """``foreground(t)``: frame ``t``'s foreground mask (working size) less the cast shadows near the
    figure (:func:`._shadow.frame_shadows`)."""
    sil = tracked.silhouettes()
    b = tracked.buffers
    g = tracked.skeleton.geometry if tracked.skeleton is not None else {}
    reach = float(g.get("trunk", 1.35) + g.get("thigh", 1.0) + g.get("shank", 1.0))

    def foreground(t: int) -> np.ndarray:
        whole = tracked.masks(t) if tracked.masks is not None else sil.foreground(t)
        x, y, _, s = np.asarray(b.root[t], dtype=float) * [tracked.factor, tracked.factor, 1, tracked.factor]
        half = int(reach * s) + 1
        window = (int(x) - half, int(y) - half, int(x) + half + 1, int(y) + half + 1)
        return whole & ~frame_shadows(sil.frames[t], sil.background, whole, sil.gain, window)

    return foreground
