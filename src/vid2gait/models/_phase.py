"""`PhaseARModel` (``phase-ar``): a linear system on the gait's phase, beyond the linear models.

``y(t) = M(phi(t)) + d(t)``: a periodic mean cycle ``M`` (a Fourier series in the stride phase, phase
advanced by the estimated stride frequency; ``_phase_cycle``) plus a linear model of the deviations
``d`` (an AR model with non-Gaussian input, ``ar-ica`` by default, ``ar-ml`` or ``ar-gauss`` on
request). A synthesis keeps the stride frequency and the phase relations between joints by
construction: they are the cycle's; the deviations add the stride-to-stride variation. Figures:
docs/ar_ml.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..series import AngleSeries
from ._ar import ARModel
from ._base import GaitModel, as_series_list, check_series
from ._phase_cycle import Cycle, fit_cycle, phase_offset

__all__ = ["PhaseARModel", "DEVIATION_KINDS"]

#: The deviation models offered (``--model`` names of the registry).
DEVIATION_KINDS = ("ar-ica", "ar-ml", "ar-gauss")

#: The frames a synthesis continues from span this fraction of a stride (at least the deviation
#: model's order): enough to tell the phase (one frame of a hip angle fits two phases of the cycle).
INIT_STRIDE_FRACTION = 0.5


class PhaseARModel(GaitModel):
    """Mean gait cycle in the stride phase plus an AR model (non-Gaussian input) of the deviations.

    Parameters
    ----------
    n_harmonics : int, default 4
        Harmonics of the cycle (a walk's knee has clear power up to the 3rd-4th harmonic of the stride).
    deviation : {'ar-ica', 'ar-ml', 'ar-gauss'}, default 'ar-ica'
        The model kind of the deviations (registry defaults: order by held-out prediction, radius at
        most 0.999).
    order : int or 'auto', default 'auto'
        The deviation model's order.
    random_state : int or None
        Seeds the deviation model's fit (its ICA restarts); ``fit(..., rng=...)`` overrides it.

    Attributes
    ----------
    cycle_ : Cycle
        ``frequency_hz``, ``coef`` (2H+1, n_joints), training ``offsets``, ``explained`` variance.
    deviation_ : ARModel
        The fitted deviation model (on ``y - M(phi)``).
    initial_ : ndarray of shape (k, n_joints)
        First frames of the first training series: where ``simulate`` starts by default.
    """

    kind = "phase-ar"
    format_version = 1
    _fitted_attr = "cycle_"
    deviation_: ARModel

    def __init__(self, n_harmonics: int = 4, *, deviation: str = "ar-ica", order: int | str = "auto",
                 random_state: int | None = None) -> None:
        self.n_harmonics = n_harmonics
        self.deviation = deviation
        self.order = order
        self.random_state = random_state

    def _check_params(self) -> None:
        if not (isinstance(self.n_harmonics, int | np.integer) and self.n_harmonics >= 1):
            raise ValueError(f"PhaseARModel n_harmonics must be a positive int; got {self.n_harmonics!r}")
        if self.deviation not in DEVIATION_KINDS:
            raise ValueError(
                f"PhaseARModel deviation must be one of {DEVIATION_KINDS}; got {self.deviation!r}")

    def _fixed_rate_cycle(self, series: AngleSeries | Sequence[AngleSeries]
                          ) -> tuple[list[AngleSeries], list[np.ndarray], Cycle]:
        """The first step of every phase model's fit: the parameters and series checked, and the mean
        cycle fitted at a fixed rate (the stride frequency of the longest series)."""
        from ..evaluate import stride_frequency

        self._check_params()
        items = as_series_list(series)
        values = [check_series(s, min_frames=8, who=type(self).__name__) for s in items]
        longest = max(items, key=lambda s: s.n_frames)
        cycle = fit_cycle(values, items[0].fps, stride_frequency(longest).frequency_hz,
                          n_harmonics=int(self.n_harmonics))
        return items, values, cycle

    def fit(self, series: AngleSeries | Sequence[AngleSeries], *,
            rng: np.random.Generator | int | None = None) -> PhaseARModel:
        """Fit the cycle (frequency, offsets, harmonics), then the deviation model on what it leaves.

        Raises
        ------
        SequenceTooShortError
            If the longest series is shorter than one stride, or the deviations too short for their model.
        NonFiniteError, ValueError
            NaN angles, a constant joint, a bad parameter.
        """
        from ._registry import make_model

        items, values, cycle = self._fixed_rate_cycle(series)
        devs = [s.with_values(v - cycle.mean_at(cycle.phases(v.shape[0], o)))
                for s, v, o in zip(items, values, cycle.offsets)]
        dev = make_model(self.deviation, order=self.order, max_range_ratio=None)  # the cycle bounds it
        if not isinstance(dev, ARModel):  # every DEVIATION_KINDS entry makes one; a registry change may not
            raise TypeError(f"deviation kind {self.deviation!r} made a {type(dev).__name__}, not an ARModel")
        dev.fit(devs if len(devs) > 1 else devs[0], rng=self.random_state if rng is None else rng)
        self.cycle_ = cycle
        self.deviation_ = dev
        k = max(len(dev.initial_), int(np.ceil(INIT_STRIDE_FRACTION * cycle.fps / cycle.frequency_hz)))
        self.initial_ = np.array(items[0].values[:min(k, items[0].n_frames)])
        self.fps_ = items[0].fps
        self.joint_names_ = items[0].joint_names
        return self

    # ------------------------------------------------------------------ fitted views
    @property
    def frequency_hz_(self) -> float:
        self._check_fitted()
        return self.cycle_.frequency_hz

    @property
    def spectral_radius_(self) -> float:
        """Of the deviation model (the cycle itself neither grows nor decays)."""
        return float(self.deviation_.spectral_radius_)

    def phase_of(self, values: np.ndarray) -> float:
        """Phase offset (radians) of the first row of ``values`` (n, n_joints) on the mean cycle."""
        self._check_fitted()
        return phase_offset(np.asarray(values, dtype=float), self.cycle_.coef, self.cycle_.omega)

    def _deviations(self, series: AngleSeries) -> tuple[AngleSeries, np.ndarray]:
        if tuple(series.joint_names) != tuple(self.joint_names_):
            raise ValueError(f"series joints {list(series.joint_names)} differ from the model's "
                             f"{list(self.joint_names_)}")
        mean = self.cycle_.mean_at(self.cycle_.phases(series.n_frames, self.phase_of(series.values)))
        return series.with_values(series.values - mean), mean

    # ------------------------------------------------------------------ use
    def simulate(self, n_frames: int, *, rng: np.random.Generator | int | None = None,
                 initial: np.ndarray | AngleSeries | None = None) -> AngleSeries:
        """Synthesize ``n_frames`` frames continuing ``initial`` (default ``initial_``; the output
        begins with it): its phase on the cycle, then the cycle plus simulated deviations."""
        n_frames, init = self._simulation_start(n_frames, initial)
        if init.shape != self.initial_.shape:
            raise ValueError(
                f"initial must have shape {self.initial_.shape} (frames, n_joints); got {init.shape}")
        k, p = init.shape[0], len(self.deviation_.initial_)
        mean = self.cycle_.mean_at(self.cycle_.phases(max(n_frames, k), self.phase_of(init)))
        d_init = init - mean[:k]
        n_dev = max(n_frames, k) - (k - p)
        d = self.deviation_.simulate(n_dev, rng=rng, initial=d_init[k - p:]).values
        y = np.vstack([d_init[:k - p], d])[:n_frames] + mean[:n_frames]
        y[:min(k, n_frames)] = init[:min(k, n_frames)]
        return AngleSeries(values=y, fps=self.fps_, joint_names=self.joint_names_)

    def predict(self, series: AngleSeries, *, k: int = 1) -> np.ndarray:
        """k-step-ahead predictions (radians; NaN where the deviation model has no full past): the
        series' phase on the cycle, the deviation model's predictions of what the cycle leaves."""
        self._check_fitted()
        dev, mean = self._deviations(series)
        return np.asarray(self.deviation_.predict(dev, k=k)) + mean

    def score(self, series: AngleSeries, *, ks: Sequence[int] = (1, 5, 15)) -> dict[str, Any]:
        """The deviation model's scores on the series' deviations from the cycle (the cycle cancels in
        every prediction error, so ``residual_rms_deg`` and ``prediction_rms_deg`` are the series')."""
        self._check_fitted()
        return dict(self.deviation_.score(self._deviations(series)[0], ks=ks))

    def summary(self) -> dict[str, Any]:
        self._check_fitted()
        return {"kind": self.kind, "frequency_hz": self.cycle_.frequency_hz,
                "n_harmonics": self.n_harmonics, "cycle_explained": self.cycle_.explained,
                "spectral_radius": self.spectral_radius_,
                "stable": bool(self.spectral_radius_ < 1), "order": self.deviation_.summary().get("order"),
                "deviation": self.deviation_.summary()}

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        dp, da = self.deviation_._get_state()
        params = {"frequency_hz": self.cycle_.frequency_hz, "fps": self.fps_,
                  "offsets": list(self.cycle_.offsets), "explained": self.cycle_.explained,
                  "joint_names": list(self.joint_names_),
                  "deviation_kind": self.deviation_.kind, "deviation_hyper": self.deviation_.get_params(),
                  "deviation_state": dp}
        arrays = {"coef": self.cycle_.coef, "initial": self.initial_,
                  **{f"dev_{k}": v for k, v in da.items()}}
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from ._registry import model_class

        cls = model_class(params["deviation_kind"])
        if cls is None or not issubclass(cls, ARModel):
            raise ValueError(f"unknown deviation model kind {params['deviation_kind']!r}")
        dev = cls(**params["deviation_hyper"])
        dev._set_state(params["deviation_state"],
                       {k[4:]: v for k, v in arrays.items() if k.startswith("dev_")})
        self.deviation_ = dev
        self.fps_ = float(params["fps"])
        self.joint_names_ = tuple(params["joint_names"])
        self.initial_ = arrays["initial"]
        self.cycle_ = Cycle(frequency_hz=float(params["frequency_hz"]), fps=self.fps_,
                            coef=arrays["coef"], offsets=tuple(float(o) for o in params["offsets"]),
                            explained=float(params["explained"]))
