"""Gait models: fit on an AngleSeries, simulate new ones, score, save and load.

``MODEL_KINDS`` maps the command line's ``--model`` names to :class:`ModelKind` entries (the class and
its keywords); it is the one registry, which :func:`load` reads too. Other modules may add kinds to it.
"""

from __future__ import annotations

from .._runs import longest_finite_run
from ._ar import ARModel
from ._ar_ml import ARMLModel, fit_many, innovation_loglik  # ar-ml, docs/ar_ml.md
from ._base import GaitModel, load
from ._bounded import UnboundedModelError  # SubspaceLDS(max_sd_ratio=...), docs/synthesis.md
from ._densities import GaussianDensity, HistogramDensity, KDEDensity
from ._dynamic_ica import DynamicICA
from ._gaps import GAP_MODES, FitAngles, prepare_angles
from ._ica import ICAResult, fit_ica
from ._input import GaussianInput, ICAInput
from ._mixture import MixtureDensity, MixtureInput  # ar-ml
from ._particle import ParticleLDS
from ._phase import PhaseARModel  # phase-ar, docs/ar_ml.md
from ._phase_osc import PhaseOscillatorModel  # phase-osc, docs/synthesis.md
from ._registry import GAIT_AR, MODEL_KINDS, ModelKind, make_model
from ._subspace import SubspaceLDS

__all__ = [
    "GaitModel",
    "load",
    "ARModel",
    "SubspaceLDS",
    "GaussianInput",
    "ICAInput",
    "HistogramDensity",
    "KDEDensity",
    "GaussianDensity",
    "ICAResult",
    "fit_ica",
    "MODEL_KINDS",
    "GAIT_AR",
    "longest_finite_run",
    "DynamicICA",
    "ParticleLDS",
    "ModelKind",
    "make_model",
    "prepare_angles",
    "FitAngles",
    "GAP_MODES",
    # -- ar-ml / phase-ar
    "ARMLModel",
    "fit_many",
    "innovation_loglik",
    "MixtureDensity",
    "MixtureInput",
    "PhaseARModel",
    # -- phase-osc, bounded LDS
    "PhaseOscillatorModel",
    "UnboundedModelError",
]
