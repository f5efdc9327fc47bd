"""The distance matrix of a batch of gaits as files: CSV, heat-map PNG and an HTML fragment for
``index.html`` (what ``vid2gait compare`` writes and ``vid2gait run`` shows)."""

from __future__ import annotations

import html
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..models import GaitModel
from ..series import AngleSeries, atomic_write_text
from ._matrix import COMBINED_WEIGHTS, METRICS, DistanceOptions, distance_matrix
from ._prepare import FPS, fit_gait_model, kind_to_fit, prepare_series, read_gait

__all__ = ["BatchDistances", "batch_distances", "write_matrix_csv", "plot_matrix"]


@dataclass(frozen=True)
class BatchDistances:
    """Distance matrix of named gaits and where it was written.

    Attributes
    ----------
    names : tuple of str
    matrix : ndarray of shape (n, n)
    metric, model : str
    png : Path or None
        The heat map, when written.
    html : str
        A self-contained HTML fragment (a heading, the heat map, the table), paths relative to the
        folder holding ``png``.
    """

    names: tuple[str, ...]
    matrix: np.ndarray
    metric: str
    model: str
    png: Path | None
    html: str


def _as_model(item: AngleSeries | GaitModel | str | os.PathLike[str], name: str, model: str,
              fps: float) -> GaitModel:
    if isinstance(item, GaitModel):
        return item
    s = item if isinstance(item, AngleSeries) else read_gait(item)
    return fit_gait_model(prepare_series(s, fps=fps, name=name), model=model, name=name)


def batch_distances(items: Mapping[str, AngleSeries | GaitModel | str | os.PathLike[str]], *,
                    metric: str = "martin", model: str = "ar-ica",
                    out_png: str | os.PathLike[str] | None = None, options: DistanceOptions | None = None,
                    fps: float = FPS) -> BatchDistances:
    """Distance matrix between named gaits: angle CSVs or mocap files, AngleSeries, or fitted models
    (fitted at ``fps``), each series fitted with a ``model`` for recognition (its Gaussian twin when
    the metric ignores the input, :func:`kind_to_fit`).

    Models that observe different joints are compared on the joints all of them observe. Writes the
    heat map to ``out_png`` when given. Raises ``ValueError`` for fewer than two gaits.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; known: {list(METRICS)}")
    if len(items) < 2:
        raise ValueError(f"a distance matrix needs at least two gaits; got {len(items)}")
    names = tuple(items)
    opts = options or DistanceOptions()
    used = list(opts.weights or COMBINED_WEIGHTS) if metric == "combined" else [metric]
    models = [_as_model(items[n], n, kind_to_fit(model, used), fps) for n in names]
    matrix = distance_matrix(models, metric=metric, options=opts)
    png = None
    if out_png is not None:
        png = plot_matrix(matrix, names, out_png, title=f"{metric} distance ({model} models)")
    return BatchDistances(names, matrix, metric, model, png, _fragment(names, matrix, metric, model, png))


def _fragment(names: tuple[str, ...], matrix: np.ndarray, metric: str, model: str, png: Path | None) -> str:
    esc = [html.escape(n) for n in names]
    head = "".join(f"<th>{n}</th>" for n in esc)
    rows = "".join(f"<tr><th>{n}</th>" + "".join(f"<td>{v:.3g}</td>" for v in row) + "</tr>"
                   for n, row in zip(esc, matrix, strict=True))
    img = f'<img src="{html.escape(png.name)}" alt="distance matrix">' if png is not None else ""
    return (f'<section class="distances"><h2>Distances between the gaits ({html.escape(metric)}, '
            f"{html.escape(model)} models)</h2>{img}<table><tr><th></th>{head}</tr>{rows}</table></section>")


def write_matrix_csv(path: str | os.PathLike[str], names: tuple[str, ...], matrix: np.ndarray) -> Path:
    """The matrix as CSV: a header ``name,<names...>`` and one row per gait."""
    def cell(n: str) -> str:
        return '"' + n.replace('"', '""') + '"' if ("," in n or '"' in n) else n

    lines = ["name," + ",".join(cell(n) for n in names)]
    lines += [cell(n) + "," + ",".join(f"{v:.6g}" for v in row) for n, row in zip(names, matrix, strict=True)]
    atomic_write_text(path, "\n".join(lines) + "\n")
    return Path(path)


def plot_matrix(matrix: np.ndarray, names: tuple[str, ...], path: str | os.PathLike[str], *,
                title: str = "") -> Path:
    """Heat map of a distance matrix with the names on both axes, written to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(names)
    size = min(2.5 + 0.35 * n, 16.0)
    fig, ax = plt.subplots(figsize=(size + 1.2, size))
    im = ax.imshow(matrix, cmap="viridis")
    ticks = np.arange(n)
    ax.set_xticks(ticks, labels=names, rotation=90, fontsize=7)
    ax.set_yticks(ticks, labels=names, fontsize=7)
    ax.set_title(title)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
