"""Tracker input: a path, a Video or a frame array -> grey float32 frames at the working resolution."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError

__all__ = ["Clip", "load_clip", "working_frames"]


@dataclass(frozen=True, eq=False)
class Clip:
    """The decoded input: frames as given (uint8), their rate and where they came from."""

    frames: np.ndarray  # (n, H, W, 3) or (n, H, W)
    fps: float
    source: str | None

    @property
    def frame_size(self) -> tuple[int, int]:
        return int(self.frames.shape[2]), int(self.frames.shape[1])


def load_clip(video_or_frames, *, fps: float | None = None) -> Clip:
    """Normalise the tracker's input.

    Parameters
    ----------
    video_or_frames : path-like, vid2gait.video.Video, ndarray or sequence of ndarrays
        A video file or frame folder, a decoded video, an ``(n, H, W, 3)`` / ``(n, H, W)`` array or a list
        of frames.
    fps : float, optional
        Frame rate for arrays (default 30).

    Raises
    ------
    VideoReadError
        If a path cannot be read.
    InputShapeError
        If the frames are not images or change size.
    SequenceTooShortError
        If there are fewer than 2 frames.
    """
    from ..video import Video, read_video

    source = None
    if isinstance(video_or_frames, str | os.PathLike):
        video_or_frames = read_video(Path(video_or_frames))
    if isinstance(video_or_frames, Video):
        frames, rate, source = video_or_frames.frames, video_or_frames.fps, str(video_or_frames.path)
    else:
        rate = 30.0 if fps is None else float(fps)
        if isinstance(video_or_frames, list | tuple):
            shapes = [np.shape(f) for f in video_or_frames]
            for i, s in enumerate(shapes):
                if s != shapes[0]:
                    raise InputShapeError(
                        f"frames change size: frame 0 is {shapes[0]} but frame {i} is {s}; "
                        "all frames of a clip must have one size")
            frames = np.asarray(video_or_frames)
        else:
            frames = np.asarray(video_or_frames)
    if frames.ndim not in (3, 4) or (frames.ndim == 4 and frames.shape[3] not in (1, 3, 4)):
        raise InputShapeError(
            f"frames must have shape (n_frames, height, width[, 3]); got {frames.shape}")
    if frames.shape[0] < 2:
        raise SequenceTooShortError(f"tracking needs a clip of at least 2 frames; got {frames.shape[0]}")
    if frames.shape[1] < 16 or frames.shape[2] < 16:
        raise InputShapeError(
            f"frames must be at least 16x16 pixels; got {frames.shape[2]}x{frames.shape[1]}")
    return Clip(frames=frames, fps=rate, source=source)


def working_frames(clip: Clip, working_height: int) -> tuple[list[np.ndarray], float]:
    """Grey uint8 frames at ``working_height`` rows.

    Taller frames are reduced (area averaging). Shorter ones are enlarged (bicubic): at 120 rows a
    thigh is ~20 px, too few pixels and too thin a pyramid for the fit (far leg of a 160x120 walk:
    hip/knee 9.7/22 deg RMSE at its own size, 0.36/0.53 deg enlarged to 240 rows).

    Returns
    -------
    frames : list of ndarray of uint8, shape (h, w)
    factor : float
        Working pixels per input pixel.
    """
    import cv2

    H = clip.frames.shape[1]
    factor = float(working_height) / H
    W = clip.frames.shape[2]
    size = (max(int(round(W * factor)), 1), max(int(round(H * factor)), 1))
    out = []
    for f in clip.frames:
        if f.ndim == 3 and f.shape[2] == 1:
            f = f[:, :, 0]
        if f.ndim == 3:
            bgr = np.ascontiguousarray(f[:, :, :3]).astype(np.uint8, copy=False)
            g = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        else:
            g = f.astype(np.uint8, copy=False)
        if size[1] != H:
            g = cv2.resize(g, size, interpolation=cv2.INTER_AREA if size[1] < H else cv2.INTER_CUBIC)
        out.append(g)
    factor = size[1] / H
    return out, factor
