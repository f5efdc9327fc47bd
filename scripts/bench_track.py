"""Benchmark of the tracker: frames per second at 320x240, 640x480 and 1280x720, the ratio of its
per-frame cost to one OpenCV DIS (fast preset) optical flow on the same frames, and where the time goes.

Usage: ``python scripts/bench_track.py [--frames N] [--repeat R] [--threads T] [--gait walk|run]
[--no-prefetch] [--renderer stick|person [--sizes 320x240,640x480] [--seeds 0] [--inits keypoints,auto]
[--kernels base,on,off]]``
(prints two tables; figures for docs/benchmarks.md; "max RMSE" is the largest per-joint error over the
legs and the near arm, "far arm" the far arm's, degrees). Frames are rendered stick-figure walks
(``vid2gait.synthetic``), tracked from the keypoints of frame 0; rendering and initialisation are not
timed. "track fps" is the tracking loop; the silhouette check that follows it (``track_video``'s
``silhouette_check``, on by default) is printed apart ("silcheck ms" per frame) and with it ("fps w/
check"). By default the tracker builds the next frame's pyramid on a worker thread when the load average
leaves a core free (``TrackOptions.prefetch``; printed); ``--no-prefetch`` never does.
Each size is tracked ``--repeat`` times and the fastest run is reported (the machine is shared:
the load average is printed with it). "CPU ms" is the process CPU time of the whole ``track_video`` call
per frame (all threads; initialisation and silhouette check included), the least over the repeats: on a
loaded machine it varies far less than the wall-clock fps, so compare it between two checkouts run
back to back (``PYTHONPATH=... python scripts/bench_track.py`` on each). Frames larger than the working
height (240) are tracked at 240 rows, so the larger sizes differ by the reading and resizing of the
frames; the DIS flow runs on the input frames.

``--renderer person`` instead tracks footage-like renders of real motion capture (the CMU walk, across the
frame and on the spot; ``scripts/_bench_speed_person.py`` says what it prints: the frame loop's and the
whole call's fps, their ratio to one DIS flow, and where the whole call's time goes, per part and per
stage); ``--repeat`` defaults to 1 there.

``--memory`` instead measures the peak memory of ``vid2gait track`` (automatic initialisation, people
finding, silhouette check: the defaults) on a short and a long 1768x994 clip made from a real one
(``../shared/data/video/opencv_vtest/vtest.avi``, resized and played forward then backward to length, at
30 fps, written to ``--clips``, default ``/tmp/vid2gait_bench_memory``; never committed), each in its own
child process (``os.wait4``: that child's peak resident set), and prints both, their ratio, and the share
of the per-frame time that person finding (``vid2gait.people.find_people``) costs against the rest of
``track_video`` on the short clip (``--seconds SHORT,LONG``, default ``7,30``).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

_SIZES = ((320, 240), (640, 480), (1280, 720))


def _rmse_split(res, video) -> tuple[float, float]:
    """Largest per-joint RMSE (degrees) over the legs and the near arm, and over the far arm (hidden half
    of each stride and bridged; the accuracy tests report it separately)."""
    from vid2gait.conventions import JOINT_NAMES

    far = "left" if video.facing == "right" else "right"
    err = np.degrees(res.angles.values - video.truth.values)
    rmse = np.sqrt(np.nanmean(err ** 2, axis=0))
    is_far = [name.startswith((far + "_shoulder", far + "_elbow")) for name in JOINT_NAMES]
    return (float(max(r for r, f in zip(rmse, is_far) if not f)),
            float(max(r for r, f in zip(rmse, is_far) if f)))


def main(argv: list[str] | None = None) -> int:
    import cv2

    from vid2gait.synthetic import render_gait
    from vid2gait.track import track_video

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--repeat", type=int, default=None,
                    help="runs per size; the fastest is reported (default 3; 1 with --renderer person)")
    ap.add_argument("--threads", type=int, default=None, help="cv2.setNumThreads (default: OpenCV's)")
    ap.add_argument("--gait", default="walk", choices=("walk", "run"))
    ap.add_argument("--no-prefetch", action="store_true", help="no pyramid prefetch thread")
    ap.add_argument("--memory", action="store_true", help="peak memory of vid2gait track (see above)")
    ap.add_argument("--seconds", default="7,30", help="--memory: the short and long clips' seconds")
    ap.add_argument("--clips", default="/tmp/vid2gait_bench_memory", help="--memory: where the clips go")
    ap.add_argument("--renderer", default="stick", choices=("stick", "person"),
                    help="stick figures (vid2gait.synthetic) or render-person clips of mocap")
    ap.add_argument("--sizes", default="320x240,640x480", help="--renderer person: frame sizes")
    ap.add_argument("--seeds", default="0", help="--renderer person: render seeds (odd: facing left)")
    ap.add_argument("--inits", default="keypoints", help="--renderer person: keypoints and/or auto")
    ap.add_argument("--kernels", default="on",
                    help="--renderer person: the initialisation's compiled kernels 'on', 'off', 'base' "
                         "(scripts/_bench_speed_person.py) or several, e.g. 'base,on'")
    args = ap.parse_args(argv)
    if args.renderer == "person":
        from _bench_speed_person import person_bench

        sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes.split(",")]
        return person_bench(sizes, args.frames, [int(s) for s in args.seeds.split(",")],
                            [s.strip() for s in args.inits.split(",")],
                            1 if args.repeat is None else args.repeat, args.kernels.split(","))
    if args.repeat is None:
        args.repeat = 3
    if args.memory:
        from _bench_memory import memory_bench

        return memory_bench([float(s) for s in args.seconds.split(",")], args.clips)
    if args.no_prefetch:
        os.environ["VID2GAIT_NO_PREFETCH"] = "1"
    if args.threads is not None:
        cv2.setNumThreads(args.threads)
    from _bench_speed_person import dis_ms

    rows, stages = [], []
    used: set[bool] = set()  # whether the fastest runs built pyramids ahead (by default: a core free)
    for size in _SIZES:
        video = render_gait(args.gait, args.frames, rng=1, size=size)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            track_video(video.frames[:3], init=video.keypoints_at(0))  # warm-up (imports, allocations)
            best = None
            cpu = np.inf
            for _ in range(max(args.repeat, 1)):
                c0 = time.process_time()
                res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
                cpu = min(cpu, (time.process_time() - c0) / video.n_frames)
                if best is None or res.timing["track_fps"] > best.timing["track_fps"]:
                    best = res
        fps = best.timing["track_fps"]
        check_ms = 1000.0 * best.timing.get("check_seconds", 0.0) / max(video.n_frames - 1, 1)
        dis = dis_ms(video.frames, ("FAST",))["FAST"] / 1000.0  # s per frame pair
        rows.append((size, video.n_frames, fps, dis, *_rmse_split(best, video), check_ms, cpu))
        stages.append((size, best.timing.get("stages_ms", {})))
        used.add(bool(best.timing.get("pyramid_prefetch", False)))
    prefetch = "on" if used == {True} else "off" if used == {False} else "mixed"
    load = os.getloadavg()
    print(f"{args.gait}, {args.frames} frames, best of {args.repeat}; cv2 threads {cv2.getNumThreads()}; "
          f"pyramid prefetch {prefetch}; "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")
    print(f"{'size':>10} {'frames':>6} {'track fps':>10} {'ms/frame':>9} {'DIS ms':>7} {'ratio':>6} "
          f"{'max RMSE':>9} {'far arm':>8} {'silcheck ms':>11} {'fps w/ silcheck':>15} {'CPU ms':>7}")
    for size, n, fps, dis, err, err_far, check_ms, cpu in rows:
        print(f"{size[0]:>5}x{size[1]:<4} {n:>6} {fps:>10.1f} {1000 / fps:>9.2f} {1000 * dis:>7.2f} "
              f"{1 / fps / dis:>6.1f} {err:>9.2f} {err_far:>8.2f} {check_ms:>11.2f} "
              f"{1000 / (1000 / fps + check_ms):>15.1f} {1000 * cpu:>7.2f}")
    print("\nper-stage split, ms per frame (fastest run)")
    names = list(dict.fromkeys(k for _, st in stages for k in st))
    print(f"{'size':>10} " + " ".join(f"{k.split(' ')[0]:>8}" for k in names))
    for size, st in stages:
        print(f"{size[0]:>5}x{size[1]:<4} " + " ".join(f"{st.get(k, 0.0):>8.2f}" for k in names))
    print("(maps: support-map rendering and erosion, already counted inside align/search/refine/check/final)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
