"""Writing frames to an mp4 file or a PNG frame folder, atomically."""

from __future__ import annotations

import logging
import math
import os
import shutil
import warnings
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from .._files import atomic_replace_dir
from ..errors import InputShapeError, Vid2GaitError
from ._ffmpeg import H264Pipe, ffmpeg_exe

__all__ = ["VideoWriter", "VideoWriteError", "write_video", "H264"]

logger = logging.getLogger(__name__)


class VideoWriteError(Vid2GaitError, OSError):
    """A video file or frame folder could not be written (an ``OSError`` too)."""


#: The fourcc that asks for H.264 (written by imageio-ffmpeg's ffmpeg, not OpenCV).
H264 = "avc1"


def _h264_or_none(tmp: Path, path: Path, fps: float, size: tuple[int, int]) -> H264Pipe | None:
    """An H.264 pipe to ``tmp``, or None (with a warning) when imageio-ffmpeg's ffmpeg cannot start."""
    exe = ffmpeg_exe()
    problem = "the imageio-ffmpeg package is not installed" if exe is None else ""
    if exe is not None:
        try:
            return H264Pipe(exe, tmp, fps, size)
        except OSError as exc:
            problem = f"its ffmpeg did not start ({exc})"
    warnings.warn(f"'{path}' is written as MPEG-4 Part 2 (mp4v), which browsers do not play: {problem}; "
                  "pip install imageio-ffmpeg for H.264", UserWarning, stacklevel=3)
    return None


class VideoWriter:
    """Write uint8 BGR frames to an mp4 file (fourcc ``mp4v``) or a folder of PNG frames.

    The output appears only when the writer is closed without error: frames go to a temporary name
    next to the target, renamed on :meth:`close`. An exception inside the ``with`` block (or a failed
    write) leaves no file behind.

    Parameters
    ----------
    path : path-like
        Target file (``.mp4``, or another suffix OpenCV's writer knows, such as ``.avi``), or a folder
        when the path has no suffix or ``frame_folder=True``. Frame files are ``frame_000000.png`` ...
    fps : float
        Frames per second (stored in the file; frame folders do not store it).
    frame_size : (width, height)
        Size of every frame in pixels.
    frame_folder : bool, optional
        Write PNG frames into a folder. Default: a folder exactly when ``path`` has no suffix.
    fourcc : str, default 'mp4v'
        Four-character codec code for video files. ``'avc1'`` (:data:`H264`) writes H.264 through the
        ffmpeg of the ``imageio-ffmpeg`` package, which browsers play; without it, ``mp4v`` with a
        warning.

    Raises
    ------
    VideoWriteError
        If OpenCV cannot open the file for writing, or a frame cannot be written.
    InputShapeError
        If a frame is not uint8 of shape (height, width, 3) matching ``frame_size``.

    Examples
    --------
    >>> with VideoWriter("out.mp4", 30, (320, 240)) as w:  # doctest: +SKIP
    ...     w.write(frame)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        fps: float,
        frame_size: tuple[int, int],
        *,
        frame_folder: bool | None = None,
        fourcc: str = "mp4v",
    ) -> None:
        self.path = Path(path)
        fps = float(fps)
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"VideoWriter fps must be a positive finite number; got {fps!r}")
        w, h = (int(v) for v in frame_size)
        if w <= 0 or h <= 0:
            raise ValueError(f"VideoWriter frame_size must be positive (width, height); got {frame_size!r}")
        self.fps = fps
        self.frame_size = (w, h)
        self.frame_folder = (self.path.suffix == "") if frame_folder is None else bool(frame_folder)
        self.n_written = 0
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.stem}.tmp{os.getpid()}{self.path.suffix}")
        self._writer: Any = None
        if self.frame_folder:
            if self._tmp.exists():
                shutil.rmtree(self._tmp)
            self._tmp.mkdir()
        else:
            if len(fourcc) != 4:
                raise ValueError(f"fourcc must have 4 characters; got {fourcc!r}")
            if fourcc == H264:
                self._writer = _h264_or_none(self._tmp, self.path, fps, (w, h))
                if self._writer is not None:
                    return
                fourcc = "mp4v"
            import cv2

            writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter.fourcc(*fourcc), fps, (w, h))
            if not writer.isOpened():
                writer.release()
                self._tmp.unlink(missing_ok=True)
                raise VideoWriteError(
                    f"could not open '{self.path}' for writing with codec {fourcc!r}: OpenCV's VideoWriter "
                    "failed; use an .mp4 or .avi path, or write a frame folder"
                )
            self._writer = writer

    def write(self, frame: np.ndarray) -> None:
        """Append one frame, uint8 of shape (height, width, 3), BGR, or (height, width) grey."""
        if self._closed:
            raise VideoWriteError(f"VideoWriter for '{self.path}' is closed; frames cannot be added")
        frame = np.asarray(frame)
        w, h = self.frame_size
        if frame.shape == (h, w) and frame.dtype == np.uint8:
            frame = np.repeat(frame[:, :, None], 3, axis=2)  # grey frames are written as BGR
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise InputShapeError(
                f"frame {self.n_written} for '{self.path}' must be uint8 of shape ({h}, {w}, 3) "
                f"(or ({h}, {w}) grey); got {frame.dtype} of shape {frame.shape}"
            )
        if self.frame_folder:
            import cv2

            name = self._tmp / f"frame_{self.n_written:06d}.png"
            if not cv2.imwrite(str(name), np.ascontiguousarray(frame)):
                self.abort()
                raise VideoWriteError(f"could not write frame {self.n_written} to '{self.path}'")
        elif self._writer is not None:
            try:
                self._writer.write(np.ascontiguousarray(frame))
            except OSError as exc:  # ffmpeg stopped
                self.abort()
                raise VideoWriteError(str(exc)) from None
        self.n_written += 1

    def close(self) -> None:
        """Finish the file and move it into place (a no-op when already closed)."""
        if self._closed:
            return
        self._closed = True
        if self._writer is not None:
            try:
                self._writer.release()
            except OSError as exc:  # ffmpeg failed
                self._tmp.unlink(missing_ok=True)
                raise VideoWriteError(str(exc)) from None
        if self.frame_folder:
            atomic_replace_dir(self._tmp, self.path)
        else:
            if not self._tmp.exists() or self._tmp.stat().st_size == 0:
                self._tmp.unlink(missing_ok=True)
                raise VideoWriteError(f"writing '{self.path}' produced no data; check the codec and disk")
            os.replace(self._tmp, self.path)
        logger.debug("wrote %d frames to '%s'", self.n_written, self.path)

    def abort(self) -> None:
        """Stop and remove the partial output; the target path is left as it was."""
        if self._closed:
            return
        self._closed = True
        if isinstance(self._writer, H264Pipe):
            self._writer.kill()
        elif self._writer is not None:
            self._writer.release()
        if self.frame_folder:
            shutil.rmtree(self._tmp, ignore_errors=True)
        else:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_video(
    path: str | os.PathLike[str],
    frames: np.ndarray,
    *,
    fps: float = 30.0,
    frame_folder: bool | None = None,
) -> Path:
    """Write an array of frames, shape (n_frames, height, width, 3) uint8 BGR, with :class:`VideoWriter`.

    Returns the path written.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.shape[0] == 0:
        raise InputShapeError(
            f"frames must have shape (n_frames, height, width, 3) with n_frames >= 1; got {frames.shape}"
        )
    with VideoWriter(path, fps, (frames.shape[2], frames.shape[1]), frame_folder=frame_folder) as w:
        for f in frames:
            w.write(f)
    return w.path
