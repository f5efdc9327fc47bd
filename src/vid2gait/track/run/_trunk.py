"""The person's trunk column in their box, where the tracker measures the root's x by the box.

A walker's box widens and narrows with the stride: its centre's x follows the reach of the feet and
hands, 0.03-0.09 box heights (sd) off the pelvis through a stride on render-person (CMU walk 16_15, 90
frames, seeds 0-2, shadow-free boxes against the true pelvis; range up to 0.38). The trunk does not
swing: the median column of the person's foreground in the box's trunk band (:data:`TRUNK_BAND`, from
below the head to the hips) is within 0.004-0.006 heights (sd) of a fixed offset from the pelvis on the
same clips alone, 0.011-0.048 with a second person walking through the box. So the box's x is measured
there; where the band holds too little foreground (:data:`MIN_TRUNK_SHARE`), the box's centre stays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["MIN_TRUNK_SHARE", "TRUNK_BAND", "TrunkColumns", "trunk_column"]

#: the trunk's rows in the box, as shares of its height from the top: below the head (~0.13 of a
#: person's height) down to the hips (0.5); the arms swing across it but are a minority of its pixels
TRUNK_BAND = (0.15, 0.5)
#: the band's foreground must fill at least this share of it (a trunk is ~0.25-0.35 of a walker's box
#: width): less is the box of something else, or the person not segmented there
MIN_TRUNK_SHARE = 0.05


def trunk_column(foreground: np.ndarray) -> float | None:
    """The median column (in the band's own columns, px) of a trunk band's ``foreground`` (rows,
    columns), or None where it holds less than :data:`MIN_TRUNK_SHARE` of the band."""
    if foreground.size == 0 or float(np.mean(foreground)) < MIN_TRUNK_SHARE:
        return None
    cols = np.nonzero(foreground)[1]
    return float(np.median(cols))


class TrunkColumns:
    """``columns(frame, box)``: the x (input px) of the person's trunk in ``box`` (input px) at the clip's
    ``frame``, from the tracker's background model at the working size (``silhouettes``, built on first
    use; ``factor``: working px per input px); None where the band is out of the frame or too empty."""

    def __init__(self, silhouettes: Callable[[], Silhouettes], factor: float) -> None:
        self._silhouettes = silhouettes
        self.factor = float(factor)

    def __call__(self, frame: int, box: np.ndarray) -> float | None:
        from ..foreground import _background as sil_mod

        sil = self._silhouettes()
        bg = sil.background
        f = self.factor
        x0, y0, x1, y1 = (float(v) * f for v in box)
        h = y1 - y0
        top, bottom = max(int(round(y0 + TRUNK_BAND[0] * h)), 0), min(int(round(y0 + TRUNK_BAND[1] * h)),
                                                                       bg.shape[0])
        left, right = max(int(np.floor(x0)), 0), min(int(np.ceil(x1)) + 1, bg.shape[1])
        if not h > 0 or bottom - top < 2 or right - left < 2:
            return None
        band = sil_mod.difference(sil.image(frame)[top:bottom, left:right], bg[top:bottom, left:right])
        band = band > sil.threshold
        col = trunk_column(band)
        return None if col is None else (left + col + 0.5) / f
