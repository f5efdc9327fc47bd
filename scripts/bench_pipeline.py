"""Benchmark `vid2gait run`: seconds of processing per second of video, and the speed-up of --jobs 2.

Renders synthetic walks (vid2gait.synthetic.render_gait, textured limbs, with keypoints) at 320x240 and
640x480, runs :func:`vid2gait.pipeline.run_folder` on each folder serially and with ``jobs=2``, and
prints a table (and optionally writes JSON). Run from the repository root::

    .venv/bin/python scripts/bench_pipeline.py [--seconds 4] [--clips 2] [--models ...] [--webm]
        [--repeats 1] [--json out.json]

"Faster than real time" means a ratio below 1 (seconds of processing per second of video). The stages
are seconds per second of video spent by the process running the video; with a spare core (serial runs
on 2 cores) the figures are drawn by a background process meanwhile: ``plots`` is then the time spent
waiting for them, ``plots (background)`` the background's own drawing time. With ``--repeats N`` each
run is repeated N times (interleaved) and the fastest is kept, as timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path


def _make_folder(root: Path, size: tuple[int, int], n_clips: int, seconds: float) -> tuple[Path, Path]:
    from vid2gait.synthetic import render_gait

    videos, init = root / "videos", root / "init"
    videos.mkdir(parents=True)
    init.mkdir()
    for k in range(n_clips):
        gait = "walk" if k % 2 == 0 else "run"
        clip = render_gait(gait, int(round(30 * seconds)), rng=1000 + k, size=size)
        tmp = clip.save(root / f"clip{k}")
        name = f"{gait}{k}"
        os.replace(tmp / "video.mp4", videos / f"{name}.mp4")
        os.replace(tmp / "keypoints.json", init / f"{name}.json")
        shutil.rmtree(tmp)
    return videos, init


def _run(videos: Path, init: Path, out: Path, jobs: int, models: list[str], webm: bool) -> dict:
    from vid2gait.pipeline import run_folder

    t0 = time.perf_counter()
    batch = run_folder(videos, out, init_dir=init, jobs=jobs, models=models, overwrite=True, webm=webm)
    wall = time.perf_counter() - t0
    video_s = sum(v.duration_s or 0.0 for v in batch.videos)
    stages: dict[str, float] = {}
    for v in batch.videos:
        for k, s in v.stage_seconds.items():
            stages[k] = stages.get(k, 0.0) + s
    return {"jobs": jobs, "wall_s": wall, "video_s": video_s,
            "s_per_video_s": wall / video_s if video_s else None, "n_ok": batch.n_ok,
            "n_videos": len(batch.videos),
            "stage_s_per_video_s": {k: s / video_s for k, s in stages.items()} if video_s else {}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="length of each clip (s)")
    parser.add_argument("--clips", type=int, default=2, help="clips per frame size")
    parser.add_argument("--models", nargs="+", default=None,
                        help="model kinds (default: the pipeline's, ar-ica ar-gauss lds)")
    parser.add_argument("--sizes", nargs="+", default=["320x240", "640x480"])
    parser.add_argument("--webm", action="store_true", help="also write the WebM copies of the overlays")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each configuration; fastest kept")
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args(argv)
    if args.models is None:
        from vid2gait.pipeline import DEFAULT_MODELS

        args.models = list(DEFAULT_MODELS)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_pipeline_") as tmp:
        for size_s in args.sizes:
            w, h = (int(v) for v in size_s.split("x"))
            root = Path(tmp) / size_s
            videos, init = _make_folder(root, (w, h), args.clips, args.seconds)
            serial = par = None
            for _ in range(max(1, args.repeats)):
                s1 = _run(videos, init, root / "out1", 1, args.models, args.webm)
                p2 = _run(videos, init, root / "out2", 2, args.models, args.webm)
                serial = s1 if serial is None or s1["wall_s"] < serial["wall_s"] else serial
                par = p2 if par is None or p2["wall_s"] < par["wall_s"] else par
            assert serial is not None and par is not None
            rows.append({"size": size_s, "serial": serial, "jobs2": par,
                         "speedup_jobs2": serial["wall_s"] / par["wall_s"]})
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}; {args.clips} clips of "
          f"{args.seconds:g} s per size; models {' '.join(args.models)}"
          f"{'; with WebM copies' if args.webm else ''}; fastest of {max(1, args.repeats)}")
    print(f"{'size':>8} {'s per s of video (jobs 1)':>26} {'(jobs 2)':>9} {'speed-up jobs 2':>16}   "
          "stages (jobs 1)")
    for r in rows:
        st = " ".join(f"{k} {v:.2f}" for k, v in r["serial"]["stage_s_per_video_s"].items())
        print(f"{r['size']:>8} {r['serial']['s_per_video_s']:>26.2f} {r['jobs2']['s_per_video_s']:>9.2f} "
              f"{r['speedup_jobs2']:>16.2f}   {st}")
        if r["serial"]["n_ok"] != r["serial"]["n_videos"] or r["jobs2"]["n_ok"] != r["jobs2"]["n_videos"]:
            print(f"  warning: not every video finished at {r['size']}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
