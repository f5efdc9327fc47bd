"""The post stage that re-estimates both legs from the foreground and the gait prior (:mod:`._legfit`) on a
tracked clip, in place: each leg's hip and knee where the image decides it, unknown where it does not,
then near and far decided from the image (:class:`._swapstage.SwapLegs`, the facing kept)."""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ...body._skeleton import _DISTAL
from ...conventions import JOINT_NAMES
from .._options import PostOptions
from ._gaitprior import LEG_JOINTS, load_gait_prior
from ._legfit import LegFitParams, fit_legs
from ._legswap import _LEG_LIMBS
from ._shadow import frame_shadows
from ._swapstage import SwapLegs, _redraw_legs

if TYPE_CHECKING:
    from ._stages import Tracked

__all__ = ["FitLegs"]

logger = logging.getLogger(__name__)


class FitLegs:
    """Both legs of every tracked frame fitted to the person's foreground below the pelvis over the clip
    (``report["leg_fit"]`` says how many legs were reported, and their margins); a leg the image does
    not decide is reported unknown, whatever the tracker had."""

    def __init__(self, params: LegFitParams, swaps: SwapLegs | None) -> None:
        self.params = params
        self.swaps = swaps

    @classmethod
    def of(cls, options: PostOptions) -> FitLegs:
        """The stage with the ``legfit_*`` fields of ``options`` (``ValueError`` naming one out of range);
        near and far then decided with the ``legswap_*`` fields where ``leg_swaps`` is on."""
        for name in ("legfit_image_weight", "legfit_prior_weight", "legfit_noise_deg", "legfit_min_margin"):
            v = float(getattr(options, name))
            if not math.isfinite(v) or v < 0 or (name == "legfit_noise_deg" and v == 0):
                raise ValueError(f"PostOptions.{name} must be a {'positive' if name == 'legfit_noise_deg' else 'non-negative'}"
                                 f" finite number; got {v!r}")
        params = LegFitParams(options.legfit_image_weight, options.legfit_prior_weight, options.legfit_noise_deg,
                              options.legfit_min_margin)
        swaps = SwapLegs.of(options) if options.leg_swaps else None
        if swaps is not None:
            swaps.mirror = False  # the facing was judged before: only the legs' labels here
        return cls(params, swaps)

    def __call__(self, tracked: Tracked) -> None:
        t0 = time.perf_counter()
        b = tracked.buffers
        use = ~np.asarray(b.lost) & np.all(np.isfinite(b.root), axis=1)
        if tracked.skeleton is None or tracked.fps is None or not use.any():
            tracked.report["leg_fit"] = {"applies": False, "reason": "no skeleton, frame rate or tracked frame"}
            return
        fit = fit_legs(tracked.skeleton, b.angles, b.root, use, facing=tracked.facing, yaw=tracked.yaw,
                       factor=tracked.factor, fps=float(tracked.fps), foreground=_solid_foreground(tracked),
                       box=_person_box(tracked), prior=load_gait_prior(), params=self.params)
        reported = self._write(tracked, fit.legs, fit.margin, fit.fitted)
        report: dict = {"applies": True, "fitted_frames": int(fit.fitted.sum()),
                        "reported_legs": reported}
        if fit.fitted.any():
            m = fit.margin[fit.fitted]
            report["margin_median"] = [round(float(v), 3) for v in np.nanmedian(np.where(np.isfinite(m), m, np.nan),
                                                                                 axis=0)]
        if self.swaps is not None:
            self.swaps(tracked)
            report["leg_swaps"] = tracked.report.get("leg_swaps")
        report["seconds"] = round(time.perf_counter() - t0, 3)
        tracked.report["leg_fit"] = report
        logger.info("leg fit: %s", report)

    def _write(self, tracked: Tracked, legs: np.ndarray, margin: np.ndarray, fitted: np.ndarray) -> list[int]:
        """The fitted legs into the buffers (hip, knee; the leg unknown where its margin is short), the
        legs' keypoints redrawn; returns the legs reported (left, right)."""
        b = tracked.buffers
        angles, keypoints, hidden = np.array(b.angles), np.array(b.keypoints), np.array(b.hidden)
        counts = []
        for side, (jh, jk) in enumerate(LEG_JOINTS):
            ok = fitted & (margin[:, side] >= self.params.min_margin)
            off = fitted & ~ok
            angles[ok, jh], angles[ok, jk] = legs[ok, 2 * side], legs[ok, 2 * side + 1]
            angles[off, jh] = angles[off, jk] = np.nan
            for k in _DISTAL[JOINT_NAMES[jh]]:
                keypoints[off, k] = np.nan
            hidden[ok, _LEG_LIMBS[side]] = False
            counts.append(int(ok.sum()))
        b.angles, b.keypoints, b.hidden = angles, keypoints, hidden
        _redraw_legs(tracked, fitted & np.isfinite(angles[:, [2, 6]]).any(axis=1))
        return counts


def _person_box(tracked: Tracked):
    """``box(t)``: the chosen person's box at frame ``t`` in working px (None without a person)."""
    person = getattr(tracked, "person", None)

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
