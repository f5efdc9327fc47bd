"""Fidelity of synthesized gaits: a two-sample test by a nonlinear classifier, and a bundle of metrics."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError
from ..series import AngleSeries
from ._stats import higher_order_stats, stride_frequency

__all__ = ["fidelity_auc", "compare_gaits", "window_features"]

logger = logging.getLogger(__name__)


def _as_list(s: AngleSeries | Sequence[AngleSeries]) -> list[AngleSeries]:
    return [s] if isinstance(s, AngleSeries) else list(s)


def window_features(window: np.ndarray, fps: float) -> np.ndarray:
    """Features of one window of angles (radians), shape (w, n_joints) -> (n_features,).

    The angles and velocities themselves (degrees, degrees/s), and per joint: mean, std, range, velocity
    std and the magnitudes of the first 4 Fourier coefficients of the window.
    """
    deg = np.degrees(window)
    vel = np.diff(deg, axis=0) * fps
    spec = np.abs(np.fft.rfft(deg - deg.mean(axis=0), axis=0))[1:5] / deg.shape[0]
    summary = [deg.mean(axis=0), deg.std(axis=0), np.ptp(deg, axis=0), vel.std(axis=0)]
    return np.concatenate([deg.ravel(), vel.ravel(), *summary, spec.ravel()])


def _windows(series: list[AngleSeries], w: int, n_blocks: int) -> tuple[list[np.ndarray], list[int]]:
    """Windows of ``w`` frames (hop ``w // 4``) that lie inside one of ``n_blocks`` contiguous blocks of
    each series; returns features and a group label per window (the block), for grouped CV."""
    feats, groups = [], []
    for si, s in enumerate(series):
        n = s.n_frames
        blocks = max(1, min(n_blocks, n // w))
        edges = np.linspace(0, n, blocks + 1).astype(int)
        hop = max(1, w // 4)
        for b in range(blocks):
            for start in range(edges[b], edges[b + 1] - w + 1, hop):
                feats.append(window_features(s.values[start : start + w], s.fps))
                groups.append(si * 1000 + b)
    return feats, groups


def fidelity_auc(
    real: AngleSeries | Sequence[AngleSeries],
    synth: AngleSeries | Sequence[AngleSeries],
    *,
    window_s: float = 1.0,
    n_splits: int = 5,
    rng: np.random.Generator | int | None = None,
    n_trees: int = 100,
) -> float:
    """Cross-validated ROC AUC of a classifier telling real from synthesized windows (0.5: indistinguishable).

    Both are cut into windows of ``window_s`` seconds (hop a quarter window) described by
    :func:`window_features`; a random forest (``n_trees`` trees, balanced class weights) is scored by
    stratified grouped K-fold, where a group is a contiguous block of one series, so overlapping windows
    never sit on both sides of a split. The AUC is computed on the pooled out-of-fold probabilities.

    Parameters
    ----------
    real, synth : AngleSeries or sequence of AngleSeries
        Same joints and fps.
    window_s : float, default 1.0
    n_splits : int, default 5
        Folds (fewer when there are fewer groups of either class).
    rng : int, numpy.random.Generator or None
        Seeds the forest and the fold assignment.
    n_trees : int, default 100
        Trees of the forest. Its cost is about proportional (sklearn spends ~1 ms per tree even on a
        handful of windows); 30 trees give the same AUCs as 100 within the spread over fold seeds
        (measured on 4-s tracked clips and 12- and 30-s synthetic walks).

    Returns
    -------
    float
        In [0, 1]; values near 0.5 mean the classifier cannot tell them apart, near 1 that it can.

    Raises
    ------
    SequenceTooShortError
        If either side has fewer than 3 blocks of one window (3 seconds with 1-second windows).
    InputShapeError
        If joints or fps differ.
    """
    from sklearn.metrics import roc_auc_score

    if int(n_trees) < 1:
        raise ValueError(f"fidelity_auc needs n_trees >= 1; got {n_trees}")
    real_l, synth_l = _as_list(real), _as_list(synth)
    ref = _same_joints_and_fps(real_l + synth_l)
    w = max(3, int(round(window_s * ref.fps)))
    fr, gr = _windows(real_l, w, n_splits)
    fs, gs = _windows(synth_l, w, n_splits)
    n_gr, n_gs = len(set(gr)), len(set(gs))
    if n_gr < 3 or n_gs < 3:  # 2-fold CV on 2 windows per class is noise, not a test
        raise SequenceTooShortError(
            f"fidelity_auc with {window_s:g} s windows ({w} frames) needs at least 3 blocks of {w} frames "
            f"on each side; got {sum(s.n_frames for s in real_l)} real and "
            f"{sum(s.n_frames for s in synth_l)} synthesized frames")
    x = np.vstack(fr + fs)
    y = np.concatenate([np.ones(len(fr)), np.zeros(len(fs))])
    groups = np.concatenate([gr, np.asarray(gs) + 10**6])
    rng = np.random.default_rng(rng)
    seed = int(rng.integers(0, 2**31 - 1))
    k = int(min(n_splits, n_gr, n_gs))
    prob = _out_of_fold(x, y, groups, n_splits=k, seed=seed, n_trees=int(n_trees))
    ok = np.isfinite(prob)
    if np.unique(y[ok]).size < 2:  # pragma: no cover - only with degenerate folds
        return float("nan")
    return float(roc_auc_score(y[ok], prob[ok]))


def _same_joints_and_fps(series: list[AngleSeries]) -> AngleSeries:
    """The first series, after checking that all have its joints and fps."""
    ref = series[0]
    for s in series:
        if s.joint_names != ref.joint_names or abs(s.fps - ref.fps) > 1e-6:
            raise InputShapeError(
                f"fidelity_auc needs the same joints and fps; got {list(s.joint_names)} at {s.fps:g} fps "
                f"vs {list(ref.joint_names)} at {ref.fps:g} fps")
    return ref


def _out_of_fold(x: np.ndarray, y: np.ndarray, groups: np.ndarray, *, n_splits: int, seed: int,
                 n_trees: int) -> np.ndarray:
    """Each window's probability of being real, from the random forest of the fold that left it out
    (stratified grouped K-fold); NaN where a fold's training part held one class only."""
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.model_selection import StratifiedGroupKFold

    cv = StratifiedGroupKFold(n_splits=n_splits, shuffle=True, random_state=seed)
    prob = np.full(y.size, np.nan)
    for train, test in cv.split(x, y, groups):
        if np.unique(y[train]).size < 2:
            continue
        clf = RandomForestClassifier(n_estimators=n_trees, min_samples_leaf=2, class_weight="balanced",
                                     random_state=seed, n_jobs=1)
        clf.fit(x[train], y[train])
        prob[test] = clf.predict_proba(x[test])[:, 1]
    return prob


def compare_gaits(
    real: AngleSeries,
    synth: AngleSeries | Sequence[AngleSeries],
    *,
    window_s: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> dict[str, Any]:
    """Real vs synthesized gait: stride frequency, amplitude, higher-order statistics, fidelity AUC.

    Returns
    -------
    dict
        ``stride_hz_real``, ``stride_hz_synth`` (mean over synthesized series), ``stride_error_hz``
        (absolute); ``std_ratio`` (per joint, synthesized angle std / real); ``velocity_kurtosis_real``,
        ``velocity_kurtosis_synth`` (per joint) and ``velocity_kurtosis_error`` (mean absolute
        difference); ``fidelity_auc`` (NaN when the series are too short for two blocks of windows).
    """
    synth_l = _as_list(synth)
    f_real = stride_frequency(real).frequency_hz
    f_synth = float(np.mean([stride_frequency(s).frequency_hz for s in synth_l]))
    h_real = higher_order_stats(real)
    k_synth = np.mean([np.asarray(higher_order_stats(s)["velocity_kurtosis"]) for s in synth_l], axis=0)
    std_synth = np.mean([s.values.std(axis=0) for s in synth_l], axis=0)
    try:
        auc = fidelity_auc(real, synth_l, window_s=window_s, rng=rng)
    except SequenceTooShortError as exc:
        logger.info("compare_gaits: no fidelity AUC (%s)", exc)
        auc = float("nan")
    k_real = np.asarray(h_real["velocity_kurtosis"])
    return {
        "joint_names": list(real.joint_names),
        "stride_hz_real": f_real,
        "stride_hz_synth": f_synth,
        "stride_error_hz": abs(f_synth - f_real),
        "std_ratio": (std_synth / real.values.std(axis=0)).tolist(),
        "velocity_kurtosis_real": k_real.tolist(),
        "velocity_kurtosis_synth": k_synth.tolist(),
        "velocity_kurtosis_error": float(np.mean(np.abs(k_synth - k_real))),
        "fidelity_auc": auc,
    }
