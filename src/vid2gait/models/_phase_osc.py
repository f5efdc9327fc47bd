"""`PhaseOscillatorModel` (``phase-osc``): the gait as a phase oscillator whose phase, rate, amplitude
and per-joint phase offsets are states, plus an AR model (non-Gaussian input) of what they leave.

``y_j(t) = c0_j + g(t) (M_j(phi(t) + psi_j(t)) - c0_j) + d_j(t)``: the mean cycle ``M``
(``_phase_cycle``) read at a phase that advances at a wandering rate, ``phi(t+1) = phi(t) + w(t)``
with ``w`` an AR(1) about the stride rate; ``log g`` an AR(1) (the stride's amplitude from stride to
stride); ``psi_j`` an AR(1) about 0 per joint (each joint's lead or lag, pulled back to the common
phase: the coupling); ``d`` the deviation model (``ar-ica`` by default). ``phase-ar`` is the special
case of a fixed rate, ``g = 1`` and ``psi = 0``. Figures: docs/synthesis.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..series import AngleSeries
from ._ar import ARModel
from ._phase import INIT_STRIDE_FRACTION, PhaseARModel
from ._phase_cycle import Cycle, harmonic_basis
from ._phase_track import AR1, cycle_and_slope, joint_offsets, local_gain, rate_from_phase, track_phase

__all__ = ["PhaseOscillatorModel"]

#: Rounds of (track the phase on the cycle, refit the cycle on the tracked phase): the second round
#: moves the cycle's coefficients by under 1 % of the first's change on walks.
TRACK_ROUNDS = 2
#: The rate's variogram is fitted over lags up to this many strides (and a third of the longest
#: series): long enough to see the rate return to its mean, short enough to hold many lags' pairs.
VARIOGRAM_STRIDES = 3
#: A stride's gain is clipped to this range of the mean cycle's amplitude: a window over a stumble or
#: a stop would otherwise give a gain near 0 (log gain unbounded) or one the cycle never had.
GAIN_LIMITS = (0.2, 5.0)


class PhaseOscillatorModel(PhaseARModel):
    """Phase oscillator (phase, rate, amplitude and per-joint phase offsets as AR(1) states) on the mean
    gait cycle, plus an AR model with non-Gaussian input of the deviations.

    Parameters
    ----------
    n_harmonics : int, default 4
        Harmonics of the cycle.
    deviation : {'ar-ica', 'ar-ml', 'ar-gauss'}, default 'ar-ica'
        Kind of the deviation model (registry defaults).
    order : int or 'auto', default 'auto'
        The deviation model's order.
    max_order : int, optional
        Largest order the deviation model's criterion may choose (default: the registry's, 8).
    rate_sd : float, default 0.001
        Prior sd (radians per frame, per frame) of the rate's change in the phase fit: the phase is
        smoothed over about ``(1 / (rate_sd^2 * |M'|^2))^(1/4)`` frames. 0.001 lets the stride time of a
        1-Hz walk at 30 Hz change by about 3 % from one stride to the next.
    gain : bool, default True
        Amplitude modulation: fit and simulate ``g(t)``; False keeps ``g = 1``.
    joint_phase : bool, default True
        Per-joint phase offsets ``psi_j(t)``; False keeps them 0.
    random_state : int or None
        Seeds the deviation model's fit.

    Attributes
    ----------
    cycle_ : Cycle
        Fitted on the tracked phases (``offsets``: each training series' starting phase).
    rate_, log_gain_ : AR1
        The phase rate (radians per frame) and the log amplitude.
    joint_offsets_ : list of AR1
        Per joint (mean 0).
    deviation_ : ARModel
    initial_ : ndarray of shape (k, n_joints)
    """

    kind = "phase-osc"
    format_version = 1

    def __init__(self, n_harmonics: int = 4, *, deviation: str = "ar-ica", order: int | str = "auto",
                 max_order: int | None = None, rate_sd: float = 0.001, gain: bool = True,
                 joint_phase: bool = True, random_state: int | None = None) -> None:
        super().__init__(n_harmonics, deviation=deviation, order=order, random_state=random_state)
        self.max_order = max_order
        self.rate_sd = rate_sd
        self.gain = gain
        self.joint_phase = joint_phase

    def _check_params(self) -> None:
        super()._check_params()
        if not (isinstance(self.rate_sd, float | int) and self.rate_sd > 0):
            raise ValueError(f"PhaseOscillatorModel rate_sd must be a positive number; got {self.rate_sd!r}")

    # ------------------------------------------------------------------ states
    def _states(self, v: np.ndarray, cycle: Cycle, offset: float, weights: np.ndarray
                ) -> dict[str, np.ndarray]:
        """Tracked phase, log gain and joint offsets of one series (each per frame), and the mean path."""
        phi = track_phase(v, cycle.coef, cycle.phases(v.shape[0], offset),
                          smoothing=1.0 / float(self.rate_sd) ** 2, weights=weights)
        c0 = cycle.coef[0]
        m, dm = cycle_and_slope(phi, cycle.coef)
        width = max(3, int(round(2 * np.pi / cycle.omega)))
        g = local_gain(v, m, c0, width) if self.gain else np.ones(v.shape[0])
        g = np.clip(g, *GAIN_LIMITS)
        scaled = c0 + g[:, None] * (m - c0)
        psi = (joint_offsets(v, scaled, g[:, None] * dm, width) if self.joint_phase
               else np.zeros_like(v))
        return {"phase": phi, "log_gain": np.log(g), "psi": psi,
                "mean": self._path(cycle.coef, phi, np.log(g), psi)}

    @staticmethod
    def _path(coef: np.ndarray, phi: np.ndarray, log_gain: np.ndarray, psi: np.ndarray) -> np.ndarray:
        """``c0 + g (M_j(phi + psi_j) - c0)`` per frame and joint."""
        h = (coef.shape[0] - 1) // 2
        c0 = coef[0]
        m = np.column_stack([harmonic_basis(phi + psi[:, j], h) @ coef[:, j] for j in range(coef.shape[1])])
        return np.asarray(c0 + np.exp(log_gain)[:, None] * (m - c0))

    def fit(self, series: AngleSeries | Sequence[AngleSeries], *,
            rng: np.random.Generator | int | None = None) -> PhaseOscillatorModel:
        """Fit the cycle at a fixed rate, track the phase and refit the cycle on it (``TRACK_ROUNDS``),
        read the gain and joint offsets, fit their AR(1)s, then the deviation model.

        Raises
        ------
        SequenceTooShortError
            If the longest series is shorter than two strides, or the deviations too short for their model.
        NonFiniteError, ValueError
            NaN angles, a constant joint, a bad parameter.
        """
        from ._registry import make_model

        items, values, cycle = self._fixed_rate_cycle(series)
        resid = np.vstack([v - cycle.mean_at(cycle.phases(v.shape[0], o))
                           for v, o in zip(values, cycle.offsets)])
        weights = 1.0 / np.maximum(resid.var(axis=0), 1e-12)
        phases = [cycle.phases(v.shape[0], o) for v, o in zip(values, cycle.offsets)]
        for _ in range(TRACK_ROUNDS):
            phases = [track_phase(v, cycle.coef, p, smoothing=1.0 / float(self.rate_sd) ** 2, weights=weights)
                      for v, p in zip(values, phases)]
            basis = np.vstack([harmonic_basis(p, cycle.n_harmonics) for p in phases])
            coef = np.linalg.lstsq(basis, np.vstack(values), rcond=None)[0]
            cycle = Cycle(frequency_hz=cycle.frequency_hz, fps=cycle.fps, coef=coef,
                          offsets=tuple(float(p[0]) for p in phases), explained=cycle.explained)
        states = [self._states(v, cycle, o, weights) for v, o in zip(values, cycle.offsets)]
        stride = int(round(2 * np.pi / cycle.omega))
        rate = rate_from_phase([s["phase"] for s in states],
                               max(2, min(VARIOGRAM_STRIDES * stride, max(v.shape[0] for v in values) // 3)))
        self.cycle_ = Cycle(frequency_hz=rate.mean * cycle.fps / (2 * np.pi), fps=cycle.fps, coef=cycle.coef,
                            offsets=cycle.offsets, explained=_explained(values, [s["mean"] for s in states]))
        self.rate_ = rate
        self.log_gain_ = AR1.fit([s["log_gain"] for s in states], mean=0.0)
        self.joint_offsets_ = [AR1.fit([s["psi"][:, j] for s in states], mean=0.0)
                               for j in range(values[0].shape[1])]
        self.weights_ = weights
        extra = {} if self.max_order is None else {"max_order": int(self.max_order)}
        dev = make_model(self.deviation, order=self.order, max_range_ratio=None, **extra)  # cycle bounds
        if not isinstance(dev, ARModel):
            raise TypeError(f"deviation kind {self.deviation!r} made a {type(dev).__name__}, not an ARModel")
        devs = [s.with_values(v - st["mean"]) for s, v, st in zip(items, values, states)]
        dev.fit(devs if len(devs) > 1 else devs[0], rng=self.random_state if rng is None else rng)
        self.deviation_ = dev
        k = max(len(dev.initial_), int(np.ceil(INIT_STRIDE_FRACTION * 2 * np.pi / rate.mean)))
        self.initial_ = np.array(items[0].values[:min(k, items[0].n_frames)])
        self.fps_ = items[0].fps
        self.joint_names_ = items[0].joint_names
        return self

    # ------------------------------------------------------------------ use
    def _deviations(self, series: AngleSeries) -> tuple[AngleSeries, np.ndarray]:
        """The series' deviations from its tracked states (a smoother: the states use the whole series)."""
        if tuple(series.joint_names) != tuple(self.joint_names_):
            raise ValueError(f"series joints {list(series.joint_names)} differ from the model's "
                             f"{list(self.joint_names_)}")
        st = self._states(series.values, self.cycle_, self.phase_of(series.values), self.weights_)
        return series.with_values(series.values - st["mean"]), st["mean"]

    def simulate(self, n_frames: int, *, rng: np.random.Generator | int | None = None,
                 initial: np.ndarray | AngleSeries | None = None) -> AngleSeries:
        """Synthesize ``n_frames`` frames continuing ``initial`` (default ``initial_``; the output begins
        with it): its phase on the cycle, then the oscillator's states and the deviations."""
        n_frames, init = self._simulation_start(n_frames, initial)
        if init.shape != self.initial_.shape:
            raise ValueError(
                f"initial must have shape {self.initial_.shape} (frames, n_joints); got {init.shape}")
        gen = np.random.default_rng(rng)
        n = max(n_frames, init.shape[0])
        k, p = init.shape[0], len(self.deviation_.initial_)
        w = self.rate_.simulate(n, gen)
        w[:k] = self.rate_.mean  # the continued frames at the stride rate, as they were aligned
        phi = self.phase_of(init) + np.concatenate([[0.0], np.cumsum(w[:-1])])
        lg = self.log_gain_.simulate(n, gen, start=0.0) if self.gain else np.zeros(n)
        psi = (np.column_stack([o.simulate(n, gen, start=0.0) for o in self.joint_offsets_])
               if self.joint_phase else np.zeros((n, init.shape[1])))
        lg[:k], psi[:k] = 0.0, 0.0
        mean = self._path(self.cycle_.coef, phi, lg, psi)
        d_init = init - mean[:k]
        dev_seed = int(gen.integers(2**32))
        d = self.deviation_.simulate(n - (k - p), rng=dev_seed, initial=d_init[k - p:]).values
        y = np.vstack([d_init[:k - p], d])[:n_frames] + mean[:n_frames]
        y[:min(k, n_frames)] = init[:min(k, n_frames)]
        return AngleSeries(values=y, fps=self.fps_, joint_names=self.joint_names_)

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        out.update(kind=self.kind, rate=vars(self.rate_), log_gain=vars(self.log_gain_),
                   joint_offset_sd=[o.stationary_sd() for o in self.joint_offsets_])
        return out

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params, arrays = super()._get_state()
        params.update(rate=vars(self.rate_), log_gain=vars(self.log_gain_),
                      joint_offsets=[vars(o) for o in self.joint_offsets_])
        arrays["weights"] = self.weights_
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        super()._set_state(params, arrays)
        self.rate_ = AR1(**params["rate"])
        self.log_gain_ = AR1(**params["log_gain"])
        self.joint_offsets_ = [AR1(**o) for o in params["joint_offsets"]]
        self.weights_ = arrays["weights"]


def _explained(values: list[np.ndarray], paths: list[np.ndarray]) -> float:
    """Fraction of the angles' variance about their mean that the tracked mean paths explain."""
    allv = np.vstack(values)
    return 1 - float(np.sum((allv - np.vstack(paths)) ** 2) / np.sum((allv - allv.mean(axis=0)) ** 2))
