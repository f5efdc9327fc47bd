"""A random outfit per person: garments, their looseness, colours and fabric textures.

Convention
----------
Widths are half-widths in thigh lengths (the body's unit), measured across the limb in the image of a
side view. The bare body under the clothes is the stick figure's capsules
(:data:`vid2gait.synthetic.RADII`); every garment is wider than the body part it covers, by its
``looseness`` factor. Colours are BGR, 0..255. A fabric patch is float32 (rows, cols, 3) in the
garment's own coordinates: columns along the limb, rows across it (row ``rows // 2`` on the axis), at
``res`` pixels per thigh length, so the texture moves and stretches with the limb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._draw import _smooth_noise
from .._figure import RADII

__all__ = ["Outfit", "random_outfit", "fabric_patch", "GARMENTS"]

#: Garment kinds that get their own fabric patch.
GARMENTS: tuple[str, ...] = ("shirt", "sleeve", "trousers", "shoe", "skin", "hair")

# Clothing colours (BGR) of everyday wear: navy, black, greys, white, beige, denim, olive, maroon, red,
# mustard, brown, teal.
_CLOTH = np.array(
    [
        (90, 40, 25),
        (30, 30, 32),
        (110, 110, 110),
        (170, 170, 165),
        (225, 228, 230),
        (150, 185, 205),
        (140, 95, 55),
        (60, 105, 95),
        (45, 40, 120),
        (50, 50, 190),
        (40, 150, 200),
        (40, 70, 110),
        (120, 120, 40),
    ],
    dtype=np.float32,
)
# Skin tones (BGR), light to dark.
_SKIN = np.array(
    [(170, 190, 235), (140, 170, 215), (110, 145, 195), (80, 115, 165), (55, 80, 120), (40, 55, 85)],
    dtype=np.float32,
)
# Hair colours (BGR): black, dark brown, brown, auburn, blond, grey.
_HAIR = np.array(
    [(20, 20, 25), (25, 35, 55), (40, 60, 95), (35, 60, 130), (90, 150, 190), (150, 150, 155)],
    dtype=np.float32,
)
_SHOE = np.array([(25, 25, 25), (230, 230, 230), (40, 60, 90), (80, 80, 80), (120, 60, 30)], dtype=np.float32)

#: Half-widths of the bare body parts (thigh lengths): the stick figure's capsules.
BODY_HALF_WIDTH: dict[str, float] = {**RADII, "hand": 0.06, "neck": 0.12}
#: Trunk half-depth (front to back) and half-width (side to side) of a chest, thigh lengths: a chest
#: about 24 cm deep and 36 cm wide for a 44 cm thigh.
TRUNK_HALF_DEPTH = 0.27
TRUNK_HALF_WIDTH = 0.40
#: Ranges of the looseness factors (garment half-width / body half-width) drawn per person: a fitted
#: to a baggy cut.
LOOSENESS_RANGE: dict[str, tuple[float, float]] = {
    "shirt": (1.12, 1.45),
    "sleeve": (1.30, 1.85),
    "trousers": (1.25, 1.75),
}
#: Probability of long sleeves, of shorts (bare shanks), of long hair.
P_LONG_SLEEVES, P_SHORTS, P_LONG_HAIR = 0.55, 0.2, 0.4
#: Contrast of the fine fabric grain and of the coarse blotches (std of the multiplicative pattern).
GRAIN_CONTRAST, BLOTCH_CONTRAST = 0.07, 0.06
#: Darkening at the rim of a garment relative to its axis (a cylinder lit from the front).
RIM_DARKENING = 0.35
#: Feature sizes of the grain, blotches and fold streaks, thigh lengths.
GRAIN_CELL, BLOTCH_CELL, FOLD_CELL = 0.025, 0.25, 0.09


@dataclass(frozen=True)
class Outfit:
    """One person's clothes and looks (see the module's Convention)."""

    colours: dict[str, np.ndarray]
    looseness: dict[str, float]
    long_sleeves: bool
    shorts: bool
    long_hair: bool
    stripes: bool
    seed: int = 0


def _pick(rng: np.random.Generator, table: np.ndarray, jitter: float = 12.0) -> np.ndarray:
    c = table[rng.integers(len(table))] + rng.normal(0.0, jitter, 3)
    return np.clip(c, 8, 245).astype(np.float32)


def random_outfit(rng: np.random.Generator) -> Outfit:
    """Draw an outfit: shirt and trousers of different colours, skin, hair and shoes."""
    shirt = _pick(rng, _CLOTH)
    trousers = _pick(rng, _CLOTH)
    while np.abs(trousers - shirt).sum() < 90:  # a shirt and trousers of one colour read as one blob
        trousers = _pick(rng, _CLOTH)
    colours = {
        "shirt": shirt,
        "sleeve": shirt,
        "trousers": trousers,
        "skin": _pick(rng, _SKIN, 6.0),
        "hair": _pick(rng, _HAIR, 6.0),
        "shoe": _pick(rng, _SHOE, 6.0),
    }
    loose = {k: float(rng.uniform(*r)) for k, r in LOOSENESS_RANGE.items()}
    return Outfit(
        colours=colours,
        looseness=loose,
        long_sleeves=bool(rng.random() < P_LONG_SLEEVES),
        shorts=bool(rng.random() < P_SHORTS),
        long_hair=bool(rng.random() < P_LONG_HAIR),
        stripes=bool(rng.random() < 0.3),
        seed=int(rng.integers(2**31)),
    )


def fabric_patch(
    rng: np.random.Generator,
    colour: np.ndarray,
    *,
    length: float,
    half_width: float,
    res: float,
    folds: bool = True,
    stripes: bool = False,
) -> np.ndarray:
    """A fabric texture for a garment ``length`` long and ``half_width`` wide (thigh lengths).

    Fine grain and coarse blotches (weave and dirt), soft fold streaks across the limb, optional
    stripes, and a cylinder's shading across the width, lit a little from above-front.
    """
    rows = max(5, int(np.ceil(2 * half_width * res)) + 4)
    cols = max(5, int(np.ceil(length * res)) + 4)
    grain = _smooth_noise(rng, (rows, cols), max(GRAIN_CELL * res, 1.2))
    blotch = _smooth_noise(rng, (rows, cols), max(BLOTCH_CELL * res, 2.0))
    gain = 1.0 + GRAIN_CONTRAST * grain + BLOTCH_CONTRAST * blotch
    if folds:
        fold = _smooth_noise(rng, (max(2, rows // 4), cols), max(FOLD_CELL * res, 2.0))
        fold = np.repeat(fold, int(np.ceil(rows / fold.shape[0])), axis=0)[:rows]
        gain *= 1.0 - 0.12 * np.clip(fold, 0.0, None)  # creases are darker, never lighter
    v = (np.arange(rows, dtype=np.float32) - (rows - 1) / 2.0) / max((rows - 1) / 2.0, 1.0)
    gain *= (1.0 - RIM_DARKENING * v**2 + 0.08 * v)[:, None]
    if stripes:
        period = max(0.12 * res, 3.0)
        band = 0.5 + 0.5 * np.sin(2 * np.pi * np.arange(cols) / period)
        gain *= (1.0 - 0.25 * (band > 0.6))[None, :]
    patch = np.asarray(colour, dtype=np.float32)[None, None, :] * gain[:, :, None]
    return np.clip(patch, 0, 255).astype(np.float32)
