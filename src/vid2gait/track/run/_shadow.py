"""The person's box without their cast shadow, where the tracker uses it as a measurement of the root.

The people finder's box holds the person's foreground, and in sunlight that takes in the shadow the
person throws onto the ground: a band under the feet whose length changes with the light (sun or
shade), so the box's bottom, centre and height move with it. The finder's boxes and its choice of person
stay as they are (:mod:`vid2gait.people`); only the measurement the tracker takes from a box is refined
here: the box's bottom moves up to the feet's row.

A cast shadow darkens the ground by one common factor in every channel: the pixel is ``k`` times its
background with ``k`` in :data:`SHADOW_GAIN`, its chroma kept (Cucchiara et al. 2003, "Detecting moving
objects, ghosts and shadows in video streams"). The person's own pixels (clothing, skin) rarely are
the ground's colour scaled: the feet's row is the lowest row of the box, in the box's bottom
:data:`MAX_TRIM` share, that the person's non-shadow foreground joined to the legs spans
:data:`FEET_SHARE` of the box's height in; the rows under it are trimmed where shadow pixels outnumber
the person's there, or are empty (the finder's lower threshold and closing reach below the feet);
where the person's own pixels fill them, the box is kept.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..foreground import Silhouettes

__all__ = ["ShadowFreeBoxes", "feet_row", "joined_legs", "shadow_pixels", "side_columns"]

#: a cast shadow scales the ground's light by a factor in this range: the render's shadow in full sun
#: is 0.5 (SHADOW_DEPTH) blurred toward 1 at its edge; real shadows 0.35-0.95 (Cucchiara et al.); below
#: 0.3 a pixel is too dark to tell its chroma from the noise
SHADOW_GAIN = (0.3, 0.95)
#: a shadow pixel's channels are ``k`` times the background's within this many noise sd (per channel;
#: the noise sd is the foreground threshold's fifth, foreground/_background.threshold) ...
CHROMA_NOISE_SD = 3.0
#: ... or within this share of the background's value (skylight tints a real shadow slightly blue)
CHROMA_SHARE = 0.1
#: a row holds the feet where the person's non-shadow foreground spans this share of the box's height
#: (a shoe's sole seen from the side: 0.1-0.15 heights at the stance); specks of the ground's texture
#: inside a shadow that join the feet span less (render-person, 120 px: 2-6 px; at 0.03 they moved the
#: feet 7 px down in 2 of 90 frames; at 0.07 the box ended up to 6 px above vtest.avi's marked feet)
FEET_SHARE = 0.05
#: the person's pixels join the legs across gaps of up to twice this (px): clothing as grey as the
#: ground, darker, passes the shadow test in places (vtest.avi's jeans on the paving) and breaks the legs
JOIN_PX = 1
#: the shadow band takes at most this share of the box's height (render-person: the shadow squashed to
#: 0.1-0.3 of the height under the feet, boxes 117-140 px for a 120-px person): the feet are searched
#: in the box's bottom this share only, so that legs mistaken for a shadow cannot shrink it further
MAX_TRIM = 0.3
#: with ``sides``, a column of the box holds the person where their pixels span this share of its height
#: (an arm or a shin seen from the side: 0.1 heights and more; specks of the threshold's noise and of a
#: shadow's texture span a few px): the box's sides move in to the person's where the columns beside
#: hold more cast shadow than anything else (render-person in low sun: the shadow cast sideways made the
#: finder's box up to 0.9 heights wide, its centre 0.29 heights off the pelvis, scripts/diag_rootauto.py)
SIDE_COLUMN_SHARE = 0.05


def shadow_pixels(image: np.ndarray, background: np.ndarray, noise_sd: float) -> np.ndarray:
    """Per pixel of ``image`` (h, w, 3), whether it is its ``background`` darkened by a common factor
    in :data:`SHADOW_GAIN` with its chroma kept (within :data:`CHROMA_NOISE_SD` noise sd or
    :data:`CHROMA_SHARE` of the background per channel)."""
    img = np.asarray(image, dtype=np.float32)
    bg = np.asarray(background, dtype=np.float32)
    k = np.sum(img * bg, axis=-1) / np.maximum(np.sum(bg * bg, axis=-1), 1.0)  # least squares per pixel
    tol = np.maximum(np.float32(CHROMA_NOISE_SD * noise_sd), np.float32(CHROMA_SHARE) * bg)
    kept = np.all(np.abs(img - k[..., None] * bg) <= tol, axis=-1)
    return kept & (k >= SHADOW_GAIN[0]) & (k <= SHADOW_GAIN[1])


def joined_legs(foreground: np.ndarray, shadow: np.ndarray) -> np.ndarray | None:
    """The person's non-shadow pixels of a box's bottom band (``foreground``, ``shadow``: its masks) that
    join the legs coming down into it (8-connected, across gaps of :data:`JOIN_PX`, to the band's top
    row), or None where none do."""
    import cv2

    person = (foreground & ~shadow).astype(np.uint8)
    bridged = cv2.dilate(person, np.ones((2 * JOIN_PX + 1,) * 2, np.uint8))
    n, labels = cv2.connectedComponents(bridged, connectivity=8)
    legs = np.setdiff1d(np.unique(labels[0][person[0] > 0]), [0])
    if n < 2 or not legs.size:
        return None
    return np.isin(labels, legs) & (person > 0)


def side_columns(foreground: np.ndarray, person: np.ndarray, cast: np.ndarray, height: float
                 ) -> tuple[int, int] | None:
    """The person's first and last column in a box (masks over its rows and columns: ``foreground``,
    ``person`` the person's pixels: the body above the bottom band and the legs joined in it, ``cast``
    the band's cast shadow): columns whose person pixels span :data:`SIDE_COLUMN_SHARE` of ``height``;
    None where the box's sides stand (no such column, or the columns beside them hold less cast shadow
    than other foreground: the person's, a hand's reach)."""
    cols = np.flatnonzero(np.sum(person, axis=0) >= max(SIDE_COLUMN_SHARE * height, 1.0))
    if not cols.size:
        return None
    c0, c1 = int(cols[0]), int(cols[-1])
    beside = np.ones(foreground.shape[1], dtype=bool)
    beside[c0:c1 + 1] = False
    if not beside.any():
        return None
    shadow_px = int(np.sum(cast[:, beside]))
    if shadow_px == 0 or shadow_px < int(np.sum(foreground[:, beside] & ~cast[:, beside])):
        return None
    return c0, c1


def feet_row(foreground: np.ndarray, shadow: np.ndarray, height: float) -> int | None:
    """The feet's row in a box's bottom band: ``foreground`` and ``shadow`` (rows, columns) are the
    band's masks, its last row the box's bottom. The person's non-shadow pixels that join the legs
    (8-connected to the band's top row: specks of the ground's texture inside the shadow do not) reach
    down to the feet; their lowest row with :data:`FEET_SHARE` of ``height`` is the feet's, where the
    rows under it hold at least as much shadow as person (or nothing); None where the box's bottom
    stands."""
    joined = joined_legs(foreground, shadow)
    if joined is None:
        return None
    person = foreground & ~shadow
    counts = np.sum(joined, axis=1)
    found = np.flatnonzero(counts >= max(FEET_SHARE * height, 1.0))
    if not found.size:
        return None
    row = int(found[-1])
    if row >= len(counts) - 1:
        return None  # the feet are at the box's bottom
    below = slice(row + 1, None)
    cast = int(np.sum(foreground[below] & shadow[below]))
    if cast < int(np.sum(person[below])):
        return None  # more of the person than shadow under the feet: the person's (a foot off the legs)
    return row


class ShadowFreeBoxes:
    """A person's box (input px) with its bottom at the feet's row where a cast shadow lies under them:
    ``boxes(frame, box)``, from the clip's frames and colour background at the working size
    (``silhouettes``: the tracker's background model, built on first use; ``factor``: working px per
    input px). A grey clip, or a box without the band in the frame, keeps its box."""

    def __init__(self, silhouettes: Callable[[], Silhouettes], factor: float, sides: bool = False) -> None:
        self._silhouettes = silhouettes
        self.factor, self.sides = float(factor), sides

    def __call__(self, frame: int, box: np.ndarray) -> np.ndarray:
        from ..foreground import _background as sil_mod

        sil = self._silhouettes()
        bg = sil.background
        if bg.shape[-1] != 3:
            return box
        f = self.factor
        x0, y0, x1, y1 = (float(v) * f for v in box)
        h = y1 - y0
        # (a box down to the frame's border, a long shadow cut by it, ends at the frame's last row)
        top, bottom = int(round(y1 - MAX_TRIM * h)), min(int(round(y1)), bg.shape[0] - 1)
        left, right = max(int(np.floor(x0)), 0), min(int(np.ceil(x1)) + 1, bg.shape[1])
        if not h > 0 or top < 0 or bottom - top < 2 or right - left < 1:
            return box
        image = sil.image(frame)
        band, ground = image[top:bottom + 1, left:right], bg[top:bottom + 1, left:right]
        fg = sil_mod.difference(band, ground) > sil.threshold
        shadow = shadow_pixels(band, ground, sil.threshold / 5.0)
        row = feet_row(fg, shadow, h)
        out = np.array(box, dtype=float)
        if row is not None:
            out[3] = min(float(box[3]), (top + row) / f)
        if self.sides:
            cols = self._sides(image, fg, shadow, (max(int(round(y0)), 0), top, left, right), h)
            if cols is not None:
                out[0], out[2] = max(float(box[0]), (left + cols[0]) / f), min(float(box[2]),
                                                                              (left + cols[1] + 1) / f)
        return out

    def _sides(self, image: np.ndarray, fg: np.ndarray, shadow: np.ndarray, rect: tuple[int, int, int, int],
               h: float) -> tuple[int, int] | None:
        """The person's columns in the box (:func:`side_columns`): ``fg``, ``shadow``, the bottom band's
        masks; ``rect``: the box's first row, the band's first row, and the columns (working px)."""
        from ..foreground import _background as sil_mod

        sil = self._silhouettes()
        y0, top, left, right = rect
        legs = joined_legs(fg, shadow)
        if legs is None or top <= y0:
            return None
        body = image[y0:top, left:right]
        above = sil_mod.difference(body, sil.background[y0:top, left:right]) > sil.threshold
        return side_columns(np.vstack([above, fg]), np.vstack([above, legs]),
                            np.vstack([np.zeros_like(above), fg & shadow]), h)
