"""How well a model's syntheses pass for the real gait, against a floor (issue 17).

Fit on the first part of a series; tell syntheses from the held-out last part by a two-sample
classifier; tell the held-out part from the training part by the same test (the floor: how different
a person's gait is from itself over time). A model passes when its AUC is near its floor.

The two tests compare the held-out part with samples of one shape: the floor's sample is the training
part cut into pieces as long as the syntheses (with a window's gap between them), as many pieces as
syntheses. A floor on the training part uncut scored 0.05 below the AUC of real training stretches
shaped like the syntheses (median of 44 mocap walks of 6-14 s, docs/synthesis.md): that was the
design's own bias, not the model's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError
from ..series import AngleSeries
from ._fidelity import HOP_FRAMES
from ._gait_distances import gait_distances, leaves_range
from ._two_sample import bootstrap_auc, two_sample_auc

__all__ = ["SynthesisFidelity", "synthesis_fidelity", "min_frames", "floor_pieces", "held_out_plan",
           "HOLDOUT_SHARE", "MAX_HOLDOUT_SHARE", "SHORT_BLOCKS", "WINDOW_S", "N_BLOCKS", "BURN_S"]

#: Share of the series held out at its end: a third leaves the fit two thirds and the test 3 blocks
#: of 10-frame windows with 10-frame gaps on series of 6 s (the longer mocap walks are 6-14 s).
HOLDOUT_SHARE = 1 / 3
#: Largest share held out on a series too short for ``HOLDOUT_SHARE`` (4-6 s): the held-out part keeps
#: the 60 frames of a 6-s series' (3 windows and gaps) and the fit keeps at least half the series.
MAX_HOLDOUT_SHARE = 1 / 2
#: Blocks of a short series' held-out part (its 60 frames): 3 blocks of 20 frames leave the second and
#: third one window each (13 windows, 11 in one fold), 2 of 30 frames leave 21 and 11 (32).
SHORT_BLOCKS = 2
#: Window of the classifier, seconds: 10 frames at 30 Hz, the issue's windows (a third of a stride:
#: the shape of a swing, not the whole cycle, so that short held-out parts still hold several).
WINDOW_S = 1 / 3
#: Blocks (folds) of each sample: the fewest that give every fold's classifier both classes twice.
N_BLOCKS = 3
#: Synthesized frames dropped at the start: a synthesis starts from the training part's first frames
#: and its transient (decaying at the spectral radius) is not the model's stationary gait.
BURN_S = 2.0
#: Trees of the forest: AUCs of 100 trees vary over forest seeds by about 0.01 on these windows.
N_TREES = 100
#: Bootstrap replicates of the interval and its coverage.
N_BOOT = 400
CONFIDENCE = 0.95


@dataclass(frozen=True)
class SynthesisFidelity:
    """Result of :func:`synthesis_fidelity`.

    Attributes
    ----------
    auc : float
        Held-out real windows against synthesized ones (0.5: indistinguishable, 1: told apart).
    floor : float
        Held-out real windows against the training part's: the AUC the real gait itself scores.
    difference : float
        ``auc - floor``: what the synthesis adds to the gait's own change over time.
    interval : (float, float)
        Bootstrap interval of ``difference`` (``CONFIDENCE``; blocks resampled, paired on the held-out
        part); ``auc_interval`` and ``floor_interval`` likewise.
    distances : dict
        :func:`vid2gait.evaluate.gait_distances` of the syntheses from the held-out part;
        ``floor_distances`` of the training part from it.
    out_of_range : float
        Share of syntheses that leave the data's range (:func:`vid2gait.evaluate.leaves_range`) or are
        not finite.
    n_train, n_held, n_synth : int
        Frames fitted, frames held out, syntheses (each ``n_held`` frames after the burn-in).
    windows : dict
        Windows of each sample: ``held``, ``synth``, ``train``; ``blocks``: the test's blocks.
    """

    auc: float
    floor: float
    difference: float
    interval: tuple[float, float]
    auc_interval: tuple[float, float]
    floor_interval: tuple[float, float]
    distances: dict[str, Any]
    floor_distances: dict[str, Any]
    out_of_range: float
    n_train: int
    n_held: int
    n_synth: int
    windows: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain values, for JSON."""
        return asdict(self)


def min_frames(fps: float, *, holdout: float = HOLDOUT_SHARE, window_s: float = WINDOW_S,
               n_blocks: int = N_BLOCKS, max_holdout: float = MAX_HOLDOUT_SHARE) -> int:
    """The shortest series :func:`synthesis_fidelity` measures: its held-out part must hold
    ``n_blocks`` blocks of a window and a one-window gap each, within ``max(holdout, max_holdout)``
    of the series."""
    w = max(3, int(round(window_s * fps)))
    return int(np.ceil(n_blocks * 2 * w / max(holdout, max_holdout)))


def held_out_plan(n_frames: int, window: int, *, holdout: float = HOLDOUT_SHARE,
                  max_holdout: float = MAX_HOLDOUT_SHARE, n_blocks: int = N_BLOCKS,
                  short_blocks: int = SHORT_BLOCKS) -> tuple[int, int, bool]:
    """Frames held out at the end of a series of ``n_frames``, blocks of the test, and whether the
    series is short: ``holdout`` of it in ``n_blocks`` blocks of windows of ``window`` frames with a
    window's gap; where that share cannot hold them (a series under 6 s at 30 Hz), as many frames as
    those blocks need, up to ``max_holdout`` of the series, in ``short_blocks`` blocks (short: the
    floor's pieces and the syntheses are then exactly as long as the held-out part).

    Raises ``SequenceTooShortError`` (with the numbers) when even ``max_holdout`` cannot hold them."""
    if not 0 < holdout < 1 or not 0 < max_holdout < 1:
        raise ValueError(f"synthesis_fidelity holdout and max_holdout must be in (0, 1); got {holdout!r} "
                         f"and {max_holdout!r}")
    need = n_blocks * 2 * window
    held = n_frames - int(round(n_frames * (1 - holdout)))
    if held >= need:
        return held, int(n_blocks), False
    share = max(holdout, max_holdout)
    if need <= share * n_frames:
        return need, int(short_blocks), True
    raise SequenceTooShortError(
        f"synthesis_fidelity holds out the last {holdout:.0%} of the series (up to {share:.0%}) and "
        f"needs {need} held-out frames ({n_blocks} blocks of windows with gaps); got a series of "
        f"{n_frames} frames, so at least {int(np.ceil(need / share))} frames")


def _split(series: AngleSeries, n_held: int) -> tuple[AngleSeries, AngleSeries]:
    if np.isnan(series.values).any():
        raise InputShapeError("synthesis_fidelity needs finite angles; the series has NaN (take "
                              "vid2gait.models.longest_finite_run of it)")
    return series.crop(0, series.n_frames - n_held), series.crop(series.n_frames - n_held)


def floor_pieces(n_train: int, n_held: int, gap: int, *, exact: bool = False) -> tuple[int, int]:
    """How many pieces of the training part the floor compares, and their length: as many held-out
    lengths as the training part holds (at least 1), a ``gap`` between neighbours; ``exact`` (short
    series): pieces exactly ``n_held`` long, as many as fit (at least 1, at most the training part)."""
    if exact:
        return max(1, (n_train + gap) // (n_held + gap)), min(n_held, n_train)
    pieces = max(1, int(round(n_train / n_held)))
    return pieces, (n_train - (pieces - 1) * gap) // pieces


def _cut(values: np.ndarray, pieces: int, length: int, gap: int) -> list[np.ndarray]:
    return [values[i * (length + gap): i * (length + gap) + length] for i in range(pieces)]


def _syntheses(model: Any, n_frames: int, burn: int, n_synth: int, seed: int) -> list[AngleSeries]:
    seeds = np.random.SeedSequence(seed).generate_state(n_synth)
    return [model.simulate(burn + n_frames, rng=int(s)).crop(burn) for s in seeds]


def _interval(x: np.ndarray) -> tuple[float, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (float("nan"), float("nan"))
    lo, hi = np.quantile(x, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2])
    return (float(lo), float(hi))


def synthesis_fidelity(
    model: Any,
    series: AngleSeries,
    *,
    holdout: float = HOLDOUT_SHARE,
    max_holdout: float = MAX_HOLDOUT_SHARE,
    short_blocks: int = SHORT_BLOCKS,
    n_synth: int | None = None,
    window_s: float = WINDOW_S,
    n_blocks: int = N_BLOCKS,
    n_trees: int = N_TREES,
    n_boot: int = N_BOOT,
    rng: int = 0,
) -> SynthesisFidelity:
    """Fit ``model`` on the first part of ``series`` and measure its syntheses against the held-out rest.

    Parameters
    ----------
    model : GaitModel or str
        An unfitted model (its ``random_state`` seeds the fit) or a kind of
        :func:`vid2gait.models.make_model`.
    series : AngleSeries
        Finite angles of one gait.
    holdout : float, default ``HOLDOUT_SHARE``
        Share of the series held out at its end.
    max_holdout, short_blocks : float, int (``MAX_HOLDOUT_SHARE``, ``SHORT_BLOCKS``)
        Where ``holdout`` of the series cannot hold ``n_blocks`` blocks, as many frames as they need
        are held out (up to ``max_holdout`` of the series) and cut in ``short_blocks`` blocks
        (:func:`held_out_plan`); ``max_holdout <= holdout`` refuses such series.
    n_synth : int, optional
        Syntheses, each as long as a piece of the floor's sample (:func:`floor_pieces`: about the
        held-out part, after ``BURN_S`` seconds dropped). Default: as many as the floor's pieces (2 at
        ``HOLDOUT_SHARE``), so that both tests compare the held-out part with samples of one shape.
    window_s : float, default ``WINDOW_S``
        Window of the classifier; the gap between blocks is one window.
    n_blocks, n_trees, n_boot : int
        Blocks (folds) per sample, trees of the forest, bootstrap replicates.
    rng : int, default 0
        Seeds the syntheses, the forest and the bootstrap.

    Raises
    ------
    SequenceTooShortError
        If ``max(holdout, max_holdout)`` of the series cannot hold ``n_blocks`` blocks of windows
        with gaps (numbers given).

    Notes
    -----
    A series under 6 s (30 Hz) is measured with 60 held-out frames in 2 blocks and one or two
    pieces/syntheses of 60 frames: the test has little power there (docs/synthesis.md, round 5).
    """
    if isinstance(model, str):
        from ..models import make_model

        model = make_model(model)
    w = max(3, int(round(window_s * series.fps)))
    gap = w
    n_held, n_blocks, short = held_out_plan(series.n_frames, w, holdout=holdout, max_holdout=max_holdout,
                                            n_blocks=n_blocks, short_blocks=short_blocks)
    train, held = _split(series, n_held)
    model.fit(train)
    pieces, length = floor_pieces(train.n_frames, held.n_frames, gap, exact=short)
    n_synth = pieces if n_synth is None else int(n_synth)
    sims = _syntheses(model, length, int(round(BURN_S * series.fps)), n_synth, rng)
    gone = [leaves_range(series, s) for s in sims]
    finite = [s for s in sims if np.isfinite(s.values).all()]
    cut = {"window": w, "n_blocks": int(n_blocks), "gap": gap, "hop": HOP_FRAMES,
           "n_trees": int(n_trees), "seed": int(rng)}
    train_pieces = _cut(train.values, pieces, length, gap)
    floor = two_sample_auc([held.values], train_pieces, series.fps, **cut)
    auc, auc_boot, floor_boot, distances, windows = _scored(held, finite, floor, series.fps, cut, n_boot, rng)
    return SynthesisFidelity(
        auc=float(auc), floor=floor.auc, difference=float(auc - floor.auc),
        interval=_interval(auc_boot - floor_boot), auc_interval=_interval(auc_boot),
        floor_interval=_interval(floor_boot), distances=distances,
        floor_distances=gait_distances(held, [train.with_values(v) for v in train_pieces]),
        out_of_range=float(np.mean(gone)),
        n_train=train.n_frames, n_held=held.n_frames, n_synth=len(sims), windows=windows)


def _scored(held: AngleSeries, finite: list[AngleSeries], floor: Any, fps: float, cut: dict, n_boot: int,
            rng: int) -> tuple[float, np.ndarray, np.ndarray, dict[str, Any], dict]:
    """The syntheses' AUC against the held-out part, its and the floor's bootstrap replicates, the
    distances and the window counts (``floor``: the held-out part against the training pieces)."""
    boot_rng = np.random.default_rng(rng)
    if not finite:  # nothing to classify: every synthesis diverged, which tells them apart at once
        floor_boot = bootstrap_auc([floor], n_boot=int(n_boot), rng=boot_rng)[:, 0]
        windows = {"held": floor.n_windows[0], "synth": 0, "train": floor.n_windows[1],
                   "blocks": cut["n_blocks"]}
        return 1.0, np.ones(int(n_boot)), floor_boot, {}, windows
    test = two_sample_auc([held.values], [s.values for s in finite], fps, **cut)
    boot = bootstrap_auc([test, floor], n_boot=int(n_boot), rng=boot_rng)
    windows = {"held": test.n_windows[0], "synth": test.n_windows[1], "train": floor.n_windows[1],
               "blocks": cut["n_blocks"]}
    return float(test.auc), boot[:, 0], boot[:, 1], gait_distances(held, finite), windows
