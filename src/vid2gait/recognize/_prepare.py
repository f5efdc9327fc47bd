"""Series from mocap or tracked video made ready for recognition: one frame rate, observed joints only,
no gaps; and the per-kind model settings used for recognition."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError
from ..models import MODEL_KINDS, GaitModel, longest_finite_run, make_model
from ..series import AngleSeries

__all__ = ["RECOGNITION_PARAMS", "FPS", "prepare_series", "fit_gait_model", "read_gait", "kind_to_fit"]

#: Frame rate every series is resampled to before fitting: model matrices are per frame, so models
#: compare only at one rate; 30 fps is the video rate and keeps the stride's harmonics (< 10 Hz).
FPS = 30.0
#: A joint with fewer finite frames than this fraction is treated as not observed in that series.
MIN_OBSERVED = 0.5
#: A joint whose gaps cut the series' longest gap-free run below this share of its frames is dropped
#: (the gappiest first): tracked far arms, observed in 50-90 % of the frames, otherwise left 12-frame
#: runs of 150-frame tracked walks, too short for AR(3) (bench (e)); below the 0.44-0.45 of the three
#: Bandai takes with a few missing frames, whose joints are kept (the gallery compared on all joints).
MIN_RUN_SHARE = 0.4
#: Model settings for recognition, per kind (overriding the synthesis defaults): one fixed, small
#: order for every gait, so that every model has the same number of principal angles. On the Bandai
#: Namco walks (Martin distance, 60-frame horizon) AR(2) and AR(3) are right on 100 % leave-one-out
#: against 86 % with GAIT_AR's held-out order choice (up to 40 states), and with one gallery walk per
#: style AR(3) on 94 %, AR(2) on 93 % (15-frame horizon); the LDS with 8 states: 98 % leave-one-out.
RECOGNITION_PARAMS: dict[str, dict[str, Any]] = {
    "ar-ica": {"order": 3}, "ar-gauss": {"order": 3}, "dynica": {"order": 3},
    "lds": {"order": 8}, "lds-ica": {"order": 8}, "particle": {"order": 8},
}

#: Model kinds whose dynamics (A, C, mean) do not depend on the input model, and their Gaussian twin.
_SAME_DYNAMICS = {"ar-ica": "ar-gauss", "lds-ica": "lds"}


def kind_to_fit(model: str, distances: Sequence[str]) -> str:
    """The kind to fit for ``distances``: an ICA model's Gaussian twin when none of them looks at the
    input (the same ``A``, ``C`` and mean, since the input model is fitted after the dynamics), which
    is a hundred times faster; else ``model``."""
    return model if "input" in distances else _SAME_DYNAMICS.get(model, model)


def prepare_series(series: AngleSeries, *, fps: float = FPS, joints: Sequence[str] | None = None,
                   name: str = "series") -> AngleSeries:
    """``series`` at ``fps``, on its observed joints (those of ``joints`` if given), longest gap-free run.

    A joint counts as observed when at least :data:`MIN_OBSERVED` of its frames are finite and it is
    not constant; an observed joint whose gaps would cut the run short is dropped too
    (:data:`MIN_RUN_SHARE`). Raises ``InputShapeError`` naming ``name`` when no joint is left.
    """
    s = series.resample(fps)
    keep = [j for j in (joints if joints is not None else s.joint_names) if j in s.joint_names]
    vals = s.select(keep).values if keep else np.zeros((s.n_frames, 0))
    finite = np.isfinite(vals)
    observed = [j for i, j in enumerate(keep)
                if finite[:, i].mean() >= MIN_OBSERVED and np.nanstd(vals[:, i]) > 1e-9]
    if not observed:
        raise InputShapeError(
            f"{name}: no joint is observed in at least {MIN_OBSERVED:.0%} of its frames "
            f"(joints {list(s.joint_names)}{'' if joints is None else f', wanted {list(joints)}'})")
    finite_obs = np.isfinite(s.select(observed).values)
    return longest_finite_run(s.select(_joints_for_a_long_run(observed, finite_obs)))


def _longest_run(finite: np.ndarray) -> int:
    """Length of the longest run of frames where every column is finite."""
    best = cur = 0
    for ok in np.asarray(finite.all(axis=1)).tolist():
        cur = cur + 1 if ok else 0
        best = max(best, cur)
    return best


def _joints_for_a_long_run(joints: list[str], finite: np.ndarray) -> list[str]:
    """``joints`` less the gappy ones whose gaps cut the gap-free run below :data:`MIN_RUN_SHARE` of
    the frames: the gappiest first, as few as reach that share (else the drops giving the longest
    run), keeping one joint at least; joints with no gap are never dropped."""
    n = finite.shape[0]
    gaps = (~finite).sum(axis=0)
    order = [int(j) for j in np.argsort(-gaps, kind="stable") if gaps[j] > 0][: len(joints) - 1]
    best_k, best_run = 0, _longest_run(finite)
    for k in range(1, len(order) + 1):
        if best_run >= MIN_RUN_SHARE * n:
            break
        run = _longest_run(np.delete(finite, order[:k], axis=1))
        if run > best_run:
            best_k, best_run = k, run
    dropped = set(order[:best_k])
    return [j for i, j in enumerate(joints) if i not in dropped]


def fit_gait_model(series: AngleSeries, *, model: str = "ar-ica", params: dict[str, Any] | None = None,
                   rng: np.random.Generator | int | None = 0, name: str = "series") -> GaitModel:
    """A model of kind ``model`` (with :data:`RECOGNITION_PARAMS` unless ``params``) fitted on a
    prepared series; a series too short for it raises ``SequenceTooShortError`` naming ``name``."""
    kw = dict(RECOGNITION_PARAMS.get(model, {})) if params is None else dict(params)
    # -- recognition describes the data, it does not synthesize: no range bound (issue 17, round 4)
    if model in MODEL_KINDS and "max_range_ratio" in MODEL_KINDS[model].defaults:
        kw.setdefault("max_range_ratio", None)
    try:
        return make_model(model, **kw).fit(series, rng=rng)
    except SequenceTooShortError as exc:
        raise SequenceTooShortError(f"{name}: {exc}") from exc


def read_gait(path: str | os.PathLike[str]) -> AngleSeries:
    """An ``angles.csv`` (vid2gait's format) or a mocap file (``.bvh``, ``.amc``) as an AngleSeries."""
    p = Path(path)
    if p.suffix.lower() in (".bvh", ".amc"):
        from ..mocap import load_mocap

        return load_mocap(p, fps=None)
    return AngleSeries.from_csv(p)
