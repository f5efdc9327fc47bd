"""Benchmarks of the gait models (issue 4).

(a) SubspaceLDS against nfoursid on 6-state, 4-output systems with 2000 samples: eigenvalue error and
    fit time on the same data, same machine. nfoursid runs in this interpreter if it imports, else in
    the interpreter given by --nfoursid-python / $NFOURSID_PYTHON (scripts/nfoursid_runner.py, data
    passed as .npz; e.g. ``python3 -m venv /tmp/nfenv && /tmp/nfenv/bin/pip install nfoursid``);
    without either, ours only.
(b) Our ICA (FastICA restarts + picard, then maximum-likelihood refinement with per-source
    generalized-Gaussian shapes), the same without the refinement, one plain FastICA run and one picard
    run: Amari index and failures over 50 seeds at 100 and 300 samples.
(c) Every real series in ../shared/data/mocap (the SOURCES.md takes; skipped when absent), per model:
    stability, held-out prediction error (k = 1, 5, 15), stride frequency error, velocity kurtosis real vs
    synthesized and fidelity AUC, as markdown tables, then Gaussian vs non-Gaussian input side by side.
(d) Dynamic ICA vs two-stage ar-ica, the particle filter vs the exact Kalman filter, particle EM vs
    Gaussian EM, and both on real mocap: the tables of scripts/bench_dynamic.py (issue 5).

Run: ``.venv/bin/python scripts/bench_models.py [--part a b c d] [--quick] [--seeds 50] [--systems 50]
[--nfoursid-python /tmp/nfenv/bin/python]``. Prints markdown.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.linalg import block_diag
from scipy.optimize import linear_sum_assignment
from threadpoolctl import threadpool_limits

from _shared_data import MOCAP, mocap_takes  # noqa: E402  (scripts/ is on the path)
from vid2gait import AngleSeries
from vid2gait.errors import SequenceTooShortError, Vid2GaitError
from vid2gait.evaluate import (
    amari_index,
    fidelity_auc,
    higher_order_stats,
    prediction_error,
    stride_frequency,
)
from vid2gait.models import MODEL_KINDS, ARModel, SubspaceLDS, fit_ica, longest_finite_run
from vid2gait.models._ica import _fastica_run, _picard_run

LAM6 = np.array([0.95 * np.exp(0.3j), 0.95 * np.exp(-0.3j), 0.8 * np.exp(1.1j), 0.8 * np.exp(-1.1j),
                 0.6, -0.5])


def _system6(seed: int, n: int = 2000) -> np.ndarray:
    """x(t+1) = A x + w, y = C x + v: A block-diagonal with the eigenvalues LAM6, C random 4 x 6."""
    rng = np.random.default_rng(seed)
    rot = [np.array([[z.real, -z.imag], [z.imag, z.real]]) for z in LAM6[:4:2]]
    a = block_diag(*rot, [[0.6]], [[-0.5]])
    c = rng.normal(size=(4, 6))
    x = np.zeros(6)
    y = np.empty((n + 300, 4))
    w = rng.normal(size=(n + 300, 6))
    v = rng.normal(size=(n + 300, 4))
    for t in range(n + 300):
        y[t] = c @ x + v[t]
        x = a @ x + w[t]
    return y[300:]


def _eig_error(est: np.ndarray) -> tuple[float, float]:
    d = np.abs(np.asarray(est)[:, None] - LAM6[None, :])
    r, c = linear_sum_assignment(d)
    return float(d[r, c].mean()), float(d[r, c].max())


def _system6_innovation(seed: int, n: int = 2000) -> np.ndarray:
    """Innovation form x(t+1) = A x + K e, y = C x + e with K = 0.3 N(0, 1) (A - K C stable)."""
    rng = np.random.default_rng(seed)
    rot = [np.array([[z.real, -z.imag], [z.imag, z.real]]) for z in LAM6[:4:2]]
    a = block_diag(*rot, [[0.6]], [[-0.5]])
    while True:
        c = rng.normal(size=(4, 6))
        k = 0.3 * rng.normal(size=(6, 4))
        if np.max(np.abs(np.linalg.eigvals(a - k @ c))) < 0.95:
            break
    x = np.zeros(6)
    y = np.empty((n + 300, 4))
    e = rng.normal(size=(n + 300, 4))
    for t in range(n + 300):
        y[t] = c @ x + e[t]
        x = a @ x + k @ e[t]
    return y[300:]


def _nfoursid(ys: np.ndarray, block_rows: tuple[int, ...], n_time: int, reps: int,
              python: str | None, threads: int) -> tuple[dict | None, str]:
    """nfoursid's eigenvalues and times on ``ys``: in this interpreter if it imports nfoursid, else in
    ``python`` (an interpreter that has it) through .npz files. Returns (result or None, how/why)."""
    inp = {"y": ys, "block_rows": np.array(block_rows), "order": 6, "n_time": n_time, "reps": reps}
    sys.path.insert(0, str(Path(__file__).parent))
    import nfoursid_runner

    try:
        import nfoursid  # noqa: F401
    except ImportError:
        pass
    else:
        return nfoursid_runner.run(inp), "nfoursid in this interpreter"
    if not python:
        return None, ("nfoursid is not importable here and no interpreter with it was given "
                      "(--nfoursid-python or $NFOURSID_PYTHON)")
    env = dict(os.environ, **{k: str(threads) for k in (
        "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")})
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, **inp)
        proc = subprocess.run([python, nfoursid_runner.__file__, str(src), str(dst)], env=env,
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            return None, f"nfoursid run in {python} failed: {proc.stderr.strip().splitlines()[-1:]}"
        with np.load(dst) as f:
            return dict(f), f"nfoursid {f['version']} run by {python} (same machine, same data)"


def part_a(n_seeds: int = 200, *, nfoursid_python: str | None = None, threads: int = 1,
           n_time: int = 10, reps: int = 5) -> None:
    block_rows = (4, 6, 10)  # nfoursid: 4 is its best on these systems, 10 a common choice
    print(f"## (a) SubspaceLDS vs nfoursid: 6 states, 4 outputs, 2000 samples, {n_seeds} systems each\n")
    print("Eigenvalues 0.95 e^(+-0.3i), 0.8 e^(+-1.1i), 0.6, -0.5, C random 4 x 6; error = distance "
          "between matched eigenvalues (optimal assignment), mean over the 6 and worst of the 6, each "
          "averaged over the systems (median of the mean in brackets); order 6 given to both; fit "
          f"time = median over the first {n_time} systems of the best of {reps} fits (whole "
          "`SubspaceLDS.fit`, which also computes the Kalman gain and innovations; nfoursid from the "
          "DataFrame to `system_identification`).\n")
    systems = {"process + sensor noise": np.stack([_system6(s) for s in range(n_seeds)]),
               "innovation form": np.stack([_system6_innovation(s) for s in range(n_seeds)])}
    rows: dict[str, list[tuple[str, str, np.ndarray, float, str]]] = {}
    for sname, ys in systems.items():
        rows[sname] = []
        for horizon in (None, 3, 4, 6, 8):  # None: the default (5 at 2000 samples)
            errs, times, autos = [], [], []
            for k, y in enumerate(ys):
                s = AngleSeries(y, fps=30, joint_names=["a", "b", "c", "d"])
                t = []
                for _ in range(reps if k < n_time else 1):
                    t0 = time.perf_counter()
                    m = SubspaceLDS(order=6, horizon=horizon).fit(s)
                    t.append(time.perf_counter() - t0)
                if k < n_time:
                    times.append(min(t))
                errs.append(_eig_error(np.linalg.eigvals(m.A_)))
                if horizon is None:
                    autos.append(SubspaceLDS().fit(s).order_)
            cnt = np.bincount(autos, minlength=7)
            orders = ", ".join(f"{o}: {c}" for o, c in enumerate(cnt) if c) or "—"
            label = f"{m.horizon_}" + (" (default)" if horizon is None else "")
            rows[sname].append(("SubspaceLDS", label, np.array(errs), float(np.median(times)), orders))
    nf_status = {}
    for sname, ys in systems.items():
        res, how = _nfoursid(ys, block_rows, n_time, reps, nfoursid_python, threads)
        nf_status[sname] = how
        if res is None:
            continue
        for b, br in enumerate(block_rows):
            errs = [_eig_error(e) for e in res["eigenvalues"][b]]
            rows[sname].append(("nfoursid", str(br), np.array(errs),
                                float(np.nanmedian(res["seconds"][b])), "—"))
    print("| system | method | block rows | mean eigenvalue error (median) | worst of 6 | fit time (ms) | "
          "order chosen when not given (order: systems) |")
    print("|---|---|---|---|---|---|---|")
    for sname, rs in rows.items():
        for meth, label, e, t, orders in rs:
            print(f"| {sname} | {meth} | {label} | {e[:, 0].mean():.4f} ({np.median(e[:, 0]):.4f}) | "
                  f"{e[:, 1].mean():.3f} | {1000 * t:.1f} | {orders} |")
    print()
    for sname, rs in rows.items():
        ours = rs[0]
        nf = [r for r in rs if r[0] == "nfoursid"]
        if not nf:
            print(f"- {sname}: {nf_status[sname]}; issue 4 quotes nfoursid at eigenvalue error 0.020 in "
                  f"0.27 s on another machine (ours {1000 * ours[3]:.1f} ms here).")
            continue
        best = min(nf, key=lambda r: r[2][:, 0].mean())
        fastest = min(r[3] for r in nf)
        print(f"- {sname}: ours (horizon {ours[1]}) {ours[2][:, 0].mean():.4f} mean / "
              f"{ours[2][:, 1].mean():.3f} worst vs nfoursid's best ({best[1]} block rows) "
              f"{best[2][:, 0].mean():.4f} / {best[2][:, 1].mean():.3f}; ours lower on "
              f"{int((ours[2][:, 0] <= best[2][:, 0]).sum())} of {len(ours[2])} systems; "
              f"{best[3] / ours[3]:.0f}x faster than that nfoursid fit and {fastest / ours[3]:.0f}x "
              f"faster than its fastest. {nf_status[sname]}.")
    print()


def _mixture(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    src = np.column_stack([rng.laplace(size=n), rng.laplace(size=n), rng.uniform(-1, 1, n),
                           rng.uniform(-1, 1, n)])
    a = rng.normal(size=(4, 4))
    return src @ a.T, a


def part_b(n_seeds: int = 50) -> None:
    print(f"## (b) ICA at gait lengths: 4 sources (2 Laplace, 2 uniform), random mixing, {n_seeds} seeds\n")
    print("| samples | method | mean Amari | median | max | not converged | Amari > 0.2 | time (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for n in (100, 300):
        res: dict[str, list[tuple[float, bool, float]]] = {
            "ours (+ ML refinement)": [], "ours, refine=False": [], "FastICA (1 run)": [],
            "picard (1 run)": []}
        for seed in range(n_seeds):
            x, a = _mixture(seed, n)
            x0 = x - x.mean(axis=0)
            for name, refine in (("ours (+ ML refinement)", True), ("ours, refine=False", False)):
                t0 = time.perf_counter()
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    r = fit_ica(x, refine=refine, rng=seed)
                res[name].append((amari_index(r.unmixing, a), r.converged and not caught,
                                  time.perf_counter() - t0))
            t0 = time.perf_counter()
            w, ok = _fastica_run(x0, seed, 200, 1e-4)  # scikit-learn defaults
            res["FastICA (1 run)"].append((amari_index(w, a), ok, time.perf_counter() - t0))
            t0 = time.perf_counter()
            w, ok = _picard_run(x0, seed, 500)
            res["picard (1 run)"].append((amari_index(w, a), ok, time.perf_counter() - t0))
        for name, vals in res.items():
            am = np.array([v[0] for v in vals])
            nc = sum(not v[1] for v in vals)
            print(f"| {n} | {name} | {am.mean():.3f} | {np.median(am):.3f} | {am.max():.3f} | {nc} | "
                  f"{int((am > 0.2).sum())} | {1000 * np.median([v[2] for v in vals]):.1f} |")
    print()


def _real_series() -> list[tuple[str, AngleSeries]]:
    from vid2gait.mocap import load_mocap

    files = [str(p) for p in mocap_takes()]
    out = []
    for f in files:
        s = longest_finite_run(load_mocap(f))
        out.append((str(Path(f).relative_to(MOCAP)), s))
    return out


MODELS = {
    "AR(1) gauss": lambda: ARModel(order=1),  # the paper's eq. 14-15, stability fix at 0.995
    "AR(1) ica": lambda: ARModel(order=1, input="ica"),
    "AR(bic) gauss": lambda: ARModel(order="auto"),  # plain LS, order by BIC
    "AR(bic) ica": lambda: ARModel(order="auto", input="ica"),
    "AR(gait) gauss": lambda: MODEL_KINDS["ar-gauss"](),  # held-out order, ridge, radius 0.999
    "AR(gait) ica": lambda: MODEL_KINDS["ar-ica"](),
    "LDS gauss": lambda: SubspaceLDS(),
    "LDS ica": lambda: SubspaceLDS(input="ica"),
    "LDS(pca) gauss": lambda: SubspaceLDS(n_components=0.99),  # 99 % of the variance
    "LDS(pca) ica": lambda: SubspaceLDS(n_components=0.99, input="ica"),
}


def _fmt(x: float, nd: int = 2) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def _heldout_kl(model, s: AngleSeries) -> float:
    """Fit on the first 75 %; mean KL of the tail's one-step residual sources against the densities."""
    from vid2gait.models._scoring import mean_source_kl

    cut = int(round(0.75 * s.n_frames))
    model.fit(s.crop(0, cut), rng=0)
    pred = model.predict(s, k=1)
    resid = (s.values - pred)[cut:] @ model.components_
    resid = resid[np.isfinite(resid).all(axis=1)]
    if resid.shape[0] < 8:
        return float("nan")
    return mean_source_kl(model.input_.sources(resid), model.densities_)


def part_c(n_rep: int = 20, n_auc: int = 5) -> None:
    if not MOCAP.is_dir():
        print(f"## (c) real mocap: {MOCAP} is absent; skipped\n")
        return
    try:
        series = _real_series()
    except ImportError:
        print("## (c) real mocap: vid2gait.mocap is not available; skipped\n")
        return
    print(f"## (c) real mocap at 30 Hz ({len(series)} series; longest NaN-free run of each)\n")
    print("Fit on the whole series for stability and synthesis (simulate as many frames as the series: "
          f"{n_rep} seeds for the stride frequency and velocity kurtosis, the first {n_auc} for the "
          "fidelity AUC, which needs 3 s of real data); held-out error: fit on the first 75 %, predict "
          "the last 25 % k frames ahead; held-out KL: mean over inputs of the histogram KL between the "
          "tail's one-step residuals (unmixed by the head's B) and the head's input densities.\n")
    print("| series | frames | model | order | raw radius | radius | pred k=1 / 5 / 15 (deg) | "
          "held-out KL | stride Hz real / synth | vel. kurtosis err | AUC |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    agg: dict[str, dict[str, list[float]]] = {k: {"auc": [], "kurt": [], "stride": [], "p1": [], "p15": [],
                                                  "stable": [], "fit": [], "kl": []} for k in MODELS}
    for name, s in series:
        for mname, make in MODELS.items():
            m = make()
            try:
                m.fit(s, rng=0)
            except (Vid2GaitError, ValueError) as exc:
                print(f"| {name} | {s.n_frames} | {mname} | cannot fit: {str(exc)[:60]} ||||||||")
                agg[mname]["fit"].append(0.0)
                continue
            agg[mname]["fit"].append(1.0)
            agg[mname]["stable"].append(float(m.spectral_radius_ < 1))
            try:
                pe = prediction_error(make(), s, k=(1, 5, 15), holdout=0.25, rng=0)
                kl = _heldout_kl(make(), s)
            except (Vid2GaitError, ValueError):
                pe = {1: np.nan, 5: np.nan, 15: np.nan}
                kl = float("nan")
            sims = [m.simulate(s.n_frames, rng=r) for r in range(n_rep)]
            f_real = stride_frequency(s).frequency_hz
            f_syn = np.array([stride_frequency(x).frequency_hz for x in sims])
            k_real = higher_order_stats(s)["velocity_kurtosis"]
            k_syn = np.mean([higher_order_stats(x)["velocity_kurtosis"] for x in sims], axis=0)
            kurt = float(np.mean(np.abs(k_syn - k_real)))
            stride = float(np.mean(np.abs(f_syn - f_real)))
            try:
                auc = fidelity_auc(s, sims[:n_auc], rng=0)
            except SequenceTooShortError:
                auc = float("nan")
            for key, val in (("auc", auc), ("kurt", kurt), ("stride", stride), ("p1", pe[1]),
                             ("p15", pe[15]), ("kl", kl)):
                agg[mname][key].append(val)
            print(f"| {name} | {s.n_frames} | {mname} | {m.order_} | {m.raw_spectral_radius_:.3f} | "
                  f"{m.spectral_radius_:.3f} | {_fmt(pe[1])} / {_fmt(pe[5])} / {_fmt(pe[15])} | "
                  f"{_fmt(kl, 3)} | "
                  f"{f_real:.2f} / {np.median(f_syn):.2f} | {kurt:.2f} | {_fmt(auc)} |")
    print("\n### Summary over the series (mean; '—' where no series qualified)\n")
    print("| model | fitted | stable | pred k=1 (deg) | pred k=15 (deg) | held-out KL | stride error (Hz) | "
          "vel. kurtosis err | fidelity AUC |")
    print("|---|---|---|---|---|---|---|---|---|")
    for mname, d in agg.items():
        mean = lambda v: float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")  # noqa: E731
        fitted = f"{int(sum(d['fit']))}/{len(d['fit'])}"
        stable = f"{int(sum(d['stable']))}/{len(d['stable'])}"
        print(f"| {mname} | {fitted} | {stable} | "
              f"{_fmt(mean(d['p1']))} | {_fmt(mean(d['p15']))} | {_fmt(mean(d['kl']), 3)} | "
              f"{_fmt(mean(d['stride']), 3)} | "
              f"{_fmt(mean(d['kurt']))} | {_fmt(mean(d['auc']))} |")
    print("\n### Gaussian vs non-Gaussian input, paired over the series both fitted\n")
    for g, i in (("AR(1) gauss", "AR(1) ica"), ("AR(bic) gauss", "AR(bic) ica"),
                 ("AR(gait) gauss", "AR(gait) ica"), ("LDS gauss", "LDS ica"),
                 ("LDS(pca) gauss", "LDS(pca) ica")):
        for key, label in (("auc", "fidelity AUC"), ("kurt", "velocity kurtosis error"),
                           ("kl", "held-out KL of the input"), ("stride", "stride frequency error")):
            a, b = np.array(agg[g][key], dtype=float), np.array(agg[i][key], dtype=float)
            ok = np.isfinite(a) & np.isfinite(b)
            if ok.sum() == 0:
                continue
            better = int((b[ok] < a[ok]).sum())
            print(f"- {i} vs {g}, {label}: {b[ok].mean():.3f} vs {a[ok].mean():.3f} (lower is closer to "
                  f"the real gait); ICA lower on {better} of {int(ok.sum())} series")
    print()


def part_d(quick: bool = False) -> None:
    """(d) Dynamic ICA and particle-filter identification (issue 5): the tables of bench_dynamic.py."""
    import importlib.util

    path = Path(__file__).with_name("bench_dynamic.py")
    spec = importlib.util.spec_from_file_location("bench_dynamic", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    print("## (d) dynamic ICA and particle-filter identification (scripts/bench_dynamic.py)\n")
    with warnings.catch_warnings():
        warnings.simplefilter("default")  # DynamicICA reports its iteration limit on real gaits
        mod.table_dynica(4 if quick else 10)
        mod.table_filter(5 if quick else 20)
        mod.table_em(2 if quick else 5)
        mod.table_mocap()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", nargs="+", choices=("a", "b", "c", "d"), default=["a", "b", "c", "d"])
    ap.add_argument("--quick", action="store_true", help="fewer seeds in part d")
    ap.add_argument("--seeds", type=int, default=50, help="ICA seeds for part b (default 50)")
    ap.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1: small matrices)")
    ap.add_argument("--systems", type=int, default=200, help="systems per kind in part a (default 200)")
    ap.add_argument("--nfoursid-python", default=os.environ.get("NFOURSID_PYTHON"),
                    help="a Python that has nfoursid, for part a when this one lacks it "
                         "(default $NFOURSID_PYTHON)")
    args = ap.parse_args()
    warnings.simplefilter("error")  # as the tests: any stray warning is a bug
    with threadpool_limits(args.threads):
        if "a" in args.part:
            part_a(args.systems, nfoursid_python=args.nfoursid_python, threads=args.threads)
        if "b" in args.part:
            part_b(args.seeds)
        if "c" in args.part:
            part_c()
        if "d" in args.part:
            part_d(args.quick)


if __name__ == "__main__":
    main()
