"""Per-frame keypoints as files that other tools read: a CSV, and TRC (the marker format of OpenSim,
which Sports2D writes too).

Convention
----------
CSV: ``frame,time_s,<name>_x_px,<name>_y_px,...`` in :data:`vid2gait.conventions.KEYPOINT_NAMES` order,
image pixels (x right, y down, as in ``track.json``); empty cells where the track was lost. TRC: the same
keypoints as markers, units ``px``, X right and Y *up* (``frame_height - y``, the vertical axis up as
OpenSim expects), Z = 0 (one camera gives no depth); frames are numbered from 1; lost frames are empty.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from .._files import atomic_write_text
from ..conventions import KEYPOINT_NAMES
from ..errors import InputShapeError

__all__ = ["write_keypoints_csv", "write_trc", "write_track_keypoints"]


def _check(keypoints: np.ndarray, fps: float) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float)
    if kp.ndim != 3 or kp.shape[1:] != (len(KEYPOINT_NAMES), 2):
        raise InputShapeError(f"keypoints must have shape (n_frames, {len(KEYPOINT_NAMES)}, 2); "
                              f"got {kp.shape}")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number; got {fps!r}")
    return kp


def _cell(v: float) -> str:
    return f"{v:.2f}" if np.isfinite(v) else ""


def write_keypoints_csv(keypoints: np.ndarray, path: str | os.PathLike[str], *, fps: float,
                        start_frame: int = 0) -> Path:
    """Write keypoints of shape (n_frames, 15, 2), image pixels, as ``frame,time_s,<name>_x_px,...``."""
    kp = _check(keypoints, fps)
    buf = io.StringIO()
    buf.write(",".join(["frame", "time_s"] + [f"{n}_{a}_px" for n in KEYPOINT_NAMES for a in "xy"]) + "\n")
    for t, frame in enumerate(kp):
        cells = [str(start_frame + t), f"{(start_frame + t) / fps:.6f}"] + [_cell(v) for v in frame.ravel()]
        buf.write(",".join(cells) + "\n")
    atomic_write_text(path, buf.getvalue())
    return Path(path)


def write_trc(keypoints: np.ndarray, path: str | os.PathLike[str], *, fps: float, frame_height: int,
              start_frame: int = 0) -> Path:
    """Write keypoints of shape (n_frames, 15, 2), image pixels, as a TRC marker file (module notes)."""
    kp = _check(keypoints, fps)
    n = len(kp)
    path = Path(path)
    rows = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{fps:.6g}\t{fps:.6g}\t{n}\t{len(KEYPOINT_NAMES)}\tpx\t{fps:.6g}\t{start_frame + 1}\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(KEYPOINT_NAMES) + "\t\t",
        "\t\t" + "\t".join(f"{a}{k + 1}" for k in range(len(KEYPOINT_NAMES)) for a in "XYZ"),
        "",
    ]
    for t, frame in enumerate(kp):
        cells = [str(start_frame + t + 1), f"{(start_frame + t) / fps:.6f}"]
        for x, y in frame:
            ok = np.isfinite(x) and np.isfinite(y)
            cells += [_cell(x), _cell(frame_height - y), "0.00" if ok else ""]
        rows.append("\t".join(cells))
    atomic_write_text(path, "\n".join(rows) + "\n")
    return path


def write_track_keypoints(track: object, directory: str | os.PathLike[str]) -> tuple[Path, Path]:
    """``keypoints.csv`` and ``keypoints.trc`` of a :class:`~vid2gait.track.TrackResult` in ``directory``."""
    kp, angles, size = track.keypoints, track.angles, track.frame_size  # type: ignore[attr-defined]
    d = Path(directory)
    return (write_keypoints_csv(kp, d / "keypoints.csv", fps=angles.fps, start_frame=angles.start_frame),
            write_trc(kp, d / "keypoints.trc", fps=angles.fps, frame_height=size[1],
                      start_frame=angles.start_frame))
