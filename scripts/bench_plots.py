"""Drawing time of the pipeline's matplotlib figures (``vid2gait.render._plots``).

Per figure: milliseconds of this process's CPU time (``time.process_time``, robust to other load on the
machine), the minimum of ``--repeats`` runs, on realistic inputs: an 8-joint AngleSeries of 120 frames at
30 Hz (with confidence and 3 lost frames), alone and with 2 synthesized series; histograms of 8 sources
of 120 samples with fitted density callables; spectra and cyclograms of 3 series.

``--compare OLD.py`` loads another version of the module from a file (as ``vid2gait.render``'s sibling)
and times both, interleaved run by run, so the two see the same machine load.
``--cold`` empties the module's kept figure skeletons (``_SKELETONS``) before every call, timing the first
call of each layout in a process (default: the kept ones, as in a plot process after its first video).
``--out DIR`` keeps the PNGs (``<version>_<figure>.png``) to look at.

Run: ``.venv/bin/python scripts/bench_plots.py [--repeats 7] [--compare /tmp/_plots_old.py] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from vid2gait.render import _plots
from vid2gait.series import AngleSeries


def _walk(n: int, fps: float, rng: np.random.Generator, phase: float = 0.0) -> np.ndarray:
    """Walk-like angles (radians) of the 8 JOINT_NAMES, with some noise."""
    w = 2 * np.pi * 1.0 * np.arange(n) / fps + phase
    hip_l, hip_r = np.radians(20 * np.sin(w)), np.radians(20 * np.sin(w + np.pi))
    knee_l = np.radians(np.clip(30 + 30 * np.sin(w - 1.2), 0, None))
    knee_r = np.radians(np.clip(30 + 30 * np.sin(w + np.pi - 1.2), 0, None))
    el_l, el_r = np.radians(15 + 5 * np.sin(w)), np.radians(15 + 5 * np.sin(w + np.pi))
    a = np.column_stack([-0.8 * hip_l, el_l, hip_l, knee_l, -0.8 * hip_r, el_r, hip_r, knee_r])
    return a + np.radians(rng.normal(scale=1.5, size=a.shape))


def _laplace_pdf(x: np.ndarray) -> np.ndarray:
    return 0.5 * np.exp(-np.abs(x))


def inputs(n: int = 120, fps: float = 30.0) -> dict[str, tuple[str, tuple[Any, ...], dict[str, Any]]]:
    """Figure name -> (function name, args without the path, kwargs)."""
    rng = np.random.default_rng(0)
    conf = np.full(n, 0.9)
    conf[50:53] = 0.0
    conf[80:86] = 0.3
    vals = _walk(n, fps, rng)
    vals[50:53] = np.nan
    tracked = AngleSeries(vals, fps, confidence=conf)
    g = AngleSeries(_walk(n, fps, rng, 0.4), fps)
    ng = AngleSeries(_walk(n, fps, rng, 0.9), fps)
    three = {"tracked": tracked, "Gaussian (ar)": g, "non-Gaussian (ica)": ng}
    samples = {f"source {j + 1}": rng.laplace(size=n) for j in range(8)}
    dens: dict[str, Callable[[np.ndarray], np.ndarray]] = {k: _laplace_pdf for k in samples}
    return {
        "angles_1": ("plot_angles", (tracked,), {"title": "walk: tracked angles"}),
        "angles_3": ("plot_angles", (list(three.values()),),
                     {"labels": list(three), "title": "walk: tracked vs synthesized",
                      "max_seconds": n / fps}),
        "histograms_8": ("plot_histograms", (samples,),
                         {"densities": dens, "title": "walk: ica input sources, with fitted densities"}),
        "spectra_3": ("plot_spectra", (three,), {"stride_hz": 1.0, "title": "walk: power spectra"}),
        "cyclograms_3": ("plot_cyclograms", (three,), {"title": "walk: hip-knee cyclograms"}),
    }


# how often each figure is drawn per video in `vid2gait run` (histograms: once per fitted model)
PER_VIDEO = {"angles_1": 1, "angles_3": 1, "histograms_8": 3, "spectra_3": 1, "cyclograms_3": 1}


def _load(path: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location("vid2gait.render._plots_compared", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--compare", help="another version of _plots.py to time against this one")
    ap.add_argument("--out", help="folder to keep the PNGs in")
    ap.add_argument("--cold", action="store_true", help="no kept figures: every call builds its own")
    args = ap.parse_args()
    versions: dict[str, ModuleType] = {}
    if args.compare:
        versions["old"] = _load(args.compare)
    versions["new" if args.compare else "current"] = _plots
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_plots_"))
    figs = inputs()
    best = {(v, f): math.inf for v in versions for f in figs}
    for v, mod in versions.items():  # warm-up: imports, font cache, first-call set-up
        for f, (fn, a, kw) in figs.items():
            getattr(mod, fn)(*a, out / f"{v}_{f}.png", **kw)
    for _ in range(args.repeats):
        for f, (fn, a, kw) in figs.items():
            for v, mod in versions.items():
                if args.cold:
                    getattr(mod, "_SKELETONS", {}).clear()
                t0 = time.process_time()
                getattr(mod, fn)(*a, out / f"{v}_{f}.png", **kw)
                best[v, f] = min(best[v, f], time.process_time() - t0)
    names = list(versions)
    print(f"process time, min of {args.repeats}, ms" + (", cold (no kept figures)" if args.cold else "")
          + (f"; PNGs in {out}" if args.out else ""))
    print(f"{'figure':<14}" + "".join(f"{v:>10}" for v in names) + ("    new/old" if len(names) > 1 else ""))
    for f in figs:
        row = f"{f:<14}" + "".join(f"{1e3 * best[v, f]:10.0f}" for v in names)
        if len(names) > 1:
            row += f"{best[names[1], f] / best[names[0], f]:11.2f}"
        print(row)
    tot = {v: sum(PER_VIDEO[f] * best[v, f] for f in figs) for v in names}
    row = f"{'per video':<14}" + "".join(f"{1e3 * tot[v]:10.0f}" for v in names)
    if len(names) > 1:
        row += f"{tot[names[1]] / tot[names[0]]:11.2f}"
    print(row + "   (histograms x3)")


if __name__ == "__main__":
    main()
