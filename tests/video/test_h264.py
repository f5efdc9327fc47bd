"""H.264 MP4 through imageio-ffmpeg's ffmpeg (issue 15, item 4): what browsers play, with OpenCV's mp4v
as the fallback (and a warning) where the package is missing; the report plays it in a <video>."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import vid2gait.video._write as write_mod
from vid2gait.render._report import _video_parts
from vid2gait.video import H264, VideoWriter, read_video


def _frames(n: int = 30, size: tuple[int, int] = (160, 120)) -> np.ndarray:
    """A bright disc moving over a smooth gradient (a drawn overlay's kind of content)."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for t in range(n):
        img = np.dstack([(xx * 255 // w), (yy * 255 // h), np.full_like(xx, 90)]).astype(np.uint8)
        cv2.circle(img, (20 + 3 * t, h // 2), 12, (255, 255, 255), -1)
        out.append(img)
    return np.stack(out)


def _fourcc(path) -> str:
    cap = cv2.VideoCapture(str(path))
    code = int(cap.get(cv2.CAP_PROP_FOURCC))
    cap.release()
    return "".join(chr((code >> 8 * k) & 0xFF) for k in range(4)).lower()


def test_h264_mp4_decodes_to_the_frames_written(tmp_path):
    frames = _frames()
    path = tmp_path / "clip.mp4"
    with VideoWriter(path, 30.0, (160, 120), fourcc=H264) as w:
        for f in frames:
            w.write(f)
    assert _fourcc(path) in ("h264", "avc1")
    back = read_video(path)
    assert back.n_frames == 30 and back.frame_size == (160, 120) and back.fps == pytest.approx(30.0)
    # x264 at CRF 18, 4:2:0 chroma, on colour gradients: mean error under 3 grey levels (measured 2.24;
    # OpenCV's mp4v gives 2.38 on the same frames)
    err = np.abs(back.frames.astype(float) - frames.astype(float)).mean()
    assert err < 3.0, err
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]  # no temporary left


def test_without_imageio_ffmpeg_it_falls_back_to_mp4v_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.setattr(write_mod, "ffmpeg_exe", lambda: None)
    path = tmp_path / "clip.mp4"
    with pytest.warns(UserWarning, match="as MPEG-4 Part 2 .* imageio-ffmpeg package is not installed"):
        w = VideoWriter(path, 30.0, (160, 120), fourcc=H264)
    with w:
        for f in _frames(5):
            w.write(f)
    assert _fourcc(path) in ("mp4v", "fmp4") and read_video(path).n_frames == 5  # MPEG-4 Part 2


def test_the_report_plays_an_h264_file_and_links_an_mp4v_one(tmp_path):
    with VideoWriter(tmp_path / "tracked.mp4", 30.0, (160, 120), fourcc=H264) as w:
        for f in _frames(5):
            w.write(f)
    with VideoWriter(tmp_path / "synth_overlay.mp4", 30.0, (160, 120)) as w:  # OpenCV's mp4v
        for f in _frames(5):
            w.write(f)
    html = "\n".join(_video_parts(tmp_path, [("tracked", "tracked.mp4"), ("synth", "synth_overlay.mp4")]))
    assert '<video controls loop muted preload="metadata" src="tracked.mp4"' in html and "H.264" in html
    assert 'src="synth_overlay.mp4"' not in html and "synth_overlay.mp4, MPEG-4" in html
