"""Video I/O: mp4 and frame-folder round trips, atomic writes, and every read error."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vid2gait.errors import InputShapeError, VideoReadError
from vid2gait.video import VideoWriteError, VideoWriter, iter_frames, probe_video, read_video, write_video


def _frames(n=6, h=48, w=64, seed=0):
    # smooth content so that mp4 compression error is small and measurable
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h, w, 3)).astype(np.float32), (0, 0), 3)
    base = (base - base.min()) / (base.max() - base.min()) * 200 + 20
    return np.stack([np.roll(base, 2 * i, axis=1) for i in range(n)]).astype(np.uint8)


def test_mp4_round_trip(tmp_path):
    frames = _frames()
    path = write_video(tmp_path / "clip.mp4", frames, fps=25.0)
    video = read_video(path)
    assert video.frames.shape == frames.shape and video.frames.dtype == np.uint8
    assert video.fps == pytest.approx(25.0)
    # mp4v is lossy; on smooth content the mean error stays a few grey levels
    assert np.abs(video.frames.astype(float) - frames).mean() < 6.0
    info = probe_video(path)
    assert info.n_frames == 6 and info.frame_size == (64, 48) and info.fps == pytest.approx(25.0)
    assert len(read_video(path, max_frames=3)) == 3
    assert sum(1 for _ in iter_frames(path)) == 6
    assert read_video(path, fps=10).fps == 10.0


def test_frame_folder_round_trip_is_exact(tmp_path):
    frames = _frames()
    path = write_video(tmp_path / "frames", frames)  # no suffix: a folder of PNGs
    assert sorted(p.name for p in path.iterdir())[0] == "frame_000000.png"
    video = read_video(path)
    np.testing.assert_array_equal(video.frames, frames)  # PNG is lossless
    assert video.fps == 30.0
    assert read_video(path, fps=12.5).fps == 12.5
    info = probe_video(path)
    assert (info.n_frames, info.frame_size, info.fps) == (6, (64, 48), 30.0)


def test_folder_natural_order_and_jpeg(tmp_path):
    frames = _frames(n=12)
    for i, f in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"img{i}.png"), f)
    (tmp_path / "notes.txt").write_text("not a frame")
    video = read_video(tmp_path)
    np.testing.assert_array_equal(video.frames, frames)  # img10 after img9, not after img1
    jpg = tmp_path / "jpg"
    jpg.mkdir()
    cv2.imwrite(str(jpg / "a.JPG"), frames[0])
    assert read_video(jpg).frames.shape == (1, 48, 64, 3)


def test_overwrite_folder(tmp_path):
    write_video(tmp_path / "f", _frames(n=5))
    write_video(tmp_path / "f", _frames(n=3, seed=1))
    assert len(read_video(tmp_path / "f")) == 3


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.mp4"
    with pytest.raises(RuntimeError, match="boom"):
        with VideoWriter(target, 30, (64, 48)) as w:
            w.write(_frames(n=1)[0])
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    msg = r"must be uint8 of shape \(48, 64, 3\) \(or \(48, 64\) grey\); got uint8 of shape \(10, 10, 3\)"
    with pytest.raises(InputShapeError, match=msg):
        with VideoWriter(tmp_path / "frames", 30, (64, 48)) as w:
            w.write(np.zeros((10, 10, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_writer_errors(tmp_path):
    with pytest.raises(VideoWriteError, match=r"could not open '.*bad\.mp4' for writing with codec 'zzzz'"):
        VideoWriter(tmp_path / "bad.mp4", 30, (64, 48), fourcc="zzzz")
    assert not any(p.suffix == ".mp4" for p in tmp_path.iterdir())
    with pytest.raises(ValueError, match="fps must be a positive finite number; got 0.0"):
        VideoWriter(tmp_path / "x.mp4", 0, (64, 48))
    with pytest.raises(InputShapeError, match=r"frames must have shape .*; got \(3, 4\)"):
        write_video(tmp_path / "y.mp4", np.zeros((3, 4)))


def test_missing_path(tmp_path):
    with pytest.raises(VideoReadError, match=r"could not open '.*nope\.mp4': no such file or folder"):
        read_video(tmp_path / "nope.mp4")
    with pytest.raises(VideoReadError, match="no such file"):
        probe_video(tmp_path / "nope")


def test_corrupt_file(tmp_path):
    bad = tmp_path / "corrupt.mp4"
    bad.write_bytes(np.random.default_rng(0).bytes(4000))
    msg = r"could not open '.*corrupt\.mp4': (OpenCV cannot read it|no frames)"
    with pytest.raises(VideoReadError, match=msg):
        read_video(bad)
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    with pytest.raises(VideoReadError, match=r"could not open '.*empty\.avi'"):
        read_video(empty)


def test_no_frames_decoded(tmp_path):
    # a valid container header that holds no frame: a writer opened and closed at once
    path = tmp_path / "zero.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    w.release()
    with pytest.raises(VideoReadError, match="(no frames decoded|OpenCV cannot read it)"):
        read_video(path)


def test_folder_errors(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("x")
    with pytest.raises(VideoReadError, match=r"frame folder '.*empty': it holds no PNG or JPEG images"):
        read_video(empty)

    broken = tmp_path / "broken"
    broken.mkdir()
    f = _frames(n=2)
    cv2.imwrite(str(broken / "f0.png"), f[0])
    (broken / "f1.png").write_bytes(b"not a png")
    with pytest.raises(VideoReadError, match=r"could not read frame 'f1\.png' in folder '.*broken'"):
        read_video(broken)

    sizes = tmp_path / "sizes"
    sizes.mkdir()
    cv2.imwrite(str(sizes / "f0.png"), f[0])
    cv2.imwrite(str(sizes / "f1.png"), f[1][:40, :50])
    with pytest.raises(VideoReadError, match=r"frame 'f1\.png' .* is 50x40 but frame 'f0\.png' is 64x48"):
        read_video(sizes)


def test_bad_arguments(tmp_path):
    path = write_video(tmp_path / "f", _frames(n=2))
    with pytest.raises(ValueError, match="max_frames must be a positive integer or None; got 0"):
        read_video(path, max_frames=0)
    with pytest.raises(ValueError, match="fps must be a positive finite number; got -1.0"):
        read_video(path, fps=-1)


def test_grey_frames_are_written_as_bgr(tmp_path):
    grey = _frames(n=3)[:, :, :, 1]
    with VideoWriter(tmp_path / "g", 30, (64, 48)) as w:
        for f in grey:
            w.write(f)
    back = read_video(tmp_path / "g").frames
    np.testing.assert_array_equal(back, np.repeat(grey[..., None], 3, axis=3))
