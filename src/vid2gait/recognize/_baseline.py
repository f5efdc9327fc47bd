"""The baseline without dynamics: summary statistics of the angles and their spectra, then a
scikit-learn classifier. Every recognition figure is reported beside it (docs/recognize.md)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputShapeError, NotFittedError
from ..series import AngleSeries
from ._classifier import check_labels
from ._prepare import FPS, prepare_series

__all__ = ["gait_features", "BaselineClassifier", "SPECTRUM_BANDS_HZ"]

#: Band edges (Hz) of the spectral features: the stride (0.5-1.5 Hz for walks and runs), its
#: harmonics up to 6 Hz, where the sagittal angles of gait have almost all their power.
SPECTRUM_BANDS_HZ = (0.25, 0.75, 1.25, 1.75, 2.5, 3.5, 4.5, 6.0)


def gait_features(series: AngleSeries, *, joints: Sequence[str] | None = None,
                  features: str = "stats+spectra") -> np.ndarray:
    """Per joint: mean, standard deviation, 10th and 90th percentile (radians), RMS velocity
    (radians per second); with ``'stats+spectra'`` also the share of the joint's variance in each band
    of :data:`SPECTRUM_BANDS_HZ`. No dynamics (order of frames) beyond the spectra.

    Returns
    -------
    ndarray of shape (n_joints * n_features,)
    """
    if features not in ("stats", "stats+spectra"):
        raise ValueError(f"features must be 'stats' or 'stats+spectra'; got {features!r}")
    s = series if joints is None else series.select(joints)
    v = s.values
    vel = np.diff(v, axis=0) * s.fps if v.shape[0] > 1 else np.zeros_like(v)
    cols = [v.mean(axis=0), v.std(axis=0), np.percentile(v, 10, axis=0), np.percentile(v, 90, axis=0),
            np.sqrt(np.mean(vel**2, axis=0))]
    if features == "stats+spectra":
        x = (v - v.mean(axis=0)) * np.hanning(v.shape[0])[:, None]
        power = np.abs(np.fft.rfft(x, axis=0)) ** 2
        freq = np.fft.rfftfreq(v.shape[0], 1.0 / s.fps)
        total = np.maximum(power[1:].sum(axis=0), 1e-300)
        edges = SPECTRUM_BANDS_HZ
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            band = (freq >= lo) & (freq < hi)
            cols.append(power[band].sum(axis=0) / total)
    return np.concatenate(cols)


class BaselineClassifier:
    """Static-statistics gait classifier: :func:`gait_features` of each prepared series, standardised,
    then ``classifier``: ``'knn'`` (k nearest neighbours, Euclidean), ``'logistic'`` (multinomial
    logistic regression) or ``'forest'`` (random forest). Series are prepared as for
    :class:`GaitClassifier` (``fps``, observed joints, longest gap-free run)."""

    def __init__(self, classifier: str = "knn", *, features: str = "stats+spectra", k: int = 1,
                 fps: float = FPS, rng: int | None = 0) -> None:
        self.classifier = classifier
        self.features = features
        self.k = k
        self.fps = fps
        self.rng = rng

    def _estimator(self) -> Any:
        from sklearn.ensemble import RandomForestClassifier
        from sklearn.linear_model import LogisticRegression
        from sklearn.neighbors import KNeighborsClassifier
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        if self.classifier == "knn":
            est: Any = KNeighborsClassifier(n_neighbors=int(self.k))
        elif self.classifier == "logistic":
            est = LogisticRegression(max_iter=2000)
        elif self.classifier == "forest":
            est = RandomForestClassifier(n_estimators=200, random_state=self.rng)
        else:
            raise ValueError(f"classifier must be 'knn', 'logistic' or 'forest'; got {self.classifier!r}")
        return make_pipeline(StandardScaler(), est)

    def _matrix(self, series: Sequence[AngleSeries], joints: Sequence[str] | None) -> np.ndarray:
        rows = []
        for i, s in enumerate(series):
            p = prepare_series(s, fps=self.fps, joints=joints, name=f"series {i}")
            if joints is not None and tuple(p.joint_names) != tuple(joints):
                raise InputShapeError(
                    f"series {i} observes joints {list(p.joint_names)}; the baseline needs every gallery "
                    f"joint {list(joints)}")
            rows.append(gait_features(p, features=self.features))
        return np.array(rows)

    def fit(self, series: Sequence[AngleSeries], labels: Sequence[Any]) -> BaselineClassifier:
        """Features of every series, then the classifier; return ``self``."""
        series = list(series)
        y = check_labels(labels, len(series), who="BaselineClassifier.fit")
        prepared = [prepare_series(s, fps=self.fps, name=f"series {i}") for i, s in enumerate(series)]
        shared = set(prepared[0].joint_names).intersection(*(p.joint_names for p in prepared[1:]))
        self.joints_ = tuple(j for j in prepared[0].joint_names if j in shared)
        if not self.joints_:
            raise InputShapeError("the gallery series share no observed joint")
        self.estimator_ = self._estimator().fit(self._matrix(series, self.joints_), y)
        self.classes_ = self.estimator_.classes_
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "estimator_"):
            raise NotFittedError("this BaselineClassifier is not fitted yet; call fit(series, labels) first")

    def predict(self, series: Sequence[AngleSeries]) -> np.ndarray:
        """Predicted label of each series."""
        self._check_fitted()
        return self.estimator_.predict(self._matrix(list(series), self.joints_))

    def predict_proba(self, series: Sequence[AngleSeries]) -> np.ndarray:
        """Class probabilities (columns ``classes_``)."""
        self._check_fitted()
        return self.estimator_.predict_proba(self._matrix(list(series), self.joints_))

    def score(self, series: Sequence[AngleSeries], labels: Sequence[Any]) -> float:
        """Fraction of ``series`` labelled correctly."""
        return float(np.mean(self.predict(series) == np.asarray(labels)))
