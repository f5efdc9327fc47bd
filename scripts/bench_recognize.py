"""Benchmark of gait recognition by model distance (issue 16). Prints markdown for docs/recognize.md.

Data (read from /work/shared, never copied; skipped when absent): the Bandai Namco dataset-2 walks and
runs (seven styles; non-commercial licence) and the CMU subjects with several trials.

(a) Style from the walk, leave-one-out and a half split (even takes train, odd takes test), per
    distance and for the baseline without dynamics; per style for the half split.
(b) One training take per style (the hard case): 50 random galleries, mean and spread, and the
    confusion matrices of the Martin distance and of the baseline.
(c) Walk against run (all takes); run styles; person identity across CMU trials.
(d) Cost: distance matrix of 100 models; one probe against 100 gallery models.
(e) From video: rendered takes tracked and classified against mocap galleries
    (``bench_recognize_video.py``; ``--no-video`` leaves it out).

Every distance is evaluated as a 1-nearest-neighbour classifier on one precomputed matrix (the same
decisions as ``GaitClassifier(k=1)``; the combined distance's scales are the medians over the training
pairs of each split). Run: ``.venv/bin/python scripts/bench_recognize.py [--quick]``.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
import warnings
from pathlib import Path

# single-threaded BLAS: the distance computations are many small products, which on a loaded machine
# lose far more to thread start-up than they gain (a probe against 100 models: 4.5 ms CPU single-
# threaded, 18 ms with the default threads, measured on this 2-core machine under load)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from vid2gait.mocap import load_mocap  # noqa: E402
from vid2gait.recognize import (  # noqa: E402
    COMBINED_WEIGHTS,
    GaitClassifier,
    fit_gait_model,
    gait_features,
    linear_view,
    prepare_series,
)
from vid2gait.recognize._matrix import (  # noqa: E402
    combine,
    component_matrices,
    distance_matrix,
    median_scales,
    prepare_models,
    prepared_matrices,
)

BANDAI = Path("/work/shared/data/mocap/bandai_namco/dataset-2")
CMU = Path("/work/shared/data/mocap/cmu")
DISTANCES = ("martin", "subspace", "binet-cauchy", "input", "mean")
#: Combinations reported: the default (dynamics, input densities, mean posture) and the two
#: model-only terms without the static mean posture.
COMBOS = {"combined": COMBINED_WEIGHTS, "martin+input": {"martin": 1.0, "input": 1.0}}
N_DRAWS = 50
#: The recognition AR order; one ICA start per fit keeps the 143 ICA fits near a minute.
AR_PARAMS = {"order": 3}
ICA_PARAMS = {"order": 3, "ica_restarts": 1}


def load_bandai(gait: str, limit: int | None) -> tuple[list, np.ndarray]:
    files = sorted(glob.glob(str(BANDAI / f"dataset-2_{gait}_*.bvh")))
    if limit:
        files = files[::max(1, len(files) // limit)]
    series = [prepare_series(load_mocap(f, fps=30.0), name=os.path.basename(f)) for f in files]
    labels = np.array([os.path.basename(f).split("_")[2] for f in files])
    return series, labels


def fit_all(series: list, kind: str, params: dict) -> list:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [linear_view(fit_gait_model(s, model=kind, params=params, rng=0)) for s in series]


def knn(d: np.ndarray, y: np.ndarray, train: np.ndarray, test: np.ndarray) -> np.ndarray:
    sub = d[np.ix_(test, train)]
    return y[train][np.argmin(sub, axis=1)]


def loo(d: np.ndarray, y: np.ndarray) -> float:
    d = d.copy()
    np.fill_diagonal(d, np.inf)
    return float(np.mean(y[np.argmin(d, axis=1)] == y))


def matrices(comps: dict, train: np.ndarray) -> dict:
    """Each single distance, and each combination scaled by its medians over the training pairs."""
    out = dict(comps)
    for name, w in COMBOS.items():
        sc = median_scales({k: comps[k][np.ix_(train, train)] for k in w})
        out[name] = combine({k: comps[k] for k in w}, w, sc)
    return out


def baseline_predict(feats: np.ndarray, y: np.ndarray, train: np.ndarray, test: np.ndarray,
                     kind: str) -> np.ndarray:
    from sklearn.linear_model import LogisticRegression
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    est = KNeighborsClassifier(1) if kind == "knn" else LogisticRegression(max_iter=2000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = make_pipeline(StandardScaler(), est).fit(feats[train], y[train])
    return model.predict(feats[test])


def baselines(series: list) -> dict:
    """The baselines' features, on the joints every series observes (one take misses an elbow)."""
    common = [j for j in series[0].joint_names if all(j in s.joint_names for s in series)]
    stats = np.array([gait_features(s, joints=common, features="stats") for s in series])
    full = np.array([gait_features(s, joints=common) for s in series])
    return {"static stats, 1-NN": ("knn", stats), "stats+spectra, 1-NN": ("knn", full),
            "stats+spectra, logistic": ("logistic", full)}


def all_predictions(mats: dict, base: dict, y: np.ndarray, train: np.ndarray, test: np.ndarray) -> dict:
    preds = {n: knn(m, y, train, test) for n, m in mats.items()}
    for n, (kind, f) in base.items():
        preds[n] = baseline_predict(f, y, train, test, kind)
    return preds


def confusion(y_true: np.ndarray, y_pred: np.ndarray, classes: np.ndarray) -> str:
    rows = ["| true \\ predicted | " + " | ".join(classes) + " |", "|---" * (len(classes) + 1) + "|"]
    for c in classes:
        counts = [int(np.sum((y_true == c) & (y_pred == p))) for p in classes]
        rows.append(f"| {c} | " + " | ".join(str(v) for v in counts) + " |")
    return "\n".join(rows)


def part_a_b(views: list, series: list, y: np.ndarray, rng: np.random.Generator) -> None:
    comps = component_matrices(views, names=list(DISTANCES))
    base = baselines(series)
    classes = np.unique(y)
    n = len(y)
    print(f"## (a) style from the walk: {n} Bandai Namco dataset-2 walks, {classes.size} styles "
          f"(chance {1 / classes.size:.0%})\n")
    everyone = np.ones(n, bool)
    mats = matrices(comps, everyone)
    half_train = np.zeros(n, bool)
    for c in classes:
        idx = np.flatnonzero(y == c)
        half_train[idx[::2]] = True
    half_mats = matrices(comps, half_train)
    preds = all_predictions(half_mats, base, y, np.flatnonzero(half_train), np.flatnonzero(~half_train))
    yt = y[~half_train]
    print("| method | leave-one-out | half split | " + " | ".join(classes) + " |")
    print("|---" * (3 + classes.size) + "|")
    for name, p in preds.items():
        if name in mats:
            lo = loo(mats[name], y)
        else:
            kind, f = base[name]
            lo = float(np.mean([baseline_predict(f, y, np.flatnonzero(np.arange(n) != i), np.array([i]),
                                                 kind)[0] == y[i] for i in range(n)]))
        per = [np.mean(p[yt == c] == c) for c in classes]
        print(f"| {name} | {lo:.1%} | {np.mean(p == yt):.1%} | " + " | ".join(f"{v:.0%}" for v in per) + " |")
    print(f"\n## (b) one training take per style ({N_DRAWS} random galleries of {classes.size} walks; "
          "every other walk a probe)\n")
    acc: dict[str, list[float]] = {}
    pooled: dict[str, tuple[list, list]] = {"martin": ([], []), "static stats, 1-NN": ([], [])}
    for _ in range(N_DRAWS):
        train = np.zeros(n, bool)
        for c in classes:
            train[rng.choice(np.flatnonzero(y == c))] = True
        preds = all_predictions(matrices(comps, train), base, y, np.flatnonzero(train),
                                np.flatnonzero(~train))
        for name, p in preds.items():
            acc.setdefault(name, []).append(float(np.mean(p == y[~train])))
            if name in pooled:
                pooled[name][0].extend(y[~train])
                pooled[name][1].extend(p)
    print("| method | mean accuracy | sd | worst gallery |\n|---|---|---|---|")
    for name, a in acc.items():
        print(f"| {name} | {np.mean(a):.1%} | {np.std(a):.1%} | {np.min(a):.1%} |")
    for name, (t, p) in pooled.items():
        print(f"\nConfusion, {name}, pooled over the {N_DRAWS} galleries:\n")
        print(confusion(np.array(t), np.array(p), classes))
    print()


def part_c(walks: list, runs: list, y_runs: np.ndarray) -> None:
    print("## (c) walk against run, run styles, CMU identity (dynamics: ar-gauss order 3)\n")
    views = walks + runs
    y = np.array(["walk"] * len(walks) + ["run"] * len(runs))
    comps = component_matrices(views, names=["martin", "mean"])
    print(f"Walk against run, leave-one-out over {len(views)} takes: martin {loo(comps['martin'], y):.1%}, "
          f"mean posture {loo(comps['mean'], y):.1%}.\n")
    rc = component_matrices(runs, names=["martin", "mean"])
    print(f"Run styles, leave-one-out over {len(runs)} runs: martin {loo(rc['martin'], y_runs):.1%}, "
          f"mean posture {loo(rc['mean'], y_runs):.1%}.\n")
    files = sorted(glob.glob(str(CMU / "subject*" / "*.amc")))
    subj = np.array([Path(f).parent.name for f in files])
    keep = np.isin(subj, [s for s in np.unique(subj) if np.sum(subj == s) >= 2])
    files, subj = [f for f, k in zip(files, keep, strict=True) if k], subj[keep]
    if len(files) >= 4:
        series = [prepare_series(load_mocap(f, fps=30.0), name=f) for f in files]
        cv = fit_all(series, "ar-gauss", AR_PARAMS)
        cc = component_matrices(cv, names=["martin", "mean"])
        print(f"CMU identity, leave-one-out over {len(files)} trials of {np.unique(subj).size} subjects "
              f"(walks and runs mixed; chance {1 / np.unique(subj).size:.0%}): martin "
              f"{loo(cc['martin'], subj):.1%}, mean posture {loo(cc['mean'], subj):.1%}.\n")


def _timed(fn, repeat: int = 1) -> tuple[float, float]:
    """Mean wall-clock and CPU seconds of ``fn()``."""
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - w0) / repeat, (time.process_time() - c0) / repeat


def part_d(views: list, walks: list, fit_s: dict) -> None:
    print("## (d) cost (this machine: 2 cores shared with other jobs; wall-clock and CPU time)\n")
    n = min(100, len(views) - 1)
    gallery, probe = views[:n], views[n]
    for kind, sec in fit_s.items():
        print(f"- fitting one {kind} model (AR(3), 8 joints, ~240 frames): {sec * 1e3:.0f} ms")
    for dist in ("martin", "subspace", "combined"):
        names = list(COMBINED_WEIGHTS) if dist == "combined" else [dist]
        mat = _timed(lambda d=dist: distance_matrix(gallery, metric=d))
        prepared = prepare_models(gallery, names=names)
        scales = median_scales(prepared_matrices(prepared)) if dist == "combined" else {}

        def one(names=names, prepared=prepared, scales=scales, dist=dist):
            comps = prepared_matrices(prepare_models([probe], names=names), prepared)
            return combine(comps, COMBINED_WEIGHTS, scales) if dist == "combined" else comps[dist]

        row = _timed(one, repeat=10)
        print(f"- {dist}: distance matrix of {n} fitted models {mat[0] * 1e3:.0f} ms wall, "
              f"{mat[1] * 1e3:.0f} ms CPU; one fitted probe against the {n} (gallery prepared once): "
              f"{row[0] * 1e3:.1f} ms wall, {row[1] * 1e3:.1f} ms CPU")
    clf = GaitClassifier().fit(walks[:n], np.arange(n) % 7)
    full = _timed(lambda: clf.predict(walks[n:n + 1]), repeat=5)
    print(f"- GaitClassifier() (martin): one probe series, preparation and fit included, against {n}: "
          f"{full[0] * 1e3:.0f} ms wall, {full[1] * 1e3:.0f} ms CPU")
    print()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a third of the takes")
    ap.add_argument("--no-video", action="store_true", help="leave out (e), from tracked video")
    args = ap.parse_args()
    if not BANDAI.is_dir():
        print(f"{BANDAI} is absent; nothing to measure")
        return 0
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    limit = 50 if args.quick else None
    walks, y_walk = load_bandai("walk", limit)
    runs, y_run = load_bandai("run", limit)
    fit_s = {}
    t1 = time.perf_counter()
    ica = fit_all(walks, "ar-ica", ICA_PARAMS)
    fit_s["ar-ica (one ICA start)"] = (time.perf_counter() - t1) / len(walks)
    part_a_b(ica, walks, y_walk, rng)
    t1 = time.perf_counter()
    gauss_walks = fit_all(walks, "ar-gauss", AR_PARAMS)
    fit_s["ar-gauss"] = (time.perf_counter() - t1) / len(walks)
    part_c(gauss_walks, fit_all(runs, "ar-gauss", AR_PARAMS), y_run)
    part_d(ica, walks, fit_s)
    if not args.no_video:
        from bench_recognize_video import main as part_e  # this script's folder is on the path

        part_e()
    print(f"(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
