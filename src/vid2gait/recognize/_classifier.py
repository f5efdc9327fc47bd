"""`GaitClassifier`: k-nearest-neighbour gait recognition by the distance between fitted models."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputShapeError, NotFittedError
from ..models import GaitModel
from ..series import AngleSeries
from ._matrix import (
    COMBINED_WEIGHTS,
    METRICS,
    DistanceOptions,
    PreparedModels,
    combine,
    component_matrices,
    median_scales,
    prepare_models,
    prepared_matrices,
)
from ._prepare import FPS, RECOGNITION_PARAMS, fit_gait_model, kind_to_fit, prepare_series
from ._views import LinearView, linear_view

__all__ = ["GaitClassifier", "check_labels"]


def check_labels(labels: Sequence[Any], n: int, *, who: str) -> np.ndarray:
    """Labels as an array of ``n`` entries with at least two classes (else a clear ``ValueError``)."""
    y = np.asarray(labels)
    if y.ndim != 1 or y.shape[0] != n:
        raise ValueError(f"{who} needs one label per series: {n} series, {y.size} labels")
    if n == 0:
        raise ValueError(f"{who} needs at least two series of two classes; got none")
    if np.unique(y).size < 2:
        raise ValueError(f"{who} needs at least two classes to tell apart; all {n} labels are {str(y[0])!r}")
    return y


class GaitClassifier:
    """Label gaits by their nearest gallery gaits under a distance between fitted linear models.

    Each series is resampled to ``fps``, cut to its observed joints and its longest gap-free run,
    and fitted with a ``model`` of fixed order (:data:`RECOGNITION_PARAMS`); probes are compared with
    the gallery on the joints both observe.

    Parameters
    ----------
    model : str, default 'ar-ica'
        A key of ``vid2gait.models.MODEL_KINDS`` with a linear view (not 'particle' for speed reasons
        only: it works, slowly).
    distance : str, default 'martin'
        One of :data:`METRICS`.
    k : int, default 1
        Neighbours that vote.
    fps : float, default :data:`FPS`
    model_params : dict, optional
        Keywords for the model (default ``RECOGNITION_PARAMS[model]``).
    options : DistanceOptions, optional
        Horizon, decay and the combined distance's weights.
    rng : int, Generator or None, default 0
        Seeds the ICA of every fit (the same seed for each, so a series always gives one model).

    Attributes
    ----------
    classes_ : ndarray
        Sorted distinct labels.
    labels_ : ndarray of shape (n_gallery,)
    models_ : list of GaitModel
        The gallery's models. For a distance that ignores the input (all but ``'input'`` and
        ``'combined'``), ``'ar-ica'`` and ``'lds-ica'`` are fitted as their Gaussian twins
        (``'ar-gauss'``, ``'lds'``): the same dynamics, without the ICA.
    joints_ : tuple of str
        Joints observed in every gallery series.
    scales_ : dict
        Per-component scales of ``'combined'`` (medians over the gallery's pairs).
    """

    def __init__(self, model: str = "ar-ica", distance: str = "martin", k: int = 1, *, fps: float = FPS,
                 model_params: dict[str, Any] | None = None, options: DistanceOptions | None = None,
                 rng: np.random.Generator | int | None = 0) -> None:
        self.model = model
        self.distance = distance
        self.k = k
        self.fps = fps
        self.model_params = model_params
        self.options = options
        self.rng = rng

    def _opts(self) -> DistanceOptions:
        return self.options if self.options is not None else DistanceOptions()

    def _fit_kind(self) -> str:
        """The kind fitted: an ICA model's Gaussian twin when the distance ignores the input (same
        ``A``, ``C`` and mean, since the input model is fitted after the dynamics), a hundred times
        faster."""
        return kind_to_fit(self.model, self._names())

    def _names(self) -> list[str]:
        if self.distance == "combined":
            return list(self._opts().weights or COMBINED_WEIGHTS)
        return [self.distance]

    # ------------------------------------------------------------------ fitting
    def fit_models(self, series: Sequence[AngleSeries], *, joints: Sequence[str] | None = None
                   ) -> list[GaitModel]:
        """One fitted model per series (prepared as the gallery's), in order."""
        out = []
        for i, s in enumerate(series):
            name = str(s.meta.get("name", f"series {i}")) if isinstance(s, AngleSeries) else f"series {i}"
            if not isinstance(s, AngleSeries):
                raise TypeError(f"{name}: expected an AngleSeries; got {type(s).__name__}")
            p = prepare_series(s, fps=self.fps, joints=joints, name=name)
            params = self.model_params
            if params is None:
                params = RECOGNITION_PARAMS.get(self.model, {})
            out.append(fit_gait_model(p, model=self._fit_kind(), params=params, rng=self.rng, name=name))
        return out

    def fit(self, series: Sequence[AngleSeries], labels: Sequence[Any]) -> GaitClassifier:
        """Fit one model per gallery series and remember its label; return ``self``.

        Raises
        ------
        ValueError
            For an unknown distance, ``k`` < 1, a label count that differs from the series count, or
            a gallery with one class.
        SequenceTooShortError
            If a series is too short for its model (the series is named).
        """
        if self.distance not in METRICS:
            raise ValueError(f"GaitClassifier distance must be one of {list(METRICS)}; got {self.distance!r}")
        if int(self.k) < 1:
            raise ValueError(f"GaitClassifier k must be >= 1; got {self.k!r}")
        series = list(series)
        y = check_labels(labels, len(series), who="GaitClassifier.fit")
        models = self.fit_models(series)
        views = [linear_view(m) for m in models]
        shared = set(views[0].joint_names).intersection(*(v.joint_names for v in views[1:]))
        self.joints_ = tuple(j for j in views[0].joint_names if j in shared)
        if not self.joints_:
            raise InputShapeError("the gallery series share no observed joint; give series that observe "
                                  "at least one joint in common")
        self.models_ = models
        self.labels_ = y
        self.classes_ = np.unique(y)
        comps = component_matrices(views, names=self._names(), options=self._opts())
        self.scales_ = median_scales(comps) if self.distance == "combined" else {}
        self._gallery_matrix = self._combine(comps)
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "models_"):
            raise NotFittedError("this GaitClassifier is not fitted yet; call fit(series, labels) first")

    def _combine(self, comps: Mapping[str, np.ndarray]) -> np.ndarray:
        if self.distance != "combined":
            return comps[self.distance]
        return combine(comps, dict(self._opts().weights or COMBINED_WEIGHTS), self.scales_)

    # ------------------------------------------------------------------ distances
    def _as_views(self, items: Sequence[AngleSeries | GaitModel | LinearView]) -> list[LinearView]:
        models = [it if isinstance(it, GaitModel | LinearView) else None for it in items]
        todo = [i for i, m in enumerate(models) if m is None]
        fitted = self.fit_models([items[i] for i in todo], joints=self.joints_)  # type: ignore[misc]
        for i, m in zip(todo, fitted, strict=True):
            models[i] = m
        return [linear_view(m) for m in models]  # type: ignore[arg-type]

    def _prepared_gallery(self, joints: tuple[str, ...]) -> PreparedModels:
        """The gallery observed on ``joints``, prepared once per joint set and kept."""
        cache = self.__dict__.setdefault("_gallery_cache", {})
        if joints not in cache:
            views = [linear_view(m).select(joints) for m in self.models_]
            cache[joints] = prepare_models(views, names=self._names(), options=self._opts())
        return cache[joints]

    def distances(self, items: Sequence[AngleSeries | GaitModel | LinearView]) -> np.ndarray:
        """Distances of probes (series, or models fitted at ``fps``) to every gallery model,
        shape (n_probes, n_gallery). Each probe is compared on the gallery joints it observes."""
        self._check_fitted()
        out = np.empty((len(items), len(self.models_)))
        for i, v in enumerate(self._as_views(items)):
            joints = tuple(j for j in self.joints_ if j in v.joint_names)
            if not joints:
                raise InputShapeError(f"probe {i} observes none of the gallery joints {list(self.joints_)}; "
                                      f"it observes {list(v.joint_names)}")
            if abs(v.fps - self.fps) > 1e-6 * self.fps:
                raise ValueError(f"probe {i} is a model at {v.fps:g} fps; the gallery's are at {self.fps:g}")
            probe = prepare_models([v.select(joints)], names=self._names(), options=self._opts())
            out[i] = self._combine(prepared_matrices(probe, self._prepared_gallery(joints)))[0]
        return out

    def distance_matrix(self, models: Sequence[AngleSeries | GaitModel | LinearView] | None = None
                        ) -> np.ndarray:
        """Square matrix of this classifier's distance between ``models`` (series are fitted first);
        ``None``: the gallery's own matrix."""
        self._check_fitted()
        if models is None:
            return self._gallery_matrix.copy()
        views = self._as_views(list(models))
        return self._combine(component_matrices(views, names=self._names(), options=self._opts()))

    # ------------------------------------------------------------------ scikit-learn interface
    def kneighbors(self, series: Sequence[AngleSeries | GaitModel], n_neighbors: int | None = None, *,
                   return_distance: bool = True) -> Any:
        """Indices (and distances) of the ``n_neighbors`` (default ``k``) nearest gallery gaits,
        nearest first, each of shape (n_probes, n_neighbors)."""
        self._check_fitted()
        n = int(self.k if n_neighbors is None else n_neighbors)
        if not 1 <= n <= len(self.models_):
            raise ValueError(f"n_neighbors must be in 1..{len(self.models_)} (gallery size); got {n}")
        d = self.distances(list(series))
        idx = np.argsort(d, axis=1, kind="stable")[:, :n]
        return (np.take_along_axis(d, idx, axis=1), idx) if return_distance else idx

    def predict_proba(self, series: Sequence[AngleSeries | GaitModel]) -> np.ndarray:
        """Vote shares of the ``k`` nearest gallery gaits per class (columns ``classes_``); with
        ``k = 1`` one-hot. A neighbour's vote is weighted 1 + 1e-9 / (1 + rank) so ties go nearest."""
        self._check_fitted()
        dist, idx = self.kneighbors(series)
        votes = np.zeros((idx.shape[0], self.classes_.size))
        cls = np.searchsorted(self.classes_, self.labels_)
        for r in range(idx.shape[1]):
            np.add.at(votes, (np.arange(idx.shape[0]), cls[idx[:, r]]), 1.0 + 1e-9 / (1 + r))
        return votes / votes.sum(axis=1, keepdims=True)

    def predict(self, series: Sequence[AngleSeries | GaitModel]) -> np.ndarray:
        """The majority label among the ``k`` nearest gallery gaits (ties: the nearer)."""
        proba = self.predict_proba(series)
        return self.classes_[np.argmax(proba, axis=1)]

    def score(self, series: Sequence[AngleSeries | GaitModel], labels: Sequence[Any]) -> float:
        """Fraction of ``series`` labelled correctly."""
        return float(np.mean(self.predict(series) == np.asarray(labels)))
