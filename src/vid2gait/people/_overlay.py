"""A contact sheet of a clip's person tracks: a few frames with every box and index drawn."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from ._result import People, PersonTrack

__all__ = ["draw_people"]

#: Box colours (BGR): the chosen person, a walker, any other person; bridged frames drawn thinner.
_CHOSEN, _WALKER, _OTHER = (0, 0, 255), (0, 200, 0), (255, 160, 0)
#: Width of one panel of the sheet, pixels (a 768-wide frame is halved: boxes and labels stay legible).
_PANEL_WIDTH = 480


def draw_people(source: str | os.PathLike[str] | np.ndarray, people: People, path: str | os.PathLike[str],
                *, chosen: PersonTrack | None = None, n_panels: int = 6, columns: int = 3) -> Path:
    """Write a PNG grid of ``n_panels`` evenly spaced frames with every person's box and index.

    ``source`` is the clip ``people`` came from (streamed again; only the chosen frames are kept).
    The chosen person is red, other walkers green, other people orange; bridged boxes are thin.
    """
    if n_panels < 1 or columns < 1:
        raise ValueError(f"n_panels and columns must be >= 1; got {n_panels} and {columns}")
    from ..video import iter_frames

    n = max(1, people.n_frames)
    wanted = sorted({int(round(i)) for i in np.linspace(0, n - 1, min(n_panels, n))})
    frames_iter = iter_frames(source) if isinstance(source, (str, os.PathLike)) else iter(source)
    panels = []
    for index, frame in enumerate(frames_iter):
        if index in wanted:
            panels.append(_panel(frame, index, people, chosen))
        if index >= wanted[-1]:
            break
    rows = [panels[i:i + columns] for i in range(0, len(panels), columns)]
    blank = np.zeros_like(panels[0])
    sheet = np.vstack([np.hstack(r + [blank] * (columns - len(r))) for r in rows])
    path = Path(path)
    if not cv2.imwrite(str(path), sheet):
        raise OSError(f"could not write '{path}'; check the folder exists and the name ends in .png")
    return path


def _panel(frame: np.ndarray, index: int, people: People, chosen: PersonTrack | None) -> np.ndarray:
    img = frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    zoom = _PANEL_WIDTH / img.shape[1]
    img = cv2.resize(img, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_AREA)
    for track in people.tracks:
        box = track.box_at(index)
        if box is None:
            continue
        i = index - int(track.frames[0])
        colour = _CHOSEN if chosen is not None and track.index == chosen.index else (
            _WALKER if track.is_walker else _OTHER)
        thick = 2 if track.cues[i] else 1
        x0, y0, x1, y1 = (int(round(v * zoom)) for v in box)
        cv2.rectangle(img, (x0, y0), (x1, y1), colour, thick)
        cv2.putText(img, str(track.index), (x0, max(10, y0 - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1,
                    cv2.LINE_AA)
    cv2.putText(img, f"frame {index}", (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                cv2.LINE_AA)
    return img
