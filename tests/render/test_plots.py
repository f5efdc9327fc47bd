"""The matplotlib figures of ``vid2gait.render._plots``: valid PNGs of the expected size, on the inputs the
pipeline gives them (NaN frames, a hidden joint, fewer joints), and the tick set-up they rely on."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vid2gait.render import _axes, plot_angles, plot_cyclograms, plot_histograms, plot_spectra
from vid2gait.series import AngleSeries

from .conftest import walk_angles


def _series(n: int = 120, *, phase: float = 0.0, seed: int = 0, lost: slice | None = None,
            confidence: bool = False) -> AngleSeries:
    rng = np.random.default_rng(seed)
    v = walk_angles(n, phase=phase) + np.radians(rng.normal(scale=1.0, size=(n, 8)))
    conf = None
    if lost is not None:
        v[lost] = np.nan
    if confidence:
        conf = np.full(n, 0.9)
        conf[80:86] = 0.3
        if lost is not None:
            conf[lost] = 0.0
    return AngleSeries(v, 30.0, confidence=conf)


def _pixels(path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB"))


def _size(path) -> tuple[int, int]:
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()
        return im.size


def _three() -> dict[str, AngleSeries]:
    return {"tracked": _series(lost=slice(50, 53), confidence=True),
            "Gaussian (ar)": _series(phase=0.4, seed=1), "non-Gaussian (ica)": _series(phase=0.9, seed=2)}


def test_each_figure_is_a_png_of_its_size(tmp_path):
    three = _three()
    tracked = three["tracked"]
    rng = np.random.default_rng(3)
    samples = {f"source {j + 1}": rng.laplace(size=120) for j in range(8)}

    def dens(x):
        return 0.5 * np.exp(-np.abs(x))

    # 4 x 2 panels of 5.2 x 1.9 in (+ 0.6 in), 2 x 4 of 3.2 x 2.4 (+ 0.5), cyclograms 8.4 x 3.6; at 90 dpi
    assert _size(plot_angles(tracked, tmp_path / "a1.png", title="t")) == (936, 738)
    assert _size(plot_angles(list(three.values()), tmp_path / "a3.png", labels=list(three),
                             max_seconds=2.0)) == (936, 738)
    assert _size(plot_histograms(samples, tmp_path / "h.png", densities={k: dens for k in samples},
                                 title="t")) == (1152, 477)
    assert _size(plot_spectra(three, tmp_path / "s.png", stride_hz=1.0, title="t")) == (936, 738)
    assert _size(plot_cyclograms(three, tmp_path / "c.png", title="t")) == (756, 324)
    assert _size(plot_angles(tracked, tmp_path / "a1_50.png", dpi=50)) == (520, 410)


def test_fewer_joints_nan_and_unobserved_still_draw(tmp_path):
    s = _series(lost=slice(10, 40), confidence=True)
    seven = s.select(list(s.joint_names[:7]))
    v = s.values.copy()
    v[:, 1] = np.nan  # a joint never observed: its panel says so
    hidden = s.with_values(v)
    assert _size(plot_angles([seven, hidden], tmp_path / "a.png", labels=["7", "8"])) == (936, 738)
    assert _size(plot_angles(seven, tmp_path / "a7.png")) == (936, 738)  # 4 x 2, the last panel empty
    assert _size(plot_spectra({"7": seven, "hidden": hidden}, tmp_path / "s.png")) == (936, 738)
    assert _size(plot_cyclograms({"7": seven}, tmp_path / "c.png")) == (756, 324)  # no right knee
    one = {"source 1": np.r_[np.nan, np.arange(5.0)], "empty": np.array([np.nan])}
    assert _size(plot_histograms(one, tmp_path / "h.png")) == (576, 261)  # 1 x 2 panels
    # the panels are drawn: the curves' colours are in the image
    px = _pixels(tmp_path / "a.png").reshape(-1, 3).astype(int)
    for c in ("#222222", "#3b6fd6"):
        rgb = np.array([int(c[i:i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(px - rgb).sum(axis=1) < 30).sum() > 500


def test_fixed_ticks_are_the_locators_ticks_in_view():
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure()
    ax = fig.subplots()
    ax.plot([0.3, 3.7], [-17.0, 22.0])
    lo, hi = ax.get_ylim()
    _axes._fix_ticks(ax, x_bins=6, y_bins=4)
    want = [t for t in MaxNLocator(4).tick_values(lo, hi) if lo <= t <= hi]
    assert list(ax.get_yticks()) == pytest.approx(want)
    assert ax.get_ylim() == (lo, hi)  # limits frozen: nothing added later rescales the panel
    assert all(ax.get_xlim()[0] <= t <= ax.get_xlim()[1] for t in ax.get_xticks())
    assert len(ax.get_xticks()) >= 4


def _alone_and_after(tmp_path, first, then) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of ``then`` drawn on a fresh figure, and right after ``first`` (on ``first``'s kept one)."""
    _axes._SKELETONS.clear()
    alone = _pixels(then(tmp_path / "alone.png"))
    _axes._SKELETONS.clear()
    first(tmp_path / "first.png")
    assert _axes._SKELETONS  # the second call reuses the first one's figure
    after = _pixels(then(tmp_path / "after.png"))
    return alone, after


@pytest.mark.parametrize("case", ["angles", "histograms", "spectra", "cyclograms"])
def test_a_kept_figure_draws_as_a_fresh_one(tmp_path, case):
    """Figures are kept between calls; the one after a different call has no trace of it."""
    three = _three()
    b = _series(lost=slice(10, 70), confidence=True, seed=5)
    v = b.values.copy()
    v[:, 3] = np.nan  # an unobserved panel (no y ticks, a note) in the first call only
    b = b.with_values(v)
    rng = np.random.default_rng(4)
    if case == "angles":
        def first(p):
            return plot_angles([b, three["tracked"]], p, labels=["b", "t"], title="first", max_seconds=3.0)

        def then(p):
            return plot_angles(three["Gaussian (ar)"], p)
    elif case == "histograms":
        def first(p):
            return plot_histograms({f"s{j}": 10 * rng.normal(size=300) for j in range(7)} | {"x": [1.0]}, p,
                                   densities={"s1": lambda x: np.exp(-np.abs(x))}, title="first")

        def then(p):
            return plot_histograms({f"t{j}": np.random.default_rng(j).laplace(size=120) for j in range(8)}, p)
    elif case == "spectra":
        def first(p):
            return plot_spectra({"b": b, **three}, p, stride_hz=0.7, title="first")

        def then(p):
            return plot_spectra({"g": three["Gaussian (ar)"]}, p)
    else:
        def first(p):
            return plot_cyclograms({"b": b, **three}, p, title="first")

        def then(p):
            return plot_cyclograms({"g": three["Gaussian (ar)"]}, p)
    alone, after = _alone_and_after(tmp_path, first, then)
    assert alone.shape == after.shape
    assert np.array_equal(alone, after)


def test_a_failed_call_keeps_no_figure(tmp_path):
    _axes._SKELETONS.clear()

    def bad(x):
        raise RuntimeError("density failed")

    with pytest.raises(RuntimeError, match="density failed"):
        plot_histograms({"a": np.arange(10.0)}, tmp_path / "h.png", densities={"a": bad})
    assert not _axes._SKELETONS
    assert not (tmp_path / "h.png").exists()
