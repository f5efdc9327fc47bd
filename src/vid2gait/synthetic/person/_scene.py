"""The scene around the person: a photographic backdrop and ground, sun and shade, shadows, sensor.

Convention
----------
Images are float32 BGR (height, width, 3), 0..255, output resolution. The backdrop is one of
scikit-image's bundled photographs (:data:`PHOTOS`, shipped offline with ``skimage.data``), cropped,
scaled and flipped at random above the ground line; the ground below it is a tiled ground texture
(:data:`GROUNDS`) seen in perspective (its texture grows toward the bottom of the frame). Light is a
static smooth field (shade of trees or buildings) that multiplies person and background alike, times a
slow global drift; a shadow is the person's coverage sheared onto the ground and blurred.
"""

from __future__ import annotations

import math

import numpy as np

from .._draw import _smooth_noise

__all__ = ["PHOTOS", "GROUNDS", "BACKGROUNDS", "make_scene", "light_field", "cast_shadow"]

#: skimage.data photographs used as backdrops (all ship with scikit-image, no download).
#: Close-ups of people and animals (astronaut, camera, chelsea), the starfield and the micrographs are
#: left out: a giant face behind a small walker, black sky or stained cells are not a street scene.
PHOTOS: tuple[str, ...] = ("rocket", "brick", "gravel", "coffee")
#: skimage.data textures used as the ground, with the BGR tint each is given.
GROUNDS: dict[str, tuple[float, float, float]] = {
    "grass": (75.0, 125.0, 100.0),
    "gravel": (140.0, 150.0, 155.0),
    "brick": (120.0, 130.0, 160.0),
}
#: Background kinds: a photograph with a ground, or a plain grey (for tests of the person alone).
BACKGROUNDS: tuple[str, ...] = ("photo", "plain")

#: Contrast kept of the ground textures (skimage's grass and gravel are lit harshly).
GROUND_CONTRAST = 0.55
#: Rows over which backdrop and ground blend, as a share of the height.
HORIZON_BLEND = 0.02
#: Light in full shade relative to full sun (the range drawn per clip): deep to light shade.
SHADE_RANGE = (0.45, 0.7)
#: Size of the shade blotches, in thigh lengths of the person (a tree's crown, a lamp post).
SHADE_CELL = 2.2
#: Width of the sun/shade boundary, in noise standard deviations (penumbra).
PENUMBRA = 0.35
#: Peak-to-peak global light drift over the clip (clouds), as a share.
LIGHT_DRIFT = 0.08
#: Darkness of a shadow in full sun, and how much the shadow is squashed onto the ground (range).
SHADOW_DEPTH, SHADOW_SQUASH = 0.5, (0.1, 0.3)
#: Largest horizontal shear of the shadow per unit of height (the sun's azimuth).
SHADOW_SHEAR = 0.9
_PLAIN_GREY = 150.0


def _photo(name: str) -> np.ndarray:
    import skimage.data

    img = np.asarray(getattr(skimage.data, name)(), dtype=np.float32)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    img = img[:, :, :3]
    if img.max() <= 1.0:
        img = img * 255.0
    return np.ascontiguousarray(img[:, :, ::-1])  # RGB to BGR


def _crop_to(rng: np.random.Generator, img: np.ndarray, w: int, h: int, zoom: float) -> np.ndarray:
    import cv2

    ih, iw = img.shape[:2]
    k = max(w / iw, h / ih) * zoom
    big = cv2.resize(
        img,
        (max(w, int(math.ceil(iw * k))), max(h, int(math.ceil(ih * k)))),
        interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR,
    )
    y0 = int(rng.integers(0, big.shape[0] - h + 1))
    x0 = int(rng.integers(0, big.shape[1] - w + 1))
    out = big[y0 : y0 + h, x0 : x0 + w]
    return out[:, ::-1].copy() if rng.random() < 0.5 else out.copy()


def _ground(rng: np.random.Generator, name: str, w: int, rows: int, scale: float) -> np.ndarray:
    """``rows`` rows of a ground texture in perspective: feature size grows 3x from top to bottom."""
    import cv2

    tex = _photo(name)[:, :, 0]
    tex = tex.mean() + GROUND_CONTRAST * (tex - tex.mean())
    tint = np.asarray(GROUNDS[name], np.float32) / max(float(tex.mean()), 1.0)
    near = np.linspace(1.0, 3.0, rows, dtype=np.float32)[:, None]  # magnification per row
    texel = max(scale / 40.0, 0.3)  # texture pixels per image pixel at the horizon
    xs = (np.arange(w, dtype=np.float32)[None, :] - w / 2.0) * texel / near + float(rng.uniform(0, 512))
    v = np.cumsum(4.0 * texel / near[:, 0]) + float(rng.uniform(0, 512))
    ys = np.broadcast_to(v[:, None], (rows, w)).astype(np.float32)
    th, tw = tex.shape
    g = cv2.remap(tex, np.mod(xs, tw - 1), np.mod(ys, th - 1), interpolation=cv2.INTER_LINEAR)
    return g[:, :, None] * tint[None, None, :]


def make_scene(
    rng: np.random.Generator,
    kind: str,
    size: tuple[int, int],
    ground_y: float,
    scale: float,
) -> np.ndarray:
    """The static background: a photograph above ``ground_y`` and a ground texture below it."""
    w, h = size
    if kind == "plain":
        return np.full((h, w, 3), _PLAIN_GREY, np.float32)
    photo = str(PHOTOS[int(rng.integers(len(PHOTOS)))])
    ground = list(GROUNDS)[int(rng.integers(len(GROUNDS)))]
    split = int(round(ground_y - 0.06 * h))  # the ground shows a little behind the feet
    out = np.empty((h, w, 3), np.float32)
    out[:] = _crop_to(rng, _photo(photo), w, h, zoom=float(rng.uniform(1.0, 1.8)))
    rows = h - split
    gnd = _ground(rng, ground, w, rows, scale)
    blend = max(2, int(HORIZON_BLEND * h))
    ramp = np.clip((np.arange(rows, dtype=np.float32) + 1) / blend, 0.0, 1.0)[:, None, None]
    out[split:] = out[split:] * (1 - ramp) + gnd * ramp
    return out


def light_field(
    rng: np.random.Generator,
    size: tuple[int, int],
    n_frames: int,
    scale: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static sun-and-shade field (h, w) in [shade, 1], its sunlit share (h, w) and per-frame gains."""
    w, h = size
    shade = float(rng.uniform(*SHADE_RANGE))
    noise = _smooth_noise(rng, (h, w), max(SHADE_CELL * scale, 4.0))
    sun = 1.0 / (1.0 + np.exp(-(noise - 0.2) / PENUMBRA))
    field = (shade + (1.0 - shade) * sun).astype(np.float32)
    phase = rng.uniform(0, 2 * np.pi)
    t = np.arange(n_frames) / max(n_frames, 1)
    gains = 1.0 + 0.5 * LIGHT_DRIFT * np.sin(2 * np.pi * 0.7 * t + phase)
    return field, sun.astype(np.float32), gains.astype(np.float32)


def cast_shadow(
    alpha: np.ndarray,
    ground_y: float,
    shear: float,
    squash: float,
    blur_px: float,
) -> np.ndarray:
    """The person's coverage thrown onto the ground: ``x + shear (g - y)``, ``g + squash (g - y)``."""
    import cv2

    h, w = alpha.shape
    # inverse map: for a ground pixel (x', y'), the body pixel y = g - (y' - g) / squash
    k = 1.0 / squash
    m = np.array([[1.0, -shear * k, shear * k * ground_y], [0.0, -k, ground_y * (1.0 + k)]], np.float64)
    shadow = cv2.warpAffine(alpha, m, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    shadow[: max(int(ground_y) - 2, 0)] = 0.0
    if blur_px > 0.3:
        shadow = cv2.GaussianBlur(shadow, (0, 0), blur_px)
    return np.clip(shadow, 0.0, 1.0)
