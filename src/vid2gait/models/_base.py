"""Shared machinery of the gait models: the scikit-learn contract and JSON + NPZ persistence."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .._files import atomic_replace_dir
from .._jsonutil import to_jsonable
from ..errors import ModelFormatError, NonFiniteError, NotFittedError, SequenceTooShortError
from ..series import AngleSeries

__all__ = ["GaitModel", "load", "as_series_list", "check_series"]

def as_series_list(series: AngleSeries | Sequence[AngleSeries]) -> list[AngleSeries]:
    """One series or several (same joints and fps) as a list."""
    out = [series] if isinstance(series, AngleSeries) else list(series)
    if not out:
        raise ValueError("fit needs at least one AngleSeries; got none")
    for s in out[1:]:
        if s.joint_names != out[0].joint_names:
            raise ValueError(
                f"all series must have the same joints; got {list(out[0].joint_names)} and "
                f"{list(s.joint_names)}"
            )
        if abs(s.fps - out[0].fps) > 1e-6:
            raise ValueError(f"all series must have the same fps; got {out[0].fps:g} and {s.fps:g}")
    return out


def check_series(series: AngleSeries, *, min_frames: int, who: str) -> np.ndarray:
    """Validate one series for fitting; return its values.

    Raises ``NonFiniteError`` naming the first NaN, ``SequenceTooShortError`` with both numbers, and
    ``ValueError`` for a constant joint (singular covariance).
    """
    v = series.values
    if np.isnan(v).any():
        t, j = np.argwhere(np.isnan(v))[0]
        raise NonFiniteError(
            f"angles contain {int(np.isnan(v).sum())} NaN values (first: frame {series.start_frame + t}, "
            f"{series.joint_names[j]!r}); fill or trim them"
        )
    if series.n_frames < min_frames:
        raise SequenceTooShortError(
            f"{who} on {series.n_joints} joints needs at least {min_frames} frames; got {series.n_frames}"
        )
    std = v.std(axis=0)
    const = [series.joint_names[j] for j in np.flatnonzero(std < 1e-9)]
    if const:
        raise ValueError(
            f"{who}: joints {const} are constant (zero variance), so the covariance is singular; "
            f"drop them with series.select(...)"
        )
    return v


class GaitModel:
    """Base class: ``fit(series) -> self``, ``simulate(n_frames, *, rng)``, ``score(series)``, save/load.

    Subclasses set ``kind`` and ``format_version``, implement ``fit``, ``simulate`` and ``score``, and
    describe their state by ``_get_state() -> (params: dict, arrays: dict)`` and
    ``_set_state(params, arrays)``. Hyperparameters are the ``__init__`` keywords (``get_params``).
    """

    kind: ClassVar[str] = "base"
    format_version: ClassVar[int] = 1
    _fitted_attr: ClassVar[str] = "A_"
    initial_: np.ndarray  # the frames a synthesis continues by default (set by a model that simulates so)

    # -- scikit-learn style parameters
    def get_params(self) -> dict[str, Any]:
        """The hyperparameters given to ``__init__``."""
        import inspect

        sig = inspect.signature(type(self).__init__)
        return {k: getattr(self, k) for k in sig.parameters if k != "self"}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def _check_fitted(self) -> None:
        if not hasattr(self, self._fitted_attr):
            raise NotFittedError(
                f"this {type(self).__name__} is not fitted yet; call fit(series) before using it"
            )

    def _simulation_start(self, n_frames: int, initial: np.ndarray | AngleSeries | None
                          ) -> tuple[int, np.ndarray]:
        """``simulate``'s checked arguments: the frame count (at least 1) and the frames it continues
        (``initial`` as an array, default the fitted ``initial_``); each model checks their shape."""
        self._check_fitted()
        n_frames = int(n_frames)
        if n_frames < 1:
            raise ValueError(f"simulate needs n_frames >= 1; got {n_frames}")
        init = self.initial_ if initial is None else np.asarray(
            initial.values if isinstance(initial, AngleSeries) else initial, dtype=float)
        return n_frames, init

    # -- the model contract (every subclass implements these)
    def fit(self, *args: Any, **kwargs: Any) -> GaitModel:
        """``fit(series, *, rng=None)``: fit on one series or several; return ``self``."""
        raise NotImplementedError

    def simulate(self, *args: Any, **kwargs: Any) -> AngleSeries:
        """``simulate(n_frames, *, rng=None)``: a new series of ``n_frames`` frames from the model."""
        raise NotImplementedError

    def score(self, *args: Any, **kwargs: Any) -> dict[str, Any]:
        """Goodness-of-fit figures of the model on ``series``."""
        raise NotImplementedError

    # -- persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        raise NotImplementedError

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        raise NotImplementedError

    def save(self, directory: str | os.PathLike[str]) -> Path:
        """Write ``model.json`` (kind, format version, hyperparameters, metadata) and ``arrays.npz``.

        The directory is written to a temporary sibling and renamed into place, so a failure never
        leaves a half-written model over a finished one.
        """
        self._check_fitted()
        d = Path(directory)
        params, arrays = self._get_state()
        doc = {
            "kind": self.kind,
            "format_version": self.format_version,
            # NaN stays NaN (json writes it, json reads it back): the state must round-trip
            "hyperparameters": to_jsonable(_file_params(self.get_params()), nan_as_null=False),
            "state": to_jsonable(params, nan_as_null=False),
        }
        tmp = d.with_name(f".{d.name}.tmp{os.getpid()}")
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        (tmp / "model.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        np.savez(tmp / "arrays.npz", **arrays)  # type: ignore[arg-type]
        atomic_replace_dir(tmp, d)
        return d


def _file_params(params: dict[str, Any]) -> dict[str, Any]:
    """Hyperparameters as a model file holds them: a Generator or RandomState seed (``random_state``,
    the older ``rng``) is recorded as None, since its state is not a value a file can hold."""
    from ._random import seed_for_file

    return {k: seed_for_file(v) if k in ("random_state", "rng") else v for k, v in params.items()}


def load(directory: str | os.PathLike[str]) -> GaitModel:
    """Load a model written by ``GaitModel.save``.

    Raises
    ------
    ModelFormatError
        If the directory lacks ``model.json``/``arrays.npz``, names an unknown kind, or was written by
        another format version.
    """
    from ._registry import file_kinds, model_class  # the registry imports every model class

    d = Path(directory)
    try:
        doc = json.loads((d / "model.json").read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModelFormatError(f"'{d}' is not a model directory: cannot read model.json ({exc})") from exc
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, and integers past 4300 digits
        raise ModelFormatError(f"'{d / 'model.json'}' is not valid JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise ModelFormatError(f"'{d / 'model.json'}' holds a {type(doc).__name__}; expected a JSON object")
    kind = doc.get("kind")
    cls = model_class(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ModelFormatError(f"model in '{d}' has unknown kind {kind!r}; known kinds: {file_kinds()}")
    if doc.get("format_version") != cls.format_version:
        raise ModelFormatError(
            f"model in '{d}' is {kind!r} format version {doc.get('format_version')!r}; this vid2gait "
            f"reads version {cls.format_version}; refit the model"
        )
    try:
        # the file is opened here: np.load leaves its own handle open when the zip is corrupt
        with open(d / "arrays.npz", "rb") as fh, np.load(fh, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - whatever a corrupt zip or .npy header raises (BadZipFile,
        # NotImplementedError for an unknown compression, tokenize errors ...), the file is unreadable
        raise ModelFormatError(f"model in '{d}' lacks a readable arrays.npz ({type(exc).__name__}: "
                               f"{exc})") from None
    try:
        model = cls(**doc.get("hyperparameters", {}))
        model._set_state(doc.get("state", {}), arrays)
        # two simulated frames use every array: a state that does not fit together fails here, naming
        # the folder, not later in the caller's simulate
        model.simulate(2, rng=0)
    except (TypeError, ValueError, KeyError, IndexError, AttributeError, NotImplementedError,
            ArithmeticError, np.linalg.LinAlgError) as exc:
        raise ModelFormatError(f"model in '{d}' is inconsistent ({type(exc).__name__}: {exc}); its "
                               f"model.json and arrays.npz do not make a {kind!r} model; refit it") from None
    return model
