"""Near/far (hence left/right) assignment of the fitted limbs, by a depth-ordered render against the image.

Private helper of :mod:`vid2gait.track._autoinit`.

Each hypothesis (which of the two fitted legs, and which of the two arms, is on the near side) gives a
label image: far arm, far leg, trunk and head, near leg, near arm, drawn back to front, so that where
limbs overlap the near one owns the pixels. The image is then explained by one colour per label; the
hypothesis with the smallest within-label colour spread wins. The cue is the crossing and the hip, where
the near thigh covers the far one: its colour continues through the overlap. With near and far limbs in
the same shade and texture, the hypotheses explain the image equally well and the choice is ambiguous;
:func:`assign` then keeps the arm that swings opposite to the near leg (arm-leg counter-swing) and reports
the ambiguity.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from . import _capsules as cap

logger = logging.getLogger(__name__)

_ORDER = ("arm_far", "leg_far", "trunk", "leg_near", "arm_near")


@dataclass(frozen=True)
class Sides:
    """Outcome of :func:`assign`.

    Attributes
    ----------
    leg_near, arm_near : {'a', 'b'}
        Which fitted leg and arm are on the near side.
    margin : float
        Relative cost gap between the best and the best hypothesis with the other leg near
        (0 = ambiguous).
    """

    leg_near: str
    arm_near: str
    margin: float


def label_image(p: np.ndarray, facing: int, leg_near: str, arm_near: str, box: tuple[int, int, int, int]
                ) -> np.ndarray:
    """Depth-ordered labels (0 background, 1..5 in ``_ORDER``) over ``box`` (x0, y0, x1, y1)."""
    x0, y0, x1, y1 = box
    out = np.zeros((y1 - y0, x1 - x0), np.uint8)
    ends, radii = cap.segments(p, facing)
    other = {"a": "b", "b": "a"}
    chains = {"arm_far": f"arm_{other[arm_near]}", "leg_far": f"leg_{other[leg_near]}", "trunk": "trunk",
              "leg_near": f"leg_{leg_near}", "arm_near": f"arm_{arm_near}"}
    origin = np.array([x0, y0], float)
    for label, name in enumerate(_ORDER, start=1):
        for i in cap.CHAIN_SEGMENTS[chains[name]]:
            a, b = np.round((ends[i] - origin) * 16).astype(np.int64)
            th = max(1, int(round(2 * radii[i])))
            cv2.line(out, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), label, th, cv2.LINE_8, 4)
    return out


def _cost(labels: np.ndarray, image: np.ndarray, sil: np.ndarray) -> float:
    """Sum over labels of the squared colour deviation from the label's mean, silhouette pixels only."""
    lab = labels[sil]
    pix = image[sil]
    total = 0.0
    for k in range(1, len(_ORDER) + 1):
        sel = pix[lab == k]
        if len(sel) > 1:
            total += float(((sel - sel.mean(axis=0)) ** 2).sum())
    return total


def assign(p: np.ndarray, facing: int, image: np.ndarray, sil: np.ndarray) -> Sides:
    """Choose the near leg and the near arm of fitted parameters ``p`` against ``image`` (h, w, c).

    Parameters
    ----------
    p : ndarray of shape (12,)
        Capsule-model parameters (:mod:`._capsules`), working pixels.
    facing : {+1, -1}
    image : ndarray of shape (h, w, c), float
        The frame the model was fitted to.
    sil : ndarray of bool, shape (h, w)
        The person's silhouette in that frame.
    """
    ys, xs = np.nonzero(sil)
    box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
    x0, y0, x1, y1 = box
    img = image[y0:y1, x0:x1]
    s = sil[y0:y1, x0:x1]
    costs = {}
    for leg in "ab":
        for arm in "ab":
            costs[leg, arm] = _cost(label_image(p, facing, leg, arm, box), img, s)
    best = min(costs, key=costs.__getitem__)
    other_leg = min((k for k in costs if k[0] != best[0]), key=costs.__getitem__)
    scale = max(costs[best], 1e-9)
    margin = (costs[other_leg] - costs[best]) / scale
    leg, arm = best
    arm_gap = abs(costs[leg, "a"] - costs[leg, "b"]) / scale
    if arm_gap < 0.01:
        # No appearance cue for the arms: the near arm swings opposite to the near leg.
        hip = {"a": p[cap.LEG_A[0]], "b": p[cap.LEG_B[0]]}
        swing = hip[leg] - hip["b" if leg == "a" else "a"]
        arm = "a" if (p[cap.ARM_A[0]] - p[cap.ARM_B[0]]) * swing < 0 else "b"
    logger.debug("side costs %s; margin %.4f", costs, margin)
    return Sides(leg_near=leg, arm_near=arm, margin=float(margin))
