"""Gait models: fit on an AngleSeries, simulate new ones, score, save and load.

``MODEL_KINDS`` maps the command line's ``--model`` names to factories; other model modules may add
their kinds to it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ._ar import ARModel
from ._base import GaitModel, load
from ._densities import GaussianDensity, HistogramDensity, KDEDensity
from ._dynamic_ica import DynamicICA
from ._ica import ICAResult, fit_ica
from ._input import GaussianInput, ICAInput
from ._linear import longest_finite_run
from ._particle import ParticleLDS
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
]

#: The AR configuration that keeps real gaits periodic (docs/models.md, scripts/bench_models.py): order
#: chosen by held-out 1/5/15-step prediction up to 8, light ridge, spectral radius at most 0.999.
GAIT_AR: dict[str, Any] = {"order": "auto", "order_criterion": "holdout", "max_order": 8, "ridge": 1e-3,
                           "max_radius": 0.999}

#: ``--model`` name -> factory taking the model's keywords (``order`` at least). Extend, don't replace.
MODEL_KINDS: dict[str, Callable[..., GaitModel]] = {
    "ar-ica": lambda **kw: ARModel(**{**GAIT_AR, **kw}, input="ica"),
    "ar-gauss": lambda **kw: ARModel(**{**GAIT_AR, **kw}, input="gaussian"),
    "lds": lambda **kw: SubspaceLDS(**kw, input="gaussian"),
    "lds-ica": lambda **kw: SubspaceLDS(**kw, input="ica"),
    "dynica": lambda **kw: DynamicICA(**{**GAIT_AR, **kw}),
    "particle": lambda **kw: ParticleLDS(**{("n_states" if k == "order" else k): v for k, v in kw.items()}),
}


def make_model(kind: str, **kwargs: Any) -> GaitModel:
    """A new, unfitted model of ``kind`` (a key of :data:`MODEL_KINDS`)."""
    try:
        factory = MODEL_KINDS[kind]
    except KeyError:
        raise ValueError(f"unknown model kind {kind!r}; known kinds: {sorted(MODEL_KINDS)}") from None
    return factory(**kwargs)


__all__.append("make_model")
