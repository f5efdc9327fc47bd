"""H.264 MP4 through the ffmpeg binary that the ``imageio-ffmpeg`` wheel ships (it has libx264): the
codec every browser plays, where OpenCV's wheels write only MPEG-4 Part 2 (``mp4v``)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

__all__ = ["ffmpeg_exe", "H264Pipe", "H264_CRF", "H264_PRESET"]

#: x264 constant rate factor: 18 is visually lossless for drawn overlays (lower is larger).
H264_CRF = 18

#: x264 preset. Measured on the demo's 960x240 synthesis overlay (135 frames, busy 2-core machine, median
#: of 3): ``ultrafast`` 1.0 s and 1.30 MB, ``veryfast`` 2.5 s and 0.49 MB, OpenCV's mp4v 0.5 s and 1.54 MB.
#: Encoding time counts in every run; the files stay smaller than mp4v's.
H264_PRESET = "ultrafast"

#: Seconds to wait for ffmpeg to finish the file after the last frame.
_FINISH_TIMEOUT_S = 120


def ffmpeg_exe() -> str | None:
    """The path of imageio-ffmpeg's ffmpeg binary, or None when the package (or its binary) is missing."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:  # the wheel has no binary for this platform
        return None


class H264Pipe:
    """Raw BGR frames piped to ffmpeg, which writes an H.264 (yuv420p) MP4 at ``path``.

    Odd frame sizes are padded by one black row or column (yuv420p needs even sizes). Raises
    ``OSError`` when ffmpeg cannot be started; :meth:`release` raises it when ffmpeg failed.
    """

    def __init__(self, exe: str, path: Path, fps: float, frame_size: tuple[int, int]) -> None:
        w, h = frame_size
        cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "bgr24",
               "-s", f"{w}x{h}", "-r", f"{fps:.6g}", "-i", "-", "-an", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
               "-c:v", "libx264", "-preset", H264_PRESET, "-crf", str(H264_CRF), "-pix_fmt", "yuv420p",
               "-movflags", "+faststart", "-f", "mp4", str(path)]
        self.path = path
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE)

    def write(self, frame: np.ndarray) -> None:
        """Append one uint8 BGR frame of the writer's size."""
        assert self._proc.stdin is not None
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame).tobytes())
        except BrokenPipeError:
            raise OSError(f"ffmpeg stopped while writing '{self.path}': {self._errors()}") from None

    def release(self) -> None:
        """Finish the file; raise ``OSError`` (with ffmpeg's message) when it could not be written."""
        if self._proc.stdin is not None and not self._proc.stdin.closed:
            try:
                self._proc.stdin.close()
            except BrokenPipeError:
                pass
        try:
            code = self._proc.wait(timeout=_FINISH_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.kill()
            raise OSError(f"ffmpeg did not finish '{self.path}' in {_FINISH_TIMEOUT_S} s") from None
        message = self._errors()
        if code != 0:
            raise OSError(f"ffmpeg could not write '{self.path}' (exit {code}): {message}")

    def kill(self) -> None:
        """Stop ffmpeg at once (the partial file is the caller's to remove)."""
        self._proc.kill()
        for pipe in (self._proc.stdin, self._proc.stderr):
            if pipe is not None:
                try:
                    pipe.close()
                except BrokenPipeError:
                    pass
        self._proc.wait()

    def _errors(self) -> str:
        """ffmpeg's last message line (after it ended), its stderr closed."""
        if self._proc.stderr is None or self._proc.stderr.closed:
            return "no message"
        try:
            self._proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        text = self._proc.stderr.read().decode("utf-8", "replace").strip()
        self._proc.stderr.close()
        return text.splitlines()[-1] if text else "no message"
