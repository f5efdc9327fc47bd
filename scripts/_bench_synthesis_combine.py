"""``bench_synthesis.py --combine``: the summary of part (b) over the rows that several runs saved
(``--save``, JSON lines), so models and seeds measured in separate runs make one table and one
Wilcoxon test per family. A later record of the same (model, series, seed) replaces an earlier one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def load_rows(paths: list[Path]) -> dict[tuple[str, str, int], dict[str, Any]]:
    rows: dict[tuple[str, str, int], dict[str, Any]] = {}
    for path in paths:
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                rows[(r["model"], r["series"], int(r["seed"]))] = r
    return rows


def _med(values: list[float]) -> float:
    a = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    return float(np.median(a)) if a.size else float("nan")


def summary(rows: dict[tuple[str, str, int], dict[str, Any]]) -> None:
    """Per model: rows measured and refused, median difference per seed and its spread, medians of the
    AUC, floor and distances, rows whose interval lies above 0, rows with a synthesis out of range."""
    models = list(dict.fromkeys(k[0] for k in rows))
    seeds = sorted({k[2] for k in rows})
    series = {k[1] for k in rows}
    print(f"Rows from {len(series)} series, seeds {seeds}; medians over the series (per seed) and over "
          "all rows (the other columns).\n")
    print("| model | rows | refused | median difference per seed (" + " / ".join(map(str, seeds)) + ") | "
          "spread over seeds | mean | AUC | floor | stride err | amplitude | phase-lag err (deg) | "
          "vel. kurtosis err | spectrum | interval above 0 | rows leaving the range |")
    print("|---|" + "---|" * 14)
    for m in models:
        mine = [r for k, r in rows.items() if k[0] == m]
        ok = [r for r in mine if "refused" not in r]
        per_seed = [_med([r["difference"] for r in ok if r["seed"] == s]) for s in seeds]
        fin = [v for v in per_seed if np.isfinite(v)]
        spread = max(fin) - min(fin) if fin else float("nan")
        d = [r.get("distances") or {} for r in ok]

        def dist(key: str, d: list[dict[str, Any]] = d) -> float:
            return _med([x.get(key) for x in d])

        print(f"| {m} | {len(ok)} | {len(mine) - len(ok)} | "
              + " / ".join(f"{v:+.3f}" for v in per_seed)
              + f" | {spread:.3f} | {np.mean([r['difference'] for r in ok]):+.3f} | "
              f"{_med([r['auc'] for r in ok]):.2f} | {_med([r['floor'] for r in ok]):.2f} | "
              f"{100 * dist('stride_rel_error'):.1f} % | {dist('amplitude_log_error'):.2f} | "
              f"{dist('phase_error_deg'):.1f} | {dist('velocity_kurtosis_error'):.2f} | "
              f"{dist('spectrum_distance'):.2f} | {sum(r['interval'][0] > 0 for r in ok)} | "
              f"{sum(r['out_of_range'] > 0 for r in ok)} |")
    refused = [(k, r["refused"]) for k, r in rows.items() if "refused" in r]
    for (m, sname, seed), why in refused:
        print(f"\n- cannot model: {m} on {sname} (seed {seed}): {why[:300]}")
    print()


def wilcoxon_table(rows: dict[tuple[str, str, int], dict[str, Any]], pairs: str) -> None:
    """The paired test per family over the series of the median-over-seeds difference, and per seed."""
    from scipy.stats import wilcoxon

    seeds = sorted({k[2] for k in rows})
    print("| Gaussian | non-Gaussian | seeds | series | median (non-Gauss - Gauss) | lower / higher | "
          "p (two-sided) | p (non-Gaussian lower, one-sided) |")
    print("|---|---|---|---|---|---|---|---|")
    for pair in filter(None, pairs.split(",")):
        gauss, other = pair.split(":")
        for label, use in [("all (median)", seeds)] + [(str(s), [s]) for s in seeds]:
            per: dict[str, dict[str, list[float]]] = {}
            for (m, sname, seed), r in rows.items():
                if m in (gauss, other) and seed in use and "refused" not in r:
                    per.setdefault(sname, {}).setdefault(m, []).append(r["difference"])
            paired = np.array([np.median(v[other]) - np.median(v[gauss]) for v in per.values()
                               if gauss in v and other in v])
            if paired.size < 6 or not np.any(paired):
                print(f"| {gauss} | {other} | {label} | {paired.size} | — | — | — | — |")
                continue
            print(f"| {gauss} | {other} | {label} | {paired.size} | {np.median(paired):+.3f} | "
                  f"{(paired < 0).sum()} / {(paired > 0).sum()} | {_p(wilcoxon(paired).pvalue)} | "
                  f"{_p(wilcoxon(paired, alternative='less').pvalue)} |")
    print()


def group_of(series: str) -> str:
    """The data group of a series name: CMU, Bandai Namco dataset-1, dataset-2 walks, dataset-2 runs."""
    if series.startswith("cmu/"):
        return "CMU"
    if "dataset-1_" in series:
        return "dataset-1"
    return "dataset-2 runs" if "_run_" in series else "dataset-2 walks"


def group_table(rows: dict[tuple[str, str, int], dict[str, Any]]) -> None:
    """Per group and model: series, rows measured and refused, the median difference over the
    group's series per seed (with the series each seed has), out-of-range rows, the median floor."""
    seeds = sorted({k[2] for k in rows})
    print("| group | model | series | rows | refused | median difference per seed ("
          + " / ".join(map(str, seeds)) + ") | series per seed | median floor | rows leaving the range |")
    print("|---|" + "---|" * 8)
    models = list(dict.fromkeys(k[0] for k in rows))
    for g in ("CMU", "dataset-1", "dataset-2 walks", "dataset-2 runs"):
        for m in models:
            mine = [r for k, r in rows.items() if k[0] == m and group_of(k[1]) == g]
            if not mine:
                continue
            ok = [r for r in mine if "refused" not in r]
            per = [[r["difference"] for r in ok if r["seed"] == s] for s in seeds]
            print(f"| {g} | {m} | {len({r['series'] for r in mine})} | {len(ok)} | {len(mine) - len(ok)} | "
                  + " / ".join(f"{_med(v):+.3f}" if v else "—" for v in per)
                  + f" | {' / '.join(str(len(v)) for v in per)} | {_med([r['floor'] for r in ok]):.2f} | "
                  f"{sum(r['out_of_range'] > 0 for r in ok)} |")
    print()


def _p(value: float) -> str:
    return "< 0.001" if value < 0.001 else f"{value:.3f}"


def combine(paths: list[Path], pairs: str) -> None:
    rows = load_rows(paths)
    print(f"# Synthesis benchmark, combined rows of {', '.join(str(p) for p in paths)}\n")
    summary(rows)
    print("### Per group of series\n")
    group_table(rows)
    print("### Gaussian against non-Gaussian input: paired Wilcoxon signed-rank test over the series\n")
    wilcoxon_table(rows, pairs)
