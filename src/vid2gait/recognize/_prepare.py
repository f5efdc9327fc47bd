"""Series from mocap or tracked video made ready for recognition: one frame rate, observed joints only,
no gaps; and the per-kind model settings used for recognition."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputShapeError, SequenceTooShortError
from ..models import GaitModel, longest_finite_run, make_model
from ..series import AngleSeries

__all__ = ["RECOGNITION_PARAMS", "FPS", "prepare_series", "fit_gait_model", "read_gait"]

#: Frame rate every series is resampled to before fitting: model matrices are per frame, so models
#: compare only at one rate; 30 fps is the video rate and keeps the stride's harmonics (< 10 Hz).
FPS = 30.0
#: A joint with fewer finite frames than this fraction is treated as not observed in that series.
MIN_OBSERVED = 0.5
#: Model settings for recognition, per kind (overriding the synthesis defaults): one fixed, small
#: order for every gait, so that every model has the same number of principal angles. AR(2) on the
#: Bandai Namco walks: 100 % leave-one-out with the Martin distance, against 86 % with the held-out
#: order choice of GAIT_AR (up to 40 states); the LDS with 8 states: 98 % (docs/recognize.md).
RECOGNITION_PARAMS: dict[str, dict[str, Any]] = {
    "ar-ica": {"order": 2}, "ar-gauss": {"order": 2}, "dynica": {"order": 2},
    "lds": {"order": 8}, "lds-ica": {"order": 8}, "particle": {"order": 8},
}


def prepare_series(series: AngleSeries, *, fps: float = FPS, joints: Sequence[str] | None = None,
                   name: str = "series") -> AngleSeries:
    """``series`` at ``fps``, on its observed joints (those of ``joints`` if given), longest gap-free run.

    A joint counts as observed when at least :data:`MIN_OBSERVED` of its frames are finite and it is
    not constant. Raises ``InputShapeError`` naming ``name`` when no joint is left.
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
    return longest_finite_run(s.select(observed))


def fit_gait_model(series: AngleSeries, *, model: str = "ar-ica", params: dict[str, Any] | None = None,
                   rng: np.random.Generator | int | None = 0, name: str = "series") -> GaitModel:
    """A model of kind ``model`` (with :data:`RECOGNITION_PARAMS` unless ``params``) fitted on a
    prepared series; a series too short for it raises ``SequenceTooShortError`` naming ``name``."""
    kw = dict(RECOGNITION_PARAMS.get(model, {})) if params is None else dict(params)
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
