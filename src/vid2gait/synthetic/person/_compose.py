"""The frame loop: people drawn into their layers, shadows on the ground, light, lens and sensor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._body import ClothedBody
from ._canvas import Canvas
from ._scene import SHADOW_DEPTH, cast_shadow

__all__ = ["Lighting", "compose_frames"]


@dataclass(frozen=True)
class Lighting:
    """Static light field (h, w), sunlit share (h, w), per-frame gains, and the shadows' geometry."""

    field: np.ndarray
    sun: np.ndarray
    gains: np.ndarray
    shadow: bool
    shear: float
    squash: float
    blur_px: float


def compose_frames(
    background: np.ndarray,
    people: list[tuple[ClothedBody, int]],
    lighting: Lighting,
    *,
    blur_sigma: float,
    noise_sigma: float,
    rng: np.random.Generator,
    with_labels: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Frames (n, h, w, 3) uint8 and, optionally, labels (n, h, w) int8 of the first (main) person.

    ``people`` lists (body, first frame) pairs, farthest first, the main person last; a body whose clip
    is shorter than the video is absent (walked off) after its last frame.
    """
    import cv2

    h, w = background.shape[:2]
    main = people[-1][0]
    n = main.n
    frames = np.empty((n, h, w, 3), np.uint8)
    labels = np.full((n, h, w), -1, np.int8) if with_labels else None
    canvases = [Canvas((w, h)) for _ in people]
    for t in range(n):
        layers = []
        for (body, first), canvas in zip(people, canvases, strict=True):
            k = t - first
            if not 0 <= k < body.n:
                continue
            canvas.clear()
            for piece in body.pieces(k):
                canvas.fill(piece.polygon, piece.patch, piece.affine, piece.label)
            layers.append((canvas.resolve(), body))
        ground = background
        if lighting.shadow:
            dark = np.zeros((h, w), np.float32)
            for (_, alpha, _), body in layers:
                dark = np.maximum(
                    dark,
                    cast_shadow(alpha, body.pl.ground_y, lighting.shear, lighting.squash, lighting.blur_px),
                )
            ground = background * (1.0 - SHADOW_DEPTH * lighting.sun * dark)[:, :, None]
        frame = ground
        for (colour, alpha, _), _body in layers:
            frame = frame * (1.0 - alpha)[:, :, None] + colour
        frame = frame * (lighting.field * lighting.gains[t])[:, :, None]
        if blur_sigma > 0:
            frame = cv2.GaussianBlur(frame, (0, 0), blur_sigma)
        if noise_sigma > 0:
            frame = frame + np.float32(noise_sigma) * rng.standard_normal((h, w, 3), dtype=np.float32)
        frames[t] = np.clip(frame + 0.5, 0.0, 255.0).astype(np.uint8)
        if labels is not None:
            for (_, _, lab), _body in layers:
                labels[t] = np.where(lab != -1, lab, labels[t])
    return frames, labels
