"""The results of person finding: one :class:`PersonTrack` per person, gathered in a :class:`People`."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._detect import CUE_NAMES

__all__ = ["PersonTrack", "People"]


@dataclass(frozen=True)
class PersonTrack:
    """One person over the frames where they were seen (boxes in input pixels).

    Parameters
    ----------
    index : int
        Position in :attr:`People.tracks` (ordered by first frame), what ``--person N`` names.
    frames : ndarray of int, shape (n,)
        Consecutive frame indices, first to last seen (gaps bridged).
    boxes : ndarray of shape (n, 4)
        ``(x0, y0, x1, y1)`` per frame, input pixels.
    confidence : ndarray of shape (n,)
        In [0, 1]: 1 both cues, 0.6 one cue, 0.2 bridged by the prediction.
    cues : ndarray of int8, shape (n,)
        Index into :data:`CUE_NAMES` (``bridged``, ``blob``, ``detector``, ``both``).
    in_view : ndarray of bool, shape (n,)
        The whole body in view (detected, clear of the border, of full height).
    facing : {'left', 'right', 'toward', 'away', 'none'}
        From the track's own travel ('none': it travels under 0.3 heights).
    mean_height : float
        Mean box height over the in-view frames (all detected frames when none), input pixels.
    travel_px : float
        Net travel of the foot point over the track, input pixels.
    stride_hz : float
        Stride frequency of the leg motion (NaN when none was found).
    periodicity : float
        Autocorrelation of the leg signal at the step period, in [-1, 1].
    height_jitter : float
        Spread of the box height about its trend, as a share of its mean (a box jumping between body
        parts is no walker's).
    duration_s : float
        Length of the track, seconds.
    walker_score : float
        In [0, 1], :func:`vid2gait.people._evidence.walker_score`.
    is_walker : bool
        Periodic leg motion, whole body in view often enough, a steady box height.
    """

    index: int
    frames: np.ndarray
    boxes: np.ndarray
    confidence: np.ndarray
    cues: np.ndarray
    in_view: np.ndarray
    facing: str
    mean_height: float
    travel_px: float
    stride_hz: float
    periodicity: float
    height_jitter: float
    duration_s: float
    walker_score: float
    is_walker: bool

    @property
    def n_frames(self) -> int:
        """Frames of the track, bridged ones included."""
        return int(self.frames.size)

    @property
    def in_view_frames(self) -> np.ndarray:
        """Frame indices where the whole body is in view (where the tracker may initialise)."""
        return self.frames[self.in_view]

    @property
    def in_view_share(self) -> float:
        """Share of the track's frames with the whole body in view."""
        return float(self.in_view.mean()) if self.in_view.size else 0.0

    @property
    def travel_heights(self) -> float:
        """Net travel in body heights."""
        return self.travel_px / self.mean_height if self.mean_height > 0 else 0.0

    @property
    def cue_names(self) -> list[str]:
        """The cue of each frame, as names."""
        return [CUE_NAMES[int(c)] for c in self.cues]

    def box_at(self, frame: int) -> np.ndarray | None:
        """The box at ``frame`` (input pixels), or None outside the track."""
        i = int(frame) - int(self.frames[0]) if self.frames.size else -1
        return self.boxes[i] if 0 <= i < self.frames.size else None

    def contains(self, x: float, y: float, frame: int) -> bool:
        """Whether the point ``(x, y)`` (input pixels) lies in the box at ``frame``."""
        box = self.box_at(frame)
        return box is not None and bool(box[0] <= x <= box[2] and box[1] <= y <= box[3])

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary and per-frame boxes (pixels rounded to 0.1)."""
        return {
            "index": self.index, "first_frame": int(self.frames[0]), "last_frame": int(self.frames[-1]),
            "facing": self.facing, "mean_height_px": round(self.mean_height, 1),
            "travel_px": round(self.travel_px, 1), "travel_heights": round(self.travel_heights, 2),
            "stride_hz": None if not np.isfinite(self.stride_hz) else round(self.stride_hz, 3),
            "periodicity": round(self.periodicity, 3), "height_jitter": round(self.height_jitter, 3),
            "duration_s": round(self.duration_s, 3),
            "walker_score": round(self.walker_score, 3), "is_walker": self.is_walker,
            "in_view_share": round(self.in_view_share, 3),
            "in_view_frames": [int(f) for f in self.in_view_frames],
            "frames": [{"frame": int(f), "box": [round(float(v), 1) for v in b],
                        "confidence": round(float(c), 2), "cue": CUE_NAMES[int(q)]}
                       for f, b, c, q in zip(self.frames, self.boxes, self.confidence, self.cues)],
        }


@dataclass(frozen=True)
class People:
    """The person tracks of a clip.

    Parameters
    ----------
    tracks : tuple of PersonTrack
        Ordered by first frame; ``tracks[i].index == i``.
    n_frames : int
        Frames read.
    fps : float
    frame_size : (width, height)
        Input frame size, pixels.
    work_scale : float
        Input-to-work pixel factor the background model ran at.
    """

    tracks: tuple[PersonTrack, ...]
    n_frames: int
    fps: float
    frame_size: tuple[int, int]
    work_scale: float

    def __len__(self) -> int:
        return len(self.tracks)

    def __getitem__(self, index: int) -> PersonTrack:
        return self.tracks[index]

    def to_dict(self, chosen: PersonTrack | None = None) -> dict[str, object]:
        """JSON-ready dict: clip facts, the chosen index (or None), every track."""
        return {"n_frames": self.n_frames, "fps": self.fps, "frame_size": list(self.frame_size),
                "work_scale": round(self.work_scale, 4),
                "chosen": None if chosen is None else chosen.index,
                "people": [t.to_dict() for t in self.tracks]}

    def save_json(self, path: str | os.PathLike[str], chosen: PersonTrack | None = None) -> Path:
        """Write :meth:`to_dict` to ``path``; returns the path."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(chosen), indent=1) + "\n")
        return path
