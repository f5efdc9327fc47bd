"""Near/far (hence left/right) assignment of the fitted limbs, from occlusion order in the image.

Private helper of :mod:`vid2gait.track.init._auto`.

Where two capsules of the fitted model overlap, the pixels show the one in front. The near limbs are
drawn over the trunk and over the far limbs; the far limbs are hidden behind the trunk. So, for each pair
of fitted limbs (the two legs, the two arms), the mean colour of

- the part of limb ``X`` that overlaps the trunk: like ``X`` (``X`` in front) or like the trunk (``X``
  behind);
- the part where the two limbs overlap each other: like the nearer one;

decides which limb is near. Means over whole regions average the limb textures out. The trunk cue works
even when near and far limbs have the same shade (as long as limbs and trunk differ); the crossing cue
needs different shades. Where neither cue is present (no overlap, or one colour for everything), the
arms follow arm-leg counter-swing and the legs stay ambiguous: :attr:`Sides.leg_margin` is then ~0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .._shared import draw_capsules
from . import _capsules as cap

logger = logging.getLogger(__name__)

_MIN_PIXELS = 6  # a region smaller than this gives no evidence


@dataclass(frozen=True)
class Sides:
    """Outcome of :func:`assign`.

    Attributes
    ----------
    leg_near, arm_near : {'a', 'b'}
        Which fitted leg and arm (:mod:`._capsules`) are on the near side.
    leg_margin, arm_margin : float
        Evidence for the choice, in [0, 1] (0: no evidence; 1: every cue agrees).
    """

    leg_near: str
    arm_near: str
    leg_margin: float
    arm_margin: float


def _mask(ends: np.ndarray, radii: np.ndarray, segs: list[int], shape: tuple[int, int]) -> np.ndarray:
    return draw_capsules(ends[segs], radii[segs], shape)


def _mean(image: np.ndarray, region: np.ndarray) -> np.ndarray | None:
    n = int(region.sum())
    return image[region].mean(axis=0) if n >= _MIN_PIXELS else None


def _like(x: np.ndarray | None, a: np.ndarray | None, b: np.ndarray | None) -> tuple[float, float]:
    """Evidence that colour ``x`` is ``a`` rather than ``b``: (signed, absolute), squared grey levels."""
    if x is None or a is None or b is None:
        return 0.0, 0.0
    da, db = float(((x - a) ** 2).sum()), float(((x - b) ** 2).sum())
    return db - da, da + db


def _own(image: np.ndarray, sil: np.ndarray, masks: dict[str, np.ndarray], a: str, b: str,
         others: list[str]) -> np.ndarray | None:
    """Mean colour of the part of chain ``a`` that overlaps neither ``b``, the trunk nor ``others``."""
    rest = masks["trunk"] | masks[b]
    for o in others:
        rest = rest | masks[o]
    return _mean(image, sil & masks[a] & ~rest)


def _pair(image: np.ndarray, sil: np.ndarray, masks: dict[str, np.ndarray], a: str, b: str,
          others: list[str]) -> tuple[float, float]:
    """Evidence (signed, total) that chain ``a`` is in front of chain ``b`` (positive: ``a`` is near)."""
    ma, mb, mt = masks[a], masks[b], masks["trunk"]
    rest = np.zeros_like(sil)
    for o in others:
        rest |= masks[o]
    own_a = _own(image, sil, masks, a, b, others)
    own_b = _own(image, sil, masks, b, a, others)
    own_t = _mean(image, sil & mt & ~ma & ~mb & ~rest)
    signed, total = 0.0, 0.0
    # each limb against the trunk: in front, the overlap looks like the limb
    for own, m, other, sign in ((own_a, ma, mb, 1.0), (own_b, mb, ma, -1.0)):
        e, t = _like(_mean(image, sil & m & mt & ~other & ~rest), own, own_t)
        signed += sign * e
        total += t
    # the two limbs against each other, outside the trunk
    e, t = _like(_mean(image, sil & ma & mb & ~mt & ~rest), own_a, own_b)
    return signed + e, total + t


def _brightness_gap(image: np.ndarray, sil: np.ndarray, masks: dict[str, np.ndarray], a: str, b: str,
                    others: list[str]) -> float | None:
    """Mean brightness of chain ``a``'s own pixels minus ``b``'s, relative to their mean (None if unseen)."""
    ca, cb = _own(image, sil, masks, a, b, others), _own(image, sil, masks, b, a, others)
    if ca is None or cb is None:
        return None
    la, lb = float(ca.mean()), float(cb.mean())
    return (la - lb) / max(0.5 * (la + lb), 1.0)


#: Relative brightness difference between the two legs (and the two arms) above which the near and far
#: sides are taken to be shaded differently.
MIN_SHADE_GAP = 0.08


def assign(p: np.ndarray, facing: int, image: np.ndarray, sil: np.ndarray) -> Sides:
    """Choose the near leg and the near arm of fitted parameters ``p`` against ``image``.

    The arms are decided by occlusion (an upper arm always overlaps the trunk at the shoulder, the near
    one in front of it). The legs then by shading consistency when the two sides are shaded differently
    (the near leg is the brighter one if the near arm is the brighter arm: one light, one shade per
    side; with the far arm hidden, the near leg is the one shaded like the near arm), else by their own
    occlusion cues, else by arm-leg counter-swing.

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
    ends, radii = cap.segments(p, facing)
    c = cap.CHAIN_SEGMENTS
    masks = {k: _mask(ends, radii, c[k], sil.shape) for k in ("leg_a", "leg_b", "arm_a", "arm_b")}
    masks["trunk"] = _mask(ends, radii, c["trunk"], sil.shape)
    legs, arms = ["leg_a", "leg_b"], ["arm_a", "arm_b"]
    leg_e, leg_t = _pair(image, sil, masks, "leg_a", "leg_b", arms)
    arm_e, arm_t = _pair(image, sil, masks, "arm_a", "arm_b", legs)
    leg_margin = abs(leg_e) / leg_t if leg_t > 0 else 0.0
    arm_margin = abs(arm_e) / arm_t if arm_t > 0 else 0.0
    hip_gap = p[cap.LEG_A[0]] - p[cap.LEG_B[0]]
    shoulder_gap = p[cap.ARM_A[0]] - p[cap.ARM_B[0]]
    arm_near = "a" if arm_e >= 0 else "b"
    leg_near = "a" if leg_e >= 0 else "b"
    shade_leg = _brightness_gap(image, sil, masks, "leg_a", "leg_b", arms)
    shade_arm = _brightness_gap(image, sil, masks, "arm_a", "arm_b", legs)
    how = "leg occlusion"
    if arm_margin > 0.1 and shade_leg is not None and shade_arm is not None and \
            min(abs(shade_leg), abs(shade_arm)) > MIN_SHADE_GAP:
        near_arm_brighter = (shade_arm > 0) == (arm_near == "a")
        leg_near = "a" if (shade_leg > 0) == near_arm_brighter else "b"
        leg_margin = max(leg_margin, min(1.0, min(abs(shade_leg), abs(shade_arm)) / (2 * MIN_SHADE_GAP)))
        how = "shading"
    elif arm_margin > 0.1 and shade_leg is not None and abs(shade_leg) > MIN_SHADE_GAP and \
            _own(image, sil, masks, f"arm_{arm_near}", f"arm_{'b' if arm_near == 'a' else 'a'}", legs) \
            is not None:
        # the far arm is hidden: the near leg is the one shaded like the near arm
        near_arm = _own(image, sil, masks, f"arm_{arm_near}", f"arm_{'b' if arm_near == 'a' else 'a'}", legs)
        own_a = _own(image, sil, masks, "leg_a", "leg_b", arms)
        own_b = _own(image, sil, masks, "leg_b", "leg_a", arms)
        assert near_arm is not None and own_a is not None and own_b is not None  # shade_leg was found
        closer_a = abs(float(own_a.mean() - near_arm.mean())) < abs(float(own_b.mean() - near_arm.mean()))
        leg_near = "a" if closer_a else "b"
        leg_margin = max(leg_margin, min(1.0, abs(shade_leg) / (2 * MIN_SHADE_GAP)))
        how = "shading like the near arm"
    elif arm_margin > 0.1 and leg_margin < 0.1:
        # the near leg swings opposite to the near arm
        leg_near = "a" if (hip_gap * shoulder_gap < 0) == (arm_near == "a") else "b"
        how = "counter-swing"
    elif arm_margin <= 0.1:
        arm_near = "a" if (shoulder_gap * hip_gap < 0) == (leg_near == "a") else "b"
    logger.debug("sides by %s: legs %.0f of %.0f, arms %.0f of %.0f, shade %s / %s", how, leg_e, leg_t,
                 arm_e, arm_t, shade_leg, shade_arm)
    return Sides(leg_near=leg_near, arm_near=arm_near, leg_margin=float(leg_margin),
                 arm_margin=float(arm_margin))
