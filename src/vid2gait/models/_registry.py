"""The one registry of model kinds: the command line's ``--model`` names, what each makes, and the class
that :func:`vid2gait.models.load` rebuilds from a model folder's ``kind``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ._ar import ARModel
from ._base import GaitModel
from ._dynamic_ica import DynamicICA
from ._particle import ParticleLDS
from ._subspace import SubspaceLDS

__all__ = ["ModelKind", "MODEL_KINDS", "GAIT_AR", "GAIT_RANGE", "GAIT_RANGE_LDS", "DEFAULT_RANDOM_STATE",
           "make_model", "model_class"]

# -- reproducible fits (issue 17): every kind is made with a fixed random_state unless given one
#: Seed of a model made by a :class:`ModelKind` (or :func:`make_model`) without ``random_state``: the
#: same data then give the same model bit for bit; pass ``random_state=None`` for fresh entropy.
DEFAULT_RANDOM_STATE = 0


def _with_default_seed(cls: type[GaitModel], kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with ``random_state=DEFAULT_RANDOM_STATE`` added where ``cls`` takes that keyword."""
    import inspect

    if "random_state" in kwargs or "random_state" not in inspect.signature(cls.__init__).parameters:
        return kwargs
    return {**kwargs, "random_state": DEFAULT_RANDOM_STATE}
# -- end of reproducible fits

#: The AR configuration that keeps real gaits periodic (docs/models.md, scripts/bench_models.py): order
#: chosen by held-out 1/5/15-step prediction up to 8, light ridge, spectral radius at most 0.999, and
#: the syntheses' stationary reach within the data's range + 45 degrees (``GAIT_RANGE``).
GAIT_AR: dict[str, Any] = {"order": "auto", "order_criterion": "holdout", "max_order": 8, "ridge": 1e-3,
                           "max_radius": 0.999}

# -- every offered kind bounded in the data's range (issue 17, round 4; docs/synthesis.md)
#: ``max_range_ratio`` of every gait kind: the reach (``_bounded.range_ratio``, 4 sd) at most the data's
#: half range + 45 degrees (the evaluation's in-range criterion). The classes default to no bound (a
#: known system's own range is no bound on it: its data span +-3 sd, its syntheses 4); gaits are
#: bounded, and on the short takes that left the range it keeps 600-frame syntheses in it.
GAIT_RANGE: dict[str, Any] = {"max_range_ratio": 1.0}
GAIT_AR.update(GAIT_RANGE)
#: The LDS kinds' bound: a reach of 4.5 sds (0.89 x 4). At 4 ``lds-ica``'s 600-frame syntheses still
#: left CMU 16_55 (46 frames) in one seed of three; at 4.5 that series is refused and no LDS synthesis
#: on the 17 or the 44 series leaves the range, for +0.01 on the held-out gap (docs/synthesis.md).
GAIT_RANGE_LDS: dict[str, Any] = {"max_range_ratio": 0.89}
# -- end of the range bound


@dataclass(frozen=True)
class ModelKind:
    """One ``--model`` name: the class it makes, keywords it defaults and keywords it fixes.

    Calling it makes a new, unfitted model: ``MODEL_KINDS["ar-gauss"](order=4)``. ``order`` is the one
    keyword every kind takes; ``order_keyword`` names the class's own word for it.
    """

    cls: type[GaitModel]
    defaults: Mapping[str, Any] = field(default_factory=dict)
    fixed: Mapping[str, Any] = field(default_factory=dict)
    order_keyword: str = "order"

    def __call__(self, **kwargs: Any) -> GaitModel:
        clash = sorted(set(kwargs) & set(self.fixed))
        if clash:
            raise TypeError(f"{self.cls.__name__} of this kind fixes {clash}; got them as keywords too")
        kw = {(self.order_keyword if k == "order" else k): v for k, v in kwargs.items()}
        return self.cls(**_with_default_seed(self.cls, {**self.defaults, **kw, **self.fixed}))


#: ``--model`` name -> :class:`ModelKind`. Extend, don't replace: a new kind added here is made by
#: :func:`make_model` and loaded by :func:`vid2gait.models.load`.
MODEL_KINDS: dict[str, ModelKind] = {
    "ar-ica": ModelKind(ARModel, GAIT_AR, {"input": "ica"}),
    "ar-gauss": ModelKind(ARModel, GAIT_AR, {"input": "gaussian"}),
    "lds": ModelKind(SubspaceLDS, GAIT_RANGE_LDS, fixed={"input": "gaussian"}),
    "lds-ica": ModelKind(SubspaceLDS, GAIT_RANGE_LDS, fixed={"input": "ica"}),
    "dynica": ModelKind(DynamicICA, GAIT_AR),
    "particle": ModelKind(ParticleLDS, GAIT_RANGE, order_keyword="n_states"),
}

# -- maximum likelihood by torch autograd, and a linear system on the gait's phase (docs/ar_ml.md)
from ._ar_ml import ARMLModel  # noqa: E402
from ._phase import PhaseARModel  # noqa: E402

#: ``ar-ml``'s densities on gaits: the round-4 variance prior and quantile start. The class's defaults
#: (prior 0.3, quantile and scale starts chosen by held-out likelihood) bring its Amari index on known
#: systems level with ar-ica's, but on short real takes they raised the fits' reach (6 takes: 5 higher,
#: CMU 07_01 1.29 -> 4.72, 16_15 0.82 -> 2.69) and the range bound then capped or refused them.
GAIT_ML: dict[str, Any] = {"sigma_prior": 0.1, "density_starts": "quantiles"}
MODEL_KINDS["ar-ml"] = ModelKind(ARMLModel, {**GAIT_AR, **GAIT_ML})
MODEL_KINDS["phase-ar"] = ModelKind(PhaseARModel)

# -- a phase oscillator: phase, rate, amplitude and per-joint offsets as states (docs/synthesis.md)
from ._phase_osc import PhaseOscillatorModel  # noqa: E402

MODEL_KINDS["phase-osc"] = ModelKind(PhaseOscillatorModel)


def make_model(kind: str, **kwargs: Any) -> GaitModel:
    """A new, unfitted model of ``kind`` (a key of :data:`MODEL_KINDS`)."""
    try:
        factory = MODEL_KINDS[kind]
    except KeyError:
        raise ValueError(f"unknown model kind {kind!r}; known kinds: {sorted(MODEL_KINDS)}") from None
    return factory(**kwargs)


def model_class(file_kind: str) -> type[GaitModel] | None:
    """The class whose ``kind`` a model folder records (``'ar'``, ``'lds'`` ...), or None."""
    classes = {k.cls.kind: k.cls for k in MODEL_KINDS.values()}
    return classes.get(file_kind)


def file_kinds() -> list[str]:
    """The ``kind`` values of model folders that :func:`vid2gait.models.load` reads, sorted."""
    return sorted({k.cls.kind for k in MODEL_KINDS.values()})
