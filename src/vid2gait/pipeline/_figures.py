"""The figure jobs of one video (and the fidelity, which runs where the figures do)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import Vid2GaitError
from ..series import AngleSeries
from ._plotter import PlotJob

__all__ = ["FIDELITY_TREES", "TASKS", "source_plots", "synth_plots"]

#: Trees of the fidelity classifier in the pipeline: its AUCs equal those of 100 trees within their spread
#: over fold seeds (``fidelity_auc``'s notes), at a third of the cost.
FIDELITY_TREES = 30


def _fidelity(original: AngleSeries, synth: AngleSeries, rng: int) -> dict[str, Any] | None:
    try:
        from ..evaluate import fidelity_auc  # type: ignore[attr-defined]
    except ImportError:
        return None
    auc = fidelity_auc(original, synth, rng=rng, n_trees=FIDELITY_TREES)
    if isinstance(auc, Mapping):
        return dict(auc)
    return {"auc": float(auc)}


def _fidelities(series: AngleSeries, synth: dict[str, AngleSeries],
                seeds: dict[str, int]) -> dict[str, tuple[dict[str, Any] | None, str | None]]:
    """Fidelity of each synthesis against the tracked ``series``: kind to (result or None, note or None)."""
    out: dict[str, tuple[dict[str, Any] | None, str | None]] = {}
    for kind, sim in synth.items():
        try:
            out[kind] = (_fidelity(series, sim.select(series.joint_names), seeds[kind]), None)
        except (Vid2GaitError, ValueError) as exc:
            out[kind] = (None, f"fidelity of {kind} not measured: {exc}")
    return out


#: Jobs that are not figures, by name (a job travels to the plot process by name).
TASKS: dict[str, Callable[..., Any]] = {"fidelities": _fidelities}


def source_plots(name: str, tmp: Path, kind: str, model: Any) -> list[PlotJob]:
    """The histogram of a fitted model's input sources with their fitted densities (none without)."""
    src = getattr(model, "sources_", None)
    dens = getattr(model, "densities_", None)
    if src is None:
        return []
    src = np.asarray(src)
    samples = {f"source {j + 1}": src[:, j] for j in range(src.shape[1])}
    pdfs = ({f"source {j + 1}": d.pdf for j, d in enumerate(dens)}
            if dens is not None and all(hasattr(d, "pdf") for d in dens) else None)
    return [("plot_histograms", (samples, tmp / "plots" / f"sources_{kind}.png"),
             {"densities": pdfs, "title": f"{name}: {kind} input sources, with fitted densities"})]


def synth_plots(name: str, tmp: Path, series: AngleSeries, panels: dict[str, AngleSeries],
                 stride: float | None) -> list[PlotJob]:
    """The figures of the tracked series against the syntheses (angles, spectra, cyclograms)."""
    plots = tmp / "plots"
    labels = ["tracked"] + list(panels)
    observed = {k: v.select(series.joint_names) for k, v in panels.items()}  # plots: observed joints
    jobs: list[PlotJob] = [
        ("plot_angles", ([series, *observed.values()], plots / "original_vs_synth.png"),
         {"labels": labels, "title": f"{name}: tracked vs synthesized",
          "max_seconds": series.n_frames / series.fps}),
    ]
    jobs.append(("plot_spectra", ({"tracked": series, **observed}, plots / "spectra.png"),
                 {"stride_hz": stride, "title": f"{name}: power spectra"}))
    jobs.append(("plot_cyclograms", ({"tracked": series, **observed}, plots / "cyclograms.png"),
                 {"title": f"{name}: hip-knee cyclograms"}))
    return jobs
