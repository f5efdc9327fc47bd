"""From video (issue 16, part (e) of ``bench_recognize.py``): how much does tracking cost in recognition?

Mocap takes are rendered as stick-figure clips (``render_stick`` driven by the take's angles, 320x240,
the first :data:`N_FRAMES` frames at 30 fps), tracked with ``track_video`` (initialised from the
render's keypoints at frame 0), and the tracked angles are classified against a gallery of mocap models;
the same probes' mocap angles (the same frames) give the accuracy without tracking. Two tasks:

* style: :data:`TAKES_PER_STYLE` walks of each of the seven Bandai Namco dataset-2 styles are probes; the
  gallery is every other dataset-2 walk (mocap).
* walk against run: CMU walks and runs (:data:`CMU_TRIALS`) are probes; the gallery is every dataset-2
  walk and run (mocap), labelled walk or run (other people, other studio).

Per distance (AR(3) Gaussian models; the input distance needs ICA fits and is left out, it is weak on
mocap already) and for the static-statistics 1-NN baseline (fitted on the joints each probe observes).
Run alone: ``.venv/bin/python scripts/bench_recognize_video.py [--cache DIR]``; tracked angles are
cached in ``DIR`` (default a folder under the system's temporary folder) so a rerun skips the tracking.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from vid2gait import AngleSeries  # noqa: E402
from vid2gait.errors import InputShapeError, SequenceTooShortError  # noqa: E402
from vid2gait.mocap import load_mocap  # noqa: E402
from vid2gait.models import longest_finite_run  # noqa: E402
from vid2gait.recognize import BaselineClassifier, GaitClassifier, prepare_series  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BANDAI = Path("/work/shared/data/mocap/bandai_namco/dataset-2")
CMU = Path("/work/shared/data/mocap/cmu")
FIXTURE_CMU = ROOT / "fixtures" / "mocap" / "cmu"
#: Frames rendered and tracked per take: 5 s at 30 fps, 3-5 strides; keeps the whole part near five
#: minutes of CPU (the tracker: ~50 ms of CPU per 320x240 frame).
N_FRAMES = 150
SIZE = (320, 240)
#: Probe walks per Bandai style (the first takes of each style; the rest are the gallery).
TAKES_PER_STYLE = 2
#: CMU probes: walk or run (CMU index descriptions, ../shared/data/mocap/SOURCES.md).
CMU_TRIALS = {"02_01": "walk", "07_01": "walk", "16_15": "walk", "02_03": "run", "09_06": "run",
              "16_35": "run"}
#: Render conditions: the clean default, and a hard one (flat limbs without texture for the optical
#: flow, cluttered background, sensor noise and blur), each a set of ``render_stick`` keywords.
CONDITIONS = {"clean": {}, "hard": {"texture": "plain", "background": "clutter", "noise_sigma": 6.0,
                                     "blur_sigma": 1.0}}
DISTANCES = ("martin", "subspace", "binet-cauchy", "mean")
MODEL = "ar-gauss"
WORKERS = 2
#: (method, probe set) to the number of probes it could not classify (shown in each table)
REFUSED: dict[tuple[str, str], int] = {}
BASE = "static stats, 1-NN"


def _cmu_file(trial: str) -> Path | None:
    subject = f"subject{trial.split('_')[0]}"
    for root in (FIXTURE_CMU, CMU):
        if (root / subject / f"{trial}.amc").is_file():
            return root / subject / f"{trial}.amc"
    return None


def probe_take(path: Path) -> AngleSeries:
    """The first :data:`N_FRAMES` gap-free frames of a take at 30 fps (what is rendered)."""
    take = longest_finite_run(load_mocap(path, fps=30.0))
    return take.crop(0, min(N_FRAMES, take.n_frames))


def render_and_track(job: tuple[str, str, str, str]) -> tuple[str, float, float, float]:
    """Render the take's first frames, track them, write the tracked angles; (name, CPU s, mean
    absolute error over the tracked values in degrees, share of the angle values tracked)."""
    from vid2gait.synthetic import render_stick
    from vid2gait.track import track_video

    name, path, condition, out = job
    t0 = time.process_time()
    video = render_stick(probe_take(Path(path)), size=SIZE, rng=0, **CONDITIONS[condition])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        angles = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps).angles
    angles.to_csv(out)
    err = np.degrees(np.abs(angles.values - video.truth.select(angles.joint_names).values))
    return name, time.process_time() - t0, float(np.nanmean(err)), float(np.isfinite(angles.values).mean())


def tracked(jobs: dict[str, Path], cache: Path) -> dict[str, dict[str, AngleSeries]]:
    """Tracked angles of every probe take in every render condition (from the cache when there)."""
    cache.mkdir(parents=True, exist_ok=True)
    csv = {(n, c): cache / f"{n}.{c}.csv" for n in jobs for c in CONDITIONS}
    todo = [(n, str(jobs[n]), c, str(p)) for (n, c), p in csv.items() if not p.is_file()]
    errors: dict[str, list[tuple[float, float, float]]] = {c: [] for c in CONDITIONS}
    if todo:
        with ProcessPoolExecutor(WORKERS) as pool:
            for (name, _, cond, _), (_, cpu, err, seen) in zip(todo, pool.map(render_and_track, todo),
                                                                strict=True):
                errors[cond].append((err, seen, cpu))
                print(f"  tracked {name} ({cond}): {cpu:.1f} s CPU, mean abs error {err:.2f} deg, "
                      f"{seen:.0%} tracked", file=sys.stderr)
    for cond, rows in errors.items():
        if rows:
            e, seen, cpu = np.array(rows).T
            print(f"- tracking, {cond} render: mean absolute angle error per take {e.min():.2f}-"
                  f"{e.max():.2f} deg (median {np.median(e):.2f}) over the {seen.mean():.0%} of angle values "
                  "tracked "
                  f"(per take {seen.min():.0%}-{seen.max():.0%}; the rest hidden or lost); "
                  f"{cpu.sum():.0f} s CPU in all")
    print()
    return {c: {n: AngleSeries.from_csv(csv[n, c]) for n in jobs} for c in CONDITIONS}


def accuracies(gallery: list[AngleSeries], labels: np.ndarray, probes: dict[str, list[AngleSeries]],
               truth: np.ndarray) -> dict[str, dict[str, float]]:
    """Accuracy of each method (distance or baseline) on each probe set (mocap, tracked)."""
    out: dict[str, dict[str, float]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for d in DISTANCES:
            clf = GaitClassifier(model=MODEL, distance=d).fit(gallery, labels)
            out[d] = {k: _score(lambda s, c=clf: c.predict([s])[0], p, truth, (d, k))
                      for k, p in probes.items()}
        out[BASE] = {k: _baseline(gallery, labels, p, truth, (BASE, k)) for k, p in probes.items()}
    return out


def _score(predict, probes: list[AngleSeries], truth: np.ndarray, key: tuple[str, str]) -> float:
    """Share of probes labelled right; a probe the package refuses (no joint observed in half its
    frames, or a gap-free run too short for the model) counts as wrong and is counted in REFUSED."""
    right, refused = [], 0
    for s, y in zip(probes, truth, strict=True):
        try:
            right.append(predict(s) == y)
        except (SequenceTooShortError, InputShapeError):
            refused += 1
            right.append(False)
    REFUSED[key] = refused
    return float(np.mean(right))


def _baseline(gallery: list[AngleSeries], labels: np.ndarray, probes: list[AngleSeries],
              truth: np.ndarray, key: tuple[str, str]) -> float:
    """The baseline fitted on the joints each probe observes (a tracked probe may miss some)."""
    fitted: dict[tuple[str, ...], BaselineClassifier] = {}

    def predict(s: AngleSeries) -> str:
        joints = tuple(prepare_series(s).joint_names)
        if joints not in fitted:
            fitted[joints] = BaselineClassifier("knn", features="stats").fit(
                [g.select([j for j in joints if j in g.joint_names]) for g in gallery], labels)
        return str(fitted[joints].predict([s])[0])

    return _score(predict, probes, truth, key)


def _table(title: str, acc: dict[str, dict[str, float]], probes: dict[str, list[AngleSeries]]) -> None:
    conds = [k for k in next(iter(acc.values())) if k != "mocap"]
    print(f"{title}\n\n| method | from mocap | " + " | ".join(f"tracked, {c} render" for c in conds) + " |")
    print("|---" * (2 + len(conds)) + "|")
    for name, a in acc.items():
        cells = [f"{a[k]:.0%}" + (f" ({REFUSED[name, k]} refused)" if REFUSED.get((name, k)) else "")
                 for k in ["mocap", *conds]]
        print(f"| {name} | " + " | ".join(cells) + " |")
    REFUSED.clear()
    print("\nA probe refused (no joint observed in half its frames, or its gap-free run too short for "
          "AR(3), or for the baseline a gallery joint it lacks) counts as wrong.\n")


def main(cache: Path | None = None) -> int:
    if not BANDAI.is_dir():
        print(f"{BANDAI} is absent; nothing to measure")
        return 0
    t0, c0 = time.perf_counter(), time.process_time()
    cache = cache or Path(tempfile.gettempdir()) / "vid2gait_bench_recognize_video"
    walks = sorted(glob.glob(str(BANDAI / "dataset-2_walk_*.bvh")))
    runs = sorted(glob.glob(str(BANDAI / "dataset-2_run_*.bvh")))
    style = np.array([os.path.basename(f).split("_")[2] for f in walks])
    probe_idx = np.concatenate([np.flatnonzero(style == c)[:TAKES_PER_STYLE] for c in np.unique(style)])
    jobs = {Path(walks[i]).stem: Path(walks[i]) for i in probe_idx}
    cmu = {t: p for t in CMU_TRIALS if (p := _cmu_file(t)) is not None}
    jobs.update({f"cmu_{t}": p for t, p in cmu.items()})
    print(f"## (e) from video: {len(jobs)} mocap takes rendered ({SIZE[0]}x{SIZE[1]}, first {N_FRAMES} "
          "frames), tracked, and classified against mocap galleries\n")
    angles = tracked(jobs, cache)
    t_track = time.process_time() - c0
    gallery_idx = np.setdiff1d(np.arange(len(walks)), probe_idx)
    gallery = [load_mocap(walks[i], fps=30.0) for i in gallery_idx]
    probes = {"mocap": [probe_take(Path(walks[i])) for i in probe_idx]}
    probes.update({c: [angles[c][Path(walks[i]).stem] for i in probe_idx] for c in CONDITIONS})
    _table(f"Style ({probe_idx.size} probe walks, {TAKES_PER_STYLE} per style; gallery: the other "
           f"{gallery_idx.size} dataset-2 walks; chance {1 / np.unique(style).size:.0%}):",
           accuracies(gallery, style[gallery_idx], probes, style[probe_idx]), probes)
    if cmu:
        gait = np.array(["walk"] * len(walks) + ["run"] * len(runs))
        bandai = gallery + [load_mocap(walks[i], fps=30.0) for i in probe_idx] + [
            load_mocap(f, fps=30.0) for f in runs]
        order = np.concatenate([gallery_idx, probe_idx, np.arange(len(walks), len(walks) + len(runs))])
        probes = {"mocap": [probe_take(p) for p in cmu.values()]}
        probes.update({c: [angles[c][f"cmu_{t}"] for t in cmu] for c in CONDITIONS})
        _table(f"Walk against run ({len(cmu)} CMU trials; gallery: the {len(walks)} walks and {len(runs)} "
               "runs of dataset-2, other people):",
               accuracies(bandai, gait[order], probes, np.array([CMU_TRIALS[t] for t in cmu])), probes)
    print(f"(from video: {time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU in this "
          f"process, tracking {t_track:.0f} s of it; the tracking workers' CPU is printed per take)\n")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, help="folder of tracked angles kept between runs")
    raise SystemExit(main(ap.parse_args().cache))
