"""Benchmark of person finding: its cost per frame against the tracker's on the same clip, and its
memory on a long clip (vtest.avi looped) showing that it does not grow with the clip.

Usage: ``python scripts/bench_people.py [--frames N] [--repeat R] [--loops L]``. Prints, for a rendered
320x240 walk: tracker ms/frame (``track_video`` from the keypoints of frame 0, its ``track_fps``),
person finding ms/frame (``find_people`` on the same frames in memory) and their ratio (the goal: at
most 0.20); for vtest.avi (768x576, when ``../shared`` is present): decoding ms/frame and person
finding ms/frame beyond decoding, and both the tracker (automatic initialisation) and person finding
on 80 frames in memory; then peak memory (tracemalloc, and the process's maximum resident
set) after 1, 2, ... L passes over vtest.avi streamed from the file. Each timing is the fastest of
``--repeat`` runs, all in this one run (the machine is shared: the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
import tracemalloc
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_SHARED = next((p for p in (ROOT.parent / "shared", Path("/work/shared")) if p.is_dir()),
               ROOT.parent / "shared")
VTEST = _SHARED / "data" / "video" / "opencv_vtest" / "vtest.avi"
#: Frames of vtest.avi tracked for the per-frame comparison on real footage (a walker crossing).
_REAL_SLICE = (480, 560)


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _looped(path: Path, loops: int) -> Iterator[np.ndarray]:
    from vid2gait.video import iter_frames

    for _ in range(loops):
        yield from iter_frames(path)


def rendered(n_frames: int, repeat: int) -> None:
    from vid2gait.people import find_people
    from vid2gait.synthetic import render_gait
    from vid2gait.track import track_video

    video = render_gait("walk", n_frames, rng=1, size=(320, 240))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track_video(video.frames[:3], init=video.keypoints_at(0))  # warm-up: imports, compiled kernels
        track_s = np.inf
        for _ in range(max(1, repeat)):
            res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
            track_s = min(track_s, 1.0 / res.timing["track_fps"])
    find_people(video.frames[:20], fps=video.fps)  # warm-up
    people_s = _best(lambda: find_people(video.frames, fps=video.fps), repeat) / n_frames
    print(f"rendered walk 320x240, {n_frames} frames: tracker {1e3 * track_s:.2f} ms/frame, person finding "
          f"{1e3 * people_s:.2f} ms/frame, ratio {people_s / track_s:.3f}")


def real(repeat: int, track: bool) -> None:
    from vid2gait.people import find_people
    from vid2gait.video import iter_frames

    n = sum(1 for _ in iter_frames(VTEST))
    decode_s = _best(lambda: sum(1 for _ in iter_frames(VTEST)), repeat) / n
    total_s = _best(lambda: find_people(VTEST), repeat) / n
    print(f"vtest.avi 768x576, {n} frames: decoding {1e3 * decode_s:.2f} ms/frame, person finding "
          f"{1e3 * (total_s - decode_s):.2f} ms/frame beyond decoding ({1e3 * total_s:.2f} with it)")
    if not track:
        return
    from vid2gait.track import track_video

    first, last = _REAL_SLICE
    frames = np.stack([f for i, f in enumerate(iter_frames(VTEST, max_frames=last)) if i >= first])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(frames, fps=10.0)  # automatic initialisation; vtest's people are tracked enlarged
    track_s = 1.0 / res.timing["track_fps"]
    people_s = _best(lambda: find_people(frames, fps=10.0), repeat) / len(frames)
    print(f"vtest.avi frames {first}-{last - 1} in memory: tracker {1e3 * track_s:.1f} ms/frame (automatic "
          f"init), person finding {1e3 * people_s:.2f} ms/frame, ratio {people_s / track_s:.3f}")


def _memory_child(passes: int, trace: bool) -> None:
    """One measurement in a fresh process, so that its maximum resident set is its own; with
    ``trace``, tracemalloc's peak instead (tracemalloc's own bookkeeping inflates the resident set)."""
    from vid2gait.people import find_people

    if trace:
        tracemalloc.start()
    people = find_people(_looped(VTEST, passes), fps=10.0)
    if trace:
        print(f"{people.n_frames} {len(people)} {tracemalloc.get_traced_memory()[1] / 2**20:.1f}")
    else:
        print(f"{_peak_rss_mb():.1f}")


def _peak_rss_mb() -> float:
    """This process's peak resident set: ``VmHWM`` of /proc/self/status where there is one (Linux's
    ``ru_maxrss`` keeps the high-water mark of the process that exec'd it, here the benchmark's parent
    after tracking), else ``ru_maxrss``."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(passes: int, *extra: str) -> list[str]:
    cmd = [sys.executable, __file__, "--memory-child", str(passes), *extra]
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split()


def memory(loops: int) -> None:
    print("peak memory streaming vtest.avi looped (795 frames a pass), fresh processes per row:")
    print(f"{'passes':>6} {'frames':>6} {'tracks':>6} {'tracemalloc MB':>14} {'peak RSS MB':>10}")
    for k in range(1, loops + 1):
        frames, tracks, peak = _child(k, "--trace")
        (rss,) = _child(k)
        print(f"{k:>6} {frames:>6} {tracks:>6} {peak:>14} {rss:>10}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--loops", type=int, default=4)
    ap.add_argument("--no-real-track", action="store_true",
                    help="skip tracking 80 frames of vtest.avi (about a minute)")
    ap.add_argument("--memory-child", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--trace", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.memory_child:
        _memory_child(args.memory_child, args.trace)
        return 0
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")
    rendered(args.frames, args.repeat)
    if VTEST.exists():
        real(args.repeat, not args.no_real_track)
        memory(args.loops)
    else:
        print(f"{VTEST} not found: the real-footage part is skipped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
