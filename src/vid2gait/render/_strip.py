"""Still images of gaits: a film strip of the tracked and synthesized sequences (paper figures 1-2)."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..errors import InputShapeError, Vid2GaitError
from ..series import AngleSeries

if TYPE_CHECKING:
    from ..body import Skeleton
    from ..track import TrackResult
from ._draw import as_bgr, draw_label, draw_skeleton
from ._overlay import frames_of, synth_inputs, synth_panels

__all__ = ["write_synth_strip", "write_tracked_strip", "write_png"]

logger = logging.getLogger(__name__)

_PELVIS = 2


def write_png(image: np.ndarray, path: str | os.PathLike[str]) -> Path:
    """Write a BGR image as PNG, atomically; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise Vid2GaitError(f"could not encode a PNG for '{path}' from an image of shape {image.shape}")
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.png")
    tmp.write_bytes(buf.tobytes())
    os.replace(tmp, path)
    return path


def _columns(n: int, n_columns: int, span: int) -> np.ndarray:
    span = max(1, min(n, span))
    return np.unique(np.linspace(0, span - 1, num=min(n_columns, span)).round().astype(int))


def _crop(panel: np.ndarray, cx: float, width: int) -> np.ndarray:
    w = panel.shape[1]
    if not np.isfinite(cx):
        cx = w / 2
    x0 = int(np.clip(round(cx - width / 2), 0, max(0, w - width)))
    return panel[:, x0:x0 + width]


def _cell_width(kp: np.ndarray, h: int, w: int) -> int:
    ys = kp[..., 1]
    ys = ys[np.isfinite(ys)]
    height = float(np.percentile(ys, 99) - np.percentile(ys, 1)) if ys.size else 0.6 * h
    return int(np.clip(round(0.8 * height + 20), 40, w))


def write_synth_strip(
    original_frames: object,
    track_result: TrackResult,
    synth: Mapping[str, AngleSeries],
    path: str | os.PathLike[str],
    *,
    n_columns: int = 8,
    seconds: float = 2.0,
    root: str = "tracked",
    skeleton: Skeleton | None = None,
) -> Path:
    """A PNG film strip: one row per sequence (original, then each synthesis), ``n_columns`` frames.

    The seed paper's figures 1 and 2: top row the tracked gait over the video, then the Gaussian- and
    non-Gaussian-driven syntheses drawn with the tracked skeleton. Each cell is cropped around the
    figure's pelvis.

    Parameters
    ----------
    original_frames : ndarray of shape (n_frames, height, width[, 3]), sequence, or video object
        The input video.
    track_result : TrackResult
        Its track.
    synth : mapping of str to AngleSeries
        Label to synthesized angles, one row each.
    path : path-like
        PNG to write (atomically).
    n_columns : int
        Frames shown per row.
    seconds : float
        Time span the columns sample, from the first frame.
    root : {'tracked', 'steady'}
        Root of the stick figures (:func:`synth_keypoints`).
    skeleton : Skeleton, optional
        Overrides the tracked one.

    Returns
    -------
    Path
    """
    frames, n, skp = synth_inputs("write_synth_strip", original_frames, track_result, synth,
                                  root=root, skeleton=skeleton)
    kp = np.asarray(track_result.keypoints, dtype=float)
    h, w = as_bgr(frames[0]).shape[:2]
    cw = _cell_width(kp, h, w)
    cols = _columns(n, n_columns, int(round(seconds * track_result.angles.fps)))
    rows: list[list[np.ndarray]] = [[] for _ in range(1 + len(synth))]
    centres = [kp[:, _PELVIS, 0]] + [s[:, _PELVIS, 0] for s in skp.values()]
    for i in cols:
        panels = synth_panels(frames, track_result, skp, int(i), labels=False)
        for r, p in enumerate(panels):
            cell = _crop(p, centres[r][i], cw).copy()
            cv2.rectangle(cell, (0, 0), (cell.shape[1] - 1, cell.shape[0] - 1), (255, 255, 255), 1)
            rows[r].append(cell)
    names = ["original (tracked)"] + [f"{k} synthesis" for k in synth]
    lines = []
    for name, cells in zip(names, rows):
        line = np.concatenate(cells, axis=1)
        lines.append(draw_label(line, name, origin=(6, 6)))
    return write_png(np.concatenate(lines, axis=0), path)


def write_tracked_strip(
    video_frames: object,
    track_result: TrackResult,
    path: str | os.PathLike[str],
    *,
    n_columns: int = 6,
) -> Path:
    """A PNG of ``n_columns`` frames spread over the clip with the tracked skeleton drawn (a preview)."""
    frames = frames_of(video_frames)
    kp = np.asarray(track_result.keypoints, dtype=float)
    n = min(len(frames), kp.shape[0])
    if n == 0:
        raise InputShapeError("write_tracked_strip needs at least one frame; got 0")
    near = track_result.angles.facing
    cells = []
    for i in _columns(n, n_columns, n):
        img = draw_skeleton(frames[i], kp[i], near_side=near)
        cells.append(draw_label(img, f"frame {i}"))
    img = np.concatenate(cells, axis=1)
    if img.shape[1] > 1800:
        f = 1800 / img.shape[1]
        img = cv2.resize(img, (1800, int(round(img.shape[0] * f))), interpolation=cv2.INTER_AREA)
    return write_png(img, path)
