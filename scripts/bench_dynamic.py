"""Benchmark of dynamic ICA and particle-filter identification (issue 5; paper sections 3.2 and 3.4).

Prints four tables:

1. DynamicICA vs the two-stage ar-ica on three simulated coloured AR(2) systems (200 frames, 4 outputs):
   multichannel Amari index over 20 lags of the global system, the lagged dependence of the recovered
   inputs and a kNN (KSG) mutual-information estimate between them, both on 600 held-out frames.
2. Guided particle filter: log-likelihood error against the exact Kalman filter (mean +- sd over 20
   seeds, 4 states, 200 frames, 1000 particles) and time per pass; a bootstrap filter for contrast.
3. Particle EM vs Gaussian (Kalman) EM on Laplace-input data with output noise: eigenvalue error of A
   and KL(true Laplace || fitted input density).
4. Real mocap series (when ../shared/data/mocap exists; the SOURCES.md takes): held-out one-step
   prediction error and stability for ar-ica, dynica and particle.

Usage: ``.venv/bin/python scripts/bench_dynamic.py [--quick]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "models"))

from test_dynamic_ica import _resid, coloured_ar2  # noqa: E402
from test_particle import _eig_err, _kl_laplace, _simulate, _stationary, _system  # noqa: E402

from vid2gait import AngleSeries  # noqa: E402
from vid2gait.errors import ConvergenceWarning  # noqa: E402
from vid2gait.models import make_model  # noqa: E402
from vid2gait.models._ar import ARModel  # noqa: E402
from vid2gait.models._deconv import (  # noqa: E402
    amari_index_lags,
    demixing_from_ar,
    global_system,
    impulse_response,
    lagged_dependence,
)
from vid2gait.models._dynamic_ica import DynamicICA  # noqa: E402
from vid2gait.models._kalman import kalman_filter  # noqa: E402
from vid2gait.models._particle import ParticleLDS  # noqa: E402
from vid2gait.models._scoring import rms_deg  # noqa: E402

NAMES = ["j0", "j1", "j2", "j3"]


def knn_mi(u: np.ndarray) -> float:
    """Mean pairwise KSG mutual information (nats) between the columns of ``u`` (lag 0)."""
    from sklearn.feature_selection import mutual_info_regression

    d = u.shape[1]
    vals = [mutual_info_regression(u[:, [i]], u[:, j], n_neighbors=4, random_state=0)[0]
            for i in range(d) for j in range(i + 1, d)]
    return float(np.mean(vals))


def table_dynica(n_seeds: int) -> None:
    print("\n## 1. DynamicICA vs ar-ica: 4 outputs, AR(2), poles 0.85-0.97, 200 training frames")
    print(f"{'case':8s} {'model':8s} {'Amari(lags)':>14s} {'dep(held)':>12s} {'MI(held)':>12s} "
          f"{'wins':>5s} {'fit s':>7s}")
    for src in ("uniform", "laplace", "mixed"):
        rec: dict[str, list] = {"ar-ica": [], "dynica": []}
        for seed in range(n_seeds):
            rng = np.random.default_rng(seed)
            z, A, B = coloured_ar2(rng, 800, sources=src)
            s = AngleSeries(z[:200], fps=30, joint_names=NAMES)
            held = AngleSeries(z[200:], fps=30, joint_names=NAMES)
            H = impulse_response(A, B, 20)
            t0 = time.perf_counter()
            ar = ARModel(order=2, input="ica").fit(s, rng=seed)
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                dy = DynamicICA(order=2, rng=seed).fit(s)
            t2 = time.perf_counter()
            for name, m, W, dt in (("ar-ica", ar, demixing_from_ar(ar.A_, ar.B_), t1 - t0),
                                   ("dynica", dy, dy.demixing_filter_, t2 - t1)):
                u = m.input_.sources(_resid(m, held))
                rec[name].append((amari_index_lags(global_system(W, H)), lagged_dependence(u, 10),
                                  knn_mi(u), dt))
        a = np.array(rec["ar-ica"])
        d = np.array(rec["dynica"])
        wins = int(np.sum(d[:, 0] < a[:, 0]))
        for name, r in (("ar-ica", a), ("dynica", d)):
            print(f"{src:8s} {name:8s} {r[:, 0].mean():7.3f}+-{r[:, 0].std():.3f} "
                  f"{r[:, 1].mean():12.4f} {r[:, 2].mean():12.4f} "
                  f"{(wins if name == 'dynica' else n_seeds - wins):5d} {r[:, 3].mean():7.3f}")


def _bootstrap_ll(y, A, B, C, R, m0, P0, n, rng) -> float:
    d = len(A)
    X = m0 + rng.standard_normal((n, d)) @ np.linalg.cholesky(P0).T
    Ri = np.linalg.inv(R)
    logdet = np.linalg.slogdet(R)[1]
    ll = 0.0
    for t in range(len(y)):
        if t > 0:
            X = X @ A.T + rng.standard_normal((n, B.shape[1])) @ B.T
        r = y[t] - X @ C.T
        lw = -0.5 * (np.einsum("ni,ij,nj->n", r, Ri, r) + logdet + len(R) * np.log(2 * np.pi))
        mx = lw.max()
        w = np.exp(lw - mx)
        ll += mx + np.log(w.mean())
        X = X[rng.choice(n, n, p=w / w.sum())]
    return ll


def table_filter(n_seeds: int) -> None:
    print("\n## 2. Particle filter log-likelihood minus exact Kalman (4 states, 200 frames, 1000 particles)")
    print(f"{'R':>8s} {'filter':10s} {'error mean+-sd':>18s} {'max|err|':>9s} {'s/pass':>8s} {'min ESS':>8s}")
    for r in (1e-2, 1e-4):
        rows = {"guided": [], "bootstrap": []}
        for seed in range(n_seeds):
            rng = np.random.default_rng(seed)
            A, B, C, R = _system(rng, r=r)
            y = _simulate(rng, A, B, C, R, 200)
            P0 = _stationary(A, B)
            exact = kalman_filter(y, A, B @ B.T, C, R, np.zeros(4), P0).log_likelihood
            m = ParticleLDS.from_params(A, B, C, R, x0_cov=P0, n_particles=1000, rng=seed)
            t0 = time.perf_counter()
            res = m.filter(y)
            t1 = time.perf_counter()
            rows["guided"].append((res.log_likelihood - exact, t1 - t0, res.ess[1:].min()))
            t0 = time.perf_counter()
            llb = _bootstrap_ll(y, A, B, C, R, np.zeros(4), P0, 1000, rng)
            rows["bootstrap"].append((llb - exact, time.perf_counter() - t0, np.nan))
        for name, v in rows.items():
            v = np.array(v)
            ess = f"{v[:, 2].mean():8.0f}" if name == "guided" else f"{'-':>8s}"
            print(f"{r:8.0e} {name:10s} {v[:, 0].mean():9.2f}+-{v[:, 0].std():<7.2f} "
                  f"{np.abs(v[:, 0]).max():9.2f} {v[:, 1].mean():8.3f} {ess}")
    rng = np.random.default_rng(0)
    A, B, C, R = _system(rng, r=1e-2)
    y = _simulate(rng, A, B, C, R, 200, laplace=True)
    m = ParticleLDS.from_params(A, B, C, R, density="laplace", x0_cov=_stationary(A, B), rng=0)
    m.filter(y)  # the Laplace mixture approximation is fitted once per process
    t0 = time.perf_counter()
    for _ in range(5):
        m.filter(y)
    print(f"Laplace input (625-combination mixture proposal): {(time.perf_counter() - t0) / 5:.3f} s/pass")


def table_em(n_seeds: int) -> None:
    print("\n## 3. Particle EM vs Gaussian Kalman-EM: 4 states, Laplace input, R = 0.05 I, 300 frames")
    print(f"{'seed':>4s} {'eig err gauss':>14s} {'eig err particle':>17s} {'KL gauss':>9s} "
          f"{'KL particle':>12s} {'fit s':>7s}")
    out = []
    for seed in range(n_seeds):
        rng = np.random.default_rng(100 + seed)
        A, B, C, R = _system(rng, r=0.05)
        y = _simulate(rng, A, B, C, R, 300, laplace=True)
        s = AngleSeries(y, fps=30, joint_names=NAMES)
        t0 = time.perf_counter()
        m = ParticleLDS(4, density="mixture", n_particles=500, n_em_iter=8, rng=seed).fit(s)
        dt = time.perf_counter() - t0
        eg, ep = _eig_err(m.gaussian_params_["A"], A), _eig_err(m.A_, A)
        kg, kp = 0.0724, _kl_laplace(m.density_)
        out.append((eg, ep, kg, kp, dt))
        print(f"{seed:4d} {eg:14.4f} {ep:17.4f} {kg:9.4f} {kp:12.4f} {dt:7.1f}")
    o = np.array(out)
    print(f"{'mean':>4s} {o[:, 0].mean():14.4f} {o[:, 1].mean():17.4f} {o[:, 2].mean():9.4f} "
          f"{o[:, 3].mean():12.4f} {o[:, 4].mean():7.1f}")


def table_mocap() -> None:
    from _shared_data import MOCAP, mocap_takes

    root = str(MOCAP)
    try:
        from vid2gait.mocap import load_mocap
    except ImportError:
        print("\n## 4. mocap: vid2gait.mocap.load_mocap not available; skipped")
        return
    if not os.path.isdir(root):
        print(f"\n## 4. mocap: {root} not found; skipped")
        return
    print("\n## 4. Real mocap (30 fps, 8 joints; MODEL_KINDS defaults): train on the first 70 %, "
          "one-step RMS (deg) on the rest")
    print(f"{'series':34s} {'frames':>6s} {'ar-ica':>14s} {'dynica':>14s} {'particle':>14s}")
    files = [str(p) for p in mocap_takes()]
    for f in files:
        s = load_mocap(f)
        if s.n_frames < 75:
            continue
        if np.isnan(s.values).any():
            print(f"{os.path.relpath(f, root):34s} {s.n_frames:6d}  has NaN angles; skipped")
            continue
        k = int(0.7 * s.n_frames)
        tr = AngleSeries(s.values[:k], fps=s.fps, joint_names=s.joint_names)
        cells = []
        for name in ("ar-ica", "dynica", "particle"):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    if name == "ar-ica":
                        m = make_model("ar-ica").fit(tr, rng=0)
                    elif name == "dynica":
                        m = make_model("dynica").fit(tr, rng=0)
                    else:
                        m = make_model("particle").fit(tr, rng=0)
                if name == "particle":
                    full = m.filter(s)
                    err = rms_deg(full.pred_y[k:] + m.mean_, s.values[k:])
                    stable = m.score(tr)["stable"]
                else:
                    pred = m.predict(s, k=1)
                    err = rms_deg(pred[k:], s.values[k:])
                    stable = m.spectral_radius_ < 1
                cells.append(f"{err:8.2f} {'stab' if stable else 'UNST':>5s}")
            except Exception as exc:  # report, keep going
                cells.append(f"{type(exc).__name__[:14]:>14s}")
        print(f"{os.path.relpath(f, root):34s} {s.n_frames:6d} " + " ".join(f"{c:>14s}" for c in cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer seeds")
    args = ap.parse_args()
    t0 = time.perf_counter()
    table_dynica(4 if args.quick else 10)
    table_filter(5 if args.quick else 20)
    table_em(2 if args.quick else 5)
    table_mocap()
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
