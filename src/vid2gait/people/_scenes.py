"""Rendered clips with two people and their truth boxes, to measure person finding against.

Two stick-figure renders (:func:`vid2gait.synthetic.render_stick`) are composited with their label
masks: the walker crosses the view; the second person treads in place, stands and sways, or walks far
away (smaller, higher in the frame, the other way). The walker is drawn in front where they overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import JOINT_NAMES
from ..series import AngleSeries
from ..synthetic import StickVideo

__all__ = ["SCENE_KINDS", "PeopleScene", "render_people_scene", "truth_boxes"]

#: What the second person does.
SCENE_KINDS = ("treading", "swaying", "far_walker", "alone", "swaying_alone")
#: Swaying: hips, shoulders and trunk move together at this rate and amplitude (a person shifting
#: their weight and gesturing, no steps).
_SWAY_HZ = 0.4
_SWAY_HIP_DEG = 6.0
_SWAY_ARM_DEG = 25.0
_SWAY_LEAN_DEG = 4.0


@dataclass(frozen=True)
class PeopleScene:
    """Composited frames and the truth.

    ``boxes`` has shape (n_people, n_frames, 4): each person's full extent ``(x0, y0, x1, y1)`` in
    pixels (from their label mask, before occlusion), NaN where they are not drawn. Person 0 is the
    walker who crosses the view (``walker`` is None when the scene has no walker). ``stride_hz``: each
    person's stride frequency (NaN for one who does not step).
    """

    frames: np.ndarray
    fps: float
    boxes: np.ndarray
    walker: int | None
    stride_hz: tuple[float, ...]


def truth_boxes(labels: np.ndarray, offset: tuple[int, int] = (0, 0)) -> np.ndarray:
    """Bounding boxes ``(x0, y0, x1, y1)`` (pixel edges) of ``labels >= 0`` per frame, shifted by offset."""
    out = np.full((labels.shape[0], 4), np.nan)
    for i, lab in enumerate(labels):
        ys, xs = np.nonzero(lab >= 0)
        if xs.size:
            out[i] = [xs.min() + offset[0], ys.min() + offset[1], xs.max() + 1 + offset[0],
                      ys.max() + 1 + offset[1]]
    return out


def _sway_series(n_frames: int, fps: float) -> AngleSeries:
    t = np.arange(n_frames) / fps
    wave = np.sin(2 * np.pi * _SWAY_HZ * t)
    values = np.zeros((n_frames, len(JOINT_NAMES)))
    for j, name in enumerate(JOINT_NAMES):
        if name.endswith("hip"):
            values[:, j] = np.radians(_SWAY_HIP_DEG) * wave
        elif name.endswith("shoulder"):
            values[:, j] = np.radians(_SWAY_ARM_DEG) * (wave if name.startswith("left") else -wave)
        elif name.endswith("elbow"):
            values[:, j] = np.radians(15.0)
    motion = np.zeros((n_frames, 3))
    motion[:, 2] = np.radians(_SWAY_LEAN_DEG) * wave
    return AngleSeries(values, fps, JOINT_NAMES, facing="right", meta={"root_motion": motion})


def _walk(n_frames: int, fps: float, seed: int, stride_hz: float | None = None, **render: object
          ) -> tuple[StickVideo, float]:
    """A rendered walk and its stride frequency."""
    from ..synthetic import gait_angles, render_stick

    gait_rng, render_rng = np.random.default_rng(seed).spawn(2)
    series = gait_angles("walk", n_frames, fps=fps, rng=gait_rng, stride_hz=stride_hz)
    return (render_stick(series, rng=render_rng, with_labels=True, **render),  # type: ignore[arg-type]
            float(series.meta["stride_hz"]))


def render_people_scene(kind: str, *, n_frames: int = 90, fps: float = 30.0,
                        size: tuple[int, int] = (320, 240), rng: int = 0) -> PeopleScene:
    """A clip of a walker crossing and a second person doing ``kind`` (one of :data:`SCENE_KINDS`).

    ``'alone'``: the walker only; ``'swaying_alone'``: a swaying person only (no walker).
    """
    from ..synthetic import render_stick

    if kind not in SCENE_KINDS:
        raise ValueError(f"scene kind must be one of {SCENE_KINDS}; got {kind!r}")
    w, h = size
    seeds = np.random.default_rng(rng).integers(0, 2**31, size=3)
    walker, walker_hz = _walk(n_frames, fps, int(seeds[0]), size=size, facing="right")
    if kind == "swaying_alone":
        sway = render_stick(_sway_series(n_frames, fps), size=size, in_place=True, rng=int(seeds[1]),
                            with_labels=True)
        return PeopleScene(sway.frames, fps, truth_boxes(sway.labels)[None], None,  # type: ignore[arg-type]
                           (float("nan"),))
    if kind == "alone":
        return PeopleScene(walker.frames, fps, truth_boxes(walker.labels)[None], 0,  # type: ignore[arg-type]
                           (walker_hz,))
    small = (w // 2, h // 2)
    if kind == "treading":
        other, other_hz = _walk(n_frames, fps, int(seeds[1]), 0.8, size=small, facing="left", in_place=True)
        offset = (w // 2, h // 2 - h // 16)
    elif kind == "swaying":
        other = render_stick(_sway_series(n_frames, fps), size=small, in_place=True, rng=int(seeds[1]),
                             with_labels=True)
        other_hz = float("nan")
        offset = (w // 2, h // 2 - h // 16)
    else:
        other, other_hz = _walk(n_frames, fps, int(seeds[1]), 1.1, size=small, facing="left")
        offset = (w // 4, 0)
    frames = walker.frames.copy()
    ox, oy = offset
    region = frames[:, oy:oy + small[1], ox:ox + small[0]]
    mine = walker.labels[:, oy:oy + small[1], ox:ox + small[0]] >= 0  # type: ignore[index]
    theirs = (other.labels >= 0) & ~mine  # type: ignore[operator]
    region[theirs] = other.frames[theirs]
    boxes = np.stack([truth_boxes(walker.labels), truth_boxes(other.labels, offset)])  # type: ignore[arg-type]
    return PeopleScene(frames, fps, boxes, 0, (walker_hz, other_hz))
