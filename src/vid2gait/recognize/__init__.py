"""Gait recognition by the distance between fitted gait models.

Distances between the linear models of :mod:`vid2gait.models` (Martin distance and subspace angles of
their observability subspaces, a Binet-Cauchy kernel, the distance of their input densities with ICA
sources matched up to permutation and sign, and their combination), :class:`GaitClassifier`
(nearest gallery gaits), the no-dynamics :class:`BaselineClassifier`, and a batch's distance matrix as
CSV, PNG and HTML (``docs/recognize.md``).
"""

from __future__ import annotations

from ._baseline import SPECTRUM_BANDS_HZ, BaselineClassifier, gait_features
from ._classifier import GaitClassifier
from ._distances import (
    BC_DECAY,
    HORIZON,
    binet_cauchy_kernel,
    input_distance,
    martin_distance,
    mean_distance,
    subspace_angles,
)
from ._matrix import COMBINED_WEIGHTS, METRICS, DistanceOptions, distance_matrix
from ._prepare import FPS, RECOGNITION_PARAMS, fit_gait_model, prepare_series, read_gait
from ._report import BatchDistances, batch_distances, plot_matrix, write_matrix_csv
from ._views import LinearView, common_joints, linear_view

__all__ = [
    "subspace_angles", "martin_distance", "binet_cauchy_kernel", "input_distance", "mean_distance",
    "distance_matrix", "DistanceOptions", "METRICS", "COMBINED_WEIGHTS", "HORIZON", "BC_DECAY",
    "GaitClassifier", "BaselineClassifier", "gait_features", "SPECTRUM_BANDS_HZ",
    "LinearView", "linear_view", "common_joints",
    "FPS", "RECOGNITION_PARAMS", "prepare_series", "fit_gait_model", "read_gait",
    "BatchDistances", "batch_distances", "plot_matrix", "write_matrix_csv",
]
