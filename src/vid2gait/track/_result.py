"""`TrackResult`: what the tracker returns for one clip."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..conventions import KEYPOINT_NAMES
from ..errors import FileFormatError
from ..series import AngleSeries, atomic_write_text

__all__ = ["TrackResult"]


@dataclass(frozen=True, eq=False)
class TrackResult:
    """The tracked angles of one clip, with the fitted skeleton and per-frame diagnostics.

    Parameters
    ----------
    angles : AngleSeries
        The eight joint angles (radians; NaN where lost), with ``confidence``, ``root`` and ``facing``.
    keypoints : ndarray of shape (n_frames, 15, 2)
        Image positions of the fitted skeleton's keypoints (``KEYPOINT_NAMES`` order), pixels of the
        input video; NaN where lost.
    residuals : ndarray of shape (n_frames,)
        RMS photometric residual (grey levels) of the fit in each frame; NaN where not tracked.
    lost : ndarray of bool, shape (n_frames,)
        Frames where the track was lost (or that precede the initialisation frame).
    frame_size : (width, height)
        Size of the input frames, pixels.
    timing : dict
        ``{"seconds": ..., "fps": ...}`` and any per-stage split.
    info : dict
        Free-form metadata (source path, init method, parameters, version), written to ``track.json``.
    """

    angles: AngleSeries
    keypoints: np.ndarray
    residuals: np.ndarray
    lost: np.ndarray
    frame_size: tuple[int, int]
    timing: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def confidence(self) -> np.ndarray:
        """Per-frame confidence in [0, 1] (0 where lost)."""
        if self.angles.confidence is None:
            return (~self.lost).astype(float)
        return self.angles.confidence

    @property
    def n_frames(self) -> int:
        return self.angles.n_frames

    def save(self, directory: str | os.PathLike[str]) -> None:
        """Write ``angles.csv`` and ``track.json`` into ``directory`` (atomically, file by file)."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        self.angles.to_csv(d / "angles.csv")
        kp = np.where(np.isfinite(self.keypoints), np.round(self.keypoints, 2), np.nan)
        doc = {
            "format_version": 1,
            "frame_size": list(self.frame_size),
            "fps": self.angles.fps,
            "facing": self.angles.facing,
            "n_frames": self.n_frames,
            "n_lost": int(np.sum(self.lost)),
            "timing": self.timing,
            "info": self.info,
            "keypoint_names": list(KEYPOINT_NAMES),
            "keypoints": [[None if not np.isfinite(v) else float(v) for v in f.ravel()] for f in kp],
            "residuals": [None if not np.isfinite(r) else float(r) for r in self.residuals],
            "lost": [bool(v) for v in self.lost],
        }
        atomic_write_text(d / "track.json", json.dumps(doc) + "\n")

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> TrackResult:
        """Read a result written by :meth:`save`."""
        d = Path(directory)
        try:
            doc = json.loads((d / "track.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise FileFormatError(f"could not read '{d / 'track.json'}': {exc}") from exc
        series = AngleSeries.from_csv(d / "angles.csv", fps=doc["fps"])
        if doc.get("facing"):
            from dataclasses import replace

            series = replace(series, facing=doc["facing"])
        n = series.n_frames
        kp = np.array([[np.nan if v is None else v for v in f] for f in doc["keypoints"]], dtype=float)
        return cls(
            angles=series,
            keypoints=kp.reshape(n, len(KEYPOINT_NAMES), 2),
            residuals=np.array([np.nan if r is None else r for r in doc["residuals"]], dtype=float),
            lost=np.array(doc["lost"], dtype=bool),
            frame_size=tuple(doc["frame_size"]),  # type: ignore[arg-type]
            timing=doc.get("timing", {}),
            info=doc.get("info", {}),
        )
