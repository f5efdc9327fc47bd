"""Benchmark of synthesized gaits on real motion capture (issue 17): the two-sample measure with a floor.

(a) The 17 distinct real series of the issue (every SOURCES.md take of ``../shared/data/mocap``, an AMC
    and its BVH conversion counted once; right shoulder, elbow, hip and knee at 30 Hz; the longest
    NaN-free run): per model, fitted on the whole series, the stride-frequency error and the share of
    syntheses (as long as the series) that leave the data's range, over the fit seeds.
(b) The held-out measure (:func:`vid2gait.evaluate.synthesis_fidelity`) on the series long enough for
    it (4 s and more; under 6 s the held-out part is widened to its 3 blocks, up to half the series):
    those of (a), and with ``--dataset2 K`` the first K takes (-1: all) of each style of the Bandai
    Namco dataset-2 of ``--motions`` (walk, run; ``--all``: every walk and run): AUC, floor,
    difference with its bootstrap interval, the explaining distances, per model and fit seed; then
    the median over the series and the spread over seeds. ``--shard i/n`` splits the series over
    processes, ``--resume`` skips the rows a ``--save`` file holds.

Models: ``--kinds`` (registry names) and ``--variants 'name=kind:key=value,key=value;...'`` (e.g.
``ar16=ar-gauss:max_order=16``). Seeds ``--seeds``: seed s is the model's ``random_state`` and seeds the
syntheses, the forest and the bootstrap, so the spread over seeds is that of the whole measurement.
Run: ``.venv/bin/python scripts/bench_synthesis.py [--mocap DIR] [--kinds ar-gauss,ar-ica] [--seeds 0,1,2]
[--dataset2 1]``. Prints markdown.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from _shared_data import MOCAP, mocap_takes  # noqa: E402  (scripts/ is on the path)
from vid2gait import AngleSeries
from vid2gait.errors import ConvergenceWarning, Vid2GaitError
from vid2gait.evaluate import leaves_range, stride_frequency, synthesis_fidelity
from vid2gait.evaluate._synthesis_fidelity import HOLDOUT_SHARE, MAX_HOLDOUT_SHARE, held_out_plan, min_frames
from vid2gait.models import longest_finite_run, make_model

JOINTS = ["right_shoulder", "right_elbow", "right_hip", "right_knee"]
#: Frames of the long syntheses of part (a) (``--long-synth``): 20 s, the CLI's typical synthesis.
LONG_FRAMES = 600
MODEL_ERRORS = (Vid2GaitError, ValueError, ArithmeticError, np.linalg.LinAlgError)


def distinct_series(root: Path, dataset2: int, motions: tuple[str, ...] = ("walk",)
                    ) -> list[tuple[str, AngleSeries]]:
    """The issue's series (one per take stem), then ``dataset2`` takes (``-1``: every take) of each
    dataset-2 style of each of ``motions`` (``walk``, ``run``)."""
    from vid2gait.mocap import load_mocap

    seen, out = set(), []
    for path in mocap_takes(root):
        key = (path.parent, path.stem)  # an AMC and its BVH conversion are one take
        if key in seen:
            continue
        seen.add(key)
        s = longest_finite_run(load_mocap(str(path), fps=30.0).select(JOINTS))
        out.append((str(path.relative_to(root)), s))
    styles: dict[str, int] = {}
    folder = root / "bandai_namco" / "dataset-2"
    takes = [p for m in motions for p in sorted(folder.glob(f"dataset-2_{m}_*.bvh"))]
    for path in takes:
        style = path.stem.rsplit("_", 1)[0]
        if 0 <= dataset2 <= styles.get(style, 0) or (path.parents[1], path.stem) in seen:
            continue  # a take the top of bandai_namco/ holds too is counted once
        styles[style] = styles.get(style, 0) + 1
        s = longest_finite_run(load_mocap(str(path), fps=30.0).select(JOINTS))
        out.append((str(path.relative_to(root)), s))
    return out


def parse_models(kinds: str, variants: str) -> dict[str, tuple[str, dict[str, Any]]]:
    """Model name -> (registry kind, keywords)."""
    models: dict[str, tuple[str, dict[str, Any]]] = {k: (k, {}) for k in kinds.split(",") if k}
    for item in filter(None, (v.strip() for v in variants.split(";"))):
        name, spec = item.split("=", 1)
        kind, _, kw = spec.partition(":")
        models[name] = (kind, {k: _value(v) for k, v in (p.split("=", 1) for p in kw.split(",") if p)})
    return models


def _value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"True": True, "False": False, "None": None}.get(text, text)


def _fit(kind: str, kw: dict[str, Any], seed: int, series: AngleSeries) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return make_model(kind, random_state=seed, **kw).fit(series)


def part_a(series: list[tuple[str, AngleSeries]], models: dict, seeds: list[int], n_synth: int,
           long_synth: int = 0) -> None:
    """Per model and seed: fitted, refused ("cannot model": the error's class), syntheses leaving the
    range; with ``long_synth`` also that many syntheses of 600 frames per fit (the range bound is on
    the stationary reach, which a synthesis as long as a short series does not reach)."""
    print(f"## (a) whole-series fits on the {len(series)} distinct series: stride-frequency error and "
          "syntheses leaving the data's range\n")
    print(f"Each model fitted on the whole series with random_state s in {seeds}; {n_synth} syntheses "
          "(seeds 1000 s + 0, 1, ..) as long as the series after a 2-s burn-in"
          + (f", and {long_synth} of {LONG_FRAMES} frames" if long_synth else "") + ". Stride error: median "
          "over the series of |synthesized - real| / real (mean over syntheses), as min-max over "
          "seeds; out of range: series where some synthesis goes 45 degrees past the data's range, "
          "min-max over seeds; refused: the model said it cannot model the series (which error).\n")
    print("| model | fitted | refused (cannot model) | stride error (median) | out of range (series) | "
          "worst excursion past the range (deg) |")
    print("|---|---|---|---|---|---|")
    for name, (kind, kw) in models.items():
        errs, gone, fitted, refused, worst, where = [], [], [], {}, [], set()
        for seed in seeds:
            e_seed, g_seed, n_fit = [], 0, 0
            for sname, s in series:
                try:
                    m = _fit(kind, kw, seed, s)
                    sims = [m.simulate(60 + s.n_frames, rng=1000 * seed + r).crop(60) for r in range(n_synth)]
                    sims += [m.simulate(60 + LONG_FRAMES, rng=1000 * seed + 100 + r).crop(60)
                             for r in range(long_synth)]
                except MODEL_ERRORS as exc:
                    refused.setdefault(type(exc).__name__, set()).add(sname)
                    continue
                n_fit += 1
                if any(leaves_range(s, x) for x in sims):
                    g_seed += 1
                    where.add(Path(sname).stem)
                worst.append(max(_excursion_deg(s, x) for x in sims))
                ok = [x for x in sims[:n_synth] if np.isfinite(x.values).all()]
                f_real = stride_frequency(s).frequency_hz
                if ok:
                    e_seed.append(np.mean([abs(stride_frequency(x).frequency_hz - f_real) / f_real
                                           for x in ok]))
            errs.append(float(np.median(e_seed)) if e_seed else float("nan"))
            gone.append(g_seed)
            fitted.append(n_fit)
        why = "; ".join(f"{k}: {len(v)} series" for k, v in refused.items()) or "0"
        print(f"| {name} | {min(fitted)}-{max(fitted)}/{len(series)} | {why} | {_span(errs, pct=True)} | "
              f"{min(gone)}-{max(gone)} {sorted(where) if where else ''} | "
              f"{max(worst) if worst else float('nan'):.0f} |", flush=True)
    print()


def _excursion_deg(real: AngleSeries, synth: AngleSeries) -> float:
    """Largest excursion of ``synth`` past ``real``'s range on any joint, degrees (inf if not finite)."""
    if not np.isfinite(synth.values).all():
        return float("inf")
    lo, hi = real.values.min(axis=0), real.values.max(axis=0)
    return float(np.degrees(np.maximum(synth.values - hi, lo - synth.values).max()))


def _span(x: list[float], pct: bool = False, nd: int = 2) -> str:
    a = np.asarray(x, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return "—"
    f = (lambda v: f"{100 * v:.0f} %") if pct else (lambda v: f"{v:.{nd}f}")
    return f(a.min()) if a.min() == a.max() else f"{f(a.min())}–{f(a.max())}"


def part_b(series: list[tuple[str, AngleSeries]], models: dict, seeds: list[int], n_synth: int | None,
           n_trees: int, n_boot: int, save: Path | None = None, only: str = "",
           shard: tuple[int, int] = (0, 1), resume: bool = False, max_frames: int = 0,
           min_len: int = 0) -> dict[tuple[str, str, int], float]:
    """The held-out measure's table and summary; returns the difference of each (model, series, seed).

    ``save``: a JSON-lines file that gets one record per row as it is measured (``--combine`` reads
    them back, so runs of different models or seeds make one summary and one Wilcoxon table); with
    ``resume`` the rows it already holds are not measured again. ``shard`` (i, n): every n-th series
    from the i-th, so n processes share the series; ``min_len``, ``max_frames``: only series that
    long or longer, that long or shorter."""
    need = min_frames(30.0)
    long = [(name, s) for name, s in series if s.n_frames >= need and only in name
            and min_len <= s.n_frames and (max_frames <= 0 or s.n_frames <= max_frames)][shard[0]::shard[1]]
    done = _saved_keys(save) if resume else set()
    print(f"## (b) held-out measure with a floor on the {len(long)} series of {need} frames or more\n")
    n_short, short_blocks, _ = held_out_plan(need, 10)
    print(f"Held out: the last {HOLDOUT_SHARE:.0%}; where it holds fewer than {n_short} frames (series of "
          f"4-6 s), {n_short} frames (at most {MAX_HOLDOUT_SHARE:.0%} of the series) in {short_blocks} "
          "blocks, against training pieces and syntheses of exactly that length.\n")
    count = "as many syntheses as the floor's pieces (2)" if n_synth is None else f"{n_synth} syntheses"
    print(f"Fit on the first two thirds, {count}, each as long as a piece of the training part (about "
          f"the held-out last third); AUC of a random forest ({n_trees} trees) on 10-frame windows (one "
          "per frame) in 3 contiguous blocks per sample with 10-frame gaps; the floor: held-out against "
          "the training part cut into pieces shaped like the syntheses; "
          f"difference with a 95 % block bootstrap interval ({n_boot} replicates, paired on the held-out "
          "blocks). Distances of the syntheses from the held-out part: stride (relative), amplitude "
          "(mean |log std ratio|), hip-knee/shoulder-elbow/hip-shoulder phase lag error (degrees), "
          "velocity kurtosis error, spectrum (total variation). Seed s per row: the fit's random_state "
          "and the measurement's seed.\n")
    print("| series | frames | model | seed | AUC | floor | difference [95 %] | stride | amplitude | "
          "phase (deg) | vel. kurt. | spectrum | out of range |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    agg: dict[str, dict[int, list[float]]] = {m: {s: [] for s in seeds} for m in models}
    rows: dict[tuple[str, str, int], float] = {}
    floors: dict[str, float] = {}
    for sname, s in long:
        for mname, (kind, kw) in models.items():
            for seed in seeds:
                if (mname, sname, seed) in done:
                    continue
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", ConvergenceWarning)
                        r = synthesis_fidelity(make_model(kind, random_state=seed, **kw), s, n_synth=n_synth,
                                               n_trees=n_trees, n_boot=n_boot, rng=seed)
                except MODEL_ERRORS as exc:
                    print(f"| {sname} | {s.n_frames} | {mname} | {seed} | cannot model: "
                          f"{type(exc).__name__}: {str(exc)[:80]} |||||||||")
                    _save(save, {"model": mname, "series": sname, "seed": seed, "frames": s.n_frames,
                                 "refused": f"{type(exc).__name__}: {exc}"})
                    continue
                _save(save, {"model": mname, "series": sname, "seed": seed, "frames": s.n_frames,
                             **r.as_dict()})
                floors[sname] = r.floor
                agg[mname][seed].append(r.difference)
                rows[(mname, sname, seed)] = r.difference
                d = r.distances
                dist = ("| — " * 5) if not d else (
                    f"| {100 * d['stride_rel_error']:.0f} % | {d['amplitude_log_error']:.2f} | "
                    f"{d['phase_error_deg']:.0f} | {d['velocity_kurtosis_error']:.2f} | "
                    f"{d['spectrum_distance']:.2f} ")
                print(f"| {sname} | {s.n_frames} | {mname} | {seed} | {r.auc:.2f} | {r.floor:.2f} | "
                      f"{r.difference:+.2f} [{r.interval[0]:+.2f}, {r.interval[1]:+.2f}] {dist}| "
                      f"{r.out_of_range:.0%} |", flush=True)
    print("\n### Summary: median difference (AUC - floor) over the series, per fit seed\n")
    print(f"Floors: median {np.median(list(floors.values())):.2f} over {len(floors)} series.\n"
          if floors else "")
    print("| model | " + " | ".join(f"seed {s}" for s in seeds) + " | spread over seeds |")
    print("|---|" + "---|" * (len(seeds) + 1))
    for mname, by_seed in agg.items():
        med = [float(np.median(v)) if v else float("nan") for v in by_seed.values()]
        cells = " | ".join("—" if not np.isfinite(m) else f"{m:+.2f}" for m in med)
        fin = [m for m in med if np.isfinite(m)]
        spread = f"{max(fin) - min(fin):.2f}" if fin else "—"
        print(f"| {mname} | {cells} | {spread} |")
    print()
    return rows


def _plain(value: Any) -> Any:
    return value.tolist() if hasattr(value, "tolist") else str(value)


def _saved_keys(path: Path | None) -> set[tuple[str, str, int]]:
    """(model, series, seed) of the rows a ``--save`` file already holds (none if it is absent)."""
    if path is None or not path.exists():
        return set()
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {(r["model"], r["series"], int(r["seed"])) for r in rows}


def _save(path: Path | None, record: dict[str, Any]) -> None:
    if path is not None:
        with path.open("a") as f:
            f.write(json.dumps(record, default=_plain) + "\n")


def wilcoxon_pairs(rows: dict[tuple[str, str, int], float], pairs: str) -> None:
    """The paper's claim per family: paired Wilcoxon signed-rank test over the series of the difference
    (AUC - floor, median over the seeds) of the non-Gaussian model against its Gaussian counterpart."""
    from scipy.stats import wilcoxon

    print("### Gaussian against non-Gaussian input: paired Wilcoxon signed-rank test over the series\n")
    print("Per series the median over seeds of the difference (AUC - floor); the test of the paired "
          "differences (non-Gaussian - Gaussian), two-sided; negative: the non-Gaussian input's "
          "syntheses are harder to tell from the real gait.\n")
    print("| Gaussian | non-Gaussian | series | median (non-Gauss - Gauss) | lower / higher | "
          "p (two-sided) | p (non-Gaussian lower, one-sided) |")
    print("|---|---|---|---|---|---|---|")
    for pair in filter(None, pairs.split(",")):
        gauss, other = pair.split(":")
        per: dict[str, dict[str, list[float]]] = {}
        for (m, sname, _), d in rows.items():
            if m in (gauss, other):
                per.setdefault(sname, {}).setdefault(m, []).append(d)
        paired = np.array([np.median(v[other]) - np.median(v[gauss]) for v in per.values()
                           if gauss in v and other in v])
        if paired.size < 6 or not np.any(paired):
            print(f"| {gauss} | {other} | {paired.size} | — | — | — | — |")
            continue
        two = wilcoxon(paired).pvalue
        one = wilcoxon(paired, alternative="less").pvalue
        print(f"| {gauss} | {other} | {paired.size} | {np.median(paired):+.3f} | {(paired < 0).sum()} / "
              f"{(paired > 0).sum()} | {two:.3f} | {one:.3f} |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mocap", type=Path, default=MOCAP, help=f"mocap folder (default {MOCAP})")
    ap.add_argument("--kinds", default="ar-gauss,ar-ica,lds,lds-ica,dynica")
    ap.add_argument("--variants", default="", help="'name=kind:key=value,...;...'")
    ap.add_argument("--seeds", default="0,1,2", help="fit seeds (random_state)")
    ap.add_argument("--dataset2", type=int, default=0,
                    help="takes of each dataset-2 style to add (-1: every take)")
    ap.add_argument("--motions", default="walk", help="dataset-2 motions: 'walk', 'run' or 'walk,run'")
    ap.add_argument("--all", action="store_true",
                    help="every dataset-2 walk and run (--dataset2 -1 --motions walk,run)")
    ap.add_argument("--shard", default="0/1", help="part (b): 'i/n', every n-th series from the i-th")
    ap.add_argument("--max-frames", type=int, default=0, help="part (b): only series up to this long")
    ap.add_argument("--min-frames", type=int, default=0, help="part (b): only series this long or longer")
    ap.add_argument("--resume", action="store_true",
                    help="part (b): skip the (model, series, seed) rows the --save file holds")
    ap.add_argument("--n-synth", type=int, default=None,
                    help="syntheses per fit (default: as many as the floor's training pieces, 2)")
    ap.add_argument("--pairs", default="ar-gauss:ar-ica,lds:lds-ica",
                    help="'gaussian:non-gaussian,...' model pairs for the Wilcoxon test of part (b)")
    ap.add_argument("--trees", type=int, default=100)
    ap.add_argument("--boot", type=int, default=400)
    ap.add_argument("--part", nargs="+", default=["a", "b"], choices=["a", "b"])
    ap.add_argument("--only", default="", help="part (b): only the series whose name contains this")
    ap.add_argument("--combine", type=Path, nargs="+", default=None,
                    help="no measuring: the summary and Wilcoxon tables of these --save files (a later "
                         "record of the same model, series and seed replaces an earlier one)")
    ap.add_argument("--long-synth", type=int, default=0,
                    help=f"part (a): also this many syntheses of {LONG_FRAMES} frames per fit")
    ap.add_argument("--save", type=Path, default=None,
                    help="JSON-lines file that part (b) appends one record per row to")
    args = ap.parse_args()
    if args.combine:
        from _bench_synthesis_combine import combine

        combine(args.combine, args.pairs)
        return
    if not args.mocap.is_dir():
        print(f"{args.mocap} is absent; skipped")
        return
    t0 = time.perf_counter()
    if args.all:
        args.dataset2, args.motions = -1, "walk,run"
    series = distinct_series(args.mocap, args.dataset2, tuple(args.motions.split(",")))
    models = parse_models(args.kinds, args.variants)
    seeds = [int(x) for x in args.seeds.split(",")]
    print(f"# Synthesis benchmark (scripts/bench_synthesis.py)\n\nSeries: {len(series)}; models: "
          f"{', '.join(f'{n} ({k} {kw})' if kw else n for n, (k, kw) in models.items())}; "
          f"fit seeds {seeds}.\n")
    if "a" in args.part:
        part_a(series[:17] if args.dataset2 else series, models, seeds, args.n_synth or 3,
               args.long_synth)
    if "b" in args.part:
        i, n = (int(x) for x in args.shard.split("/"))
        rows = part_b(series, models, seeds, args.n_synth, args.trees, args.boot, args.save, args.only,
                      (i, n), args.resume, args.max_frames, args.min_frames)
        wilcoxon_pairs(rows, args.pairs)
    print(f"Total {time.perf_counter() - t0:.0f} s.")


if __name__ == "__main__":
    main()
