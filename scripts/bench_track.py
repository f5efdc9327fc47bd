"""Benchmark of the tracker: frames per second at 320x240, 640x480 and 1280x720, and the ratio of its
per-frame cost to one OpenCV DIS (fast preset) optical flow on the same frames.

Usage: ``python scripts/bench_track.py [--frames N] [--threads T]`` (prints a table; figures for
docs/benchmarks.md). Frames are rendered stick-figure walks (``vid2gait.synthetic``), tracked from the
keypoints of frame 0; rendering and initialisation are not timed.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def _dis_seconds_per_frame(frames: np.ndarray) -> float:
    import cv2

    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST)
    dis.calc(grey[0], grey[1], None)
    t0 = time.perf_counter()
    for a, b in zip(grey[:-1], grey[1:]):
        dis.calc(a, b, None)
    return (time.perf_counter() - t0) / (len(grey) - 1)


def main(argv: list[str] | None = None) -> int:
    import cv2

    from vid2gait.synthetic import render_gait
    from vid2gait.track import track_video

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--threads", type=int, default=None, help="cv2.setNumThreads (default: OpenCV's)")
    ap.add_argument("--gait", default="walk", choices=("walk", "run"))
    args = ap.parse_args(argv)
    if args.threads is not None:
        cv2.setNumThreads(args.threads)
    print(f"{'size':>10} {'frames':>6} {'track fps':>10} {'ms/frame':>9} {'DIS ms':>7} {'ratio':>6} "
          f"{'knee RMSE':>9}")
    for size in ((320, 240), (640, 480), (1280, 720)):
        video = render_gait(args.gait, args.frames, rng=1, size=size)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            track_video(video.frames[:3], init=video.keypoints_at(0))  # warm-up (imports, allocations)
            res = track_video(video.frames, init=video.keypoints_at(0))
        fps = res.timing["track_fps"]
        dis = _dis_seconds_per_frame(video.frames)
        err = np.degrees(res.angles.values - video.truth.values)
        knee = float(np.sqrt(np.nanmean(err[:, [3, 7]] ** 2)))
        print(f"{size[0]:>5}x{size[1]:<4} {video.n_frames:>6} {fps:>10.1f} {1000 / fps:>9.2f} "
              f"{1000 * dis:>7.2f} {1 / fps / dis:>6.1f} {knee:>9.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
