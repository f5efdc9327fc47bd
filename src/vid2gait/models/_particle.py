"""`ParticleLDS`: LDS with output noise and non-Gaussian input, filtered and identified by SMC (section 3.4).

``x(t+1) = A x(t) + B v(t)``, ``y(t) - mu = C x(t) + w(t)``, ``w ~ N(0, R)``, ``v`` with independent
unit-variance non-Gaussian components. Filtering: the guided particle filter of
:mod:`vid2gait.models._smc`; smoothing: backward simulation; identification: particle EM (North & Blake
2000, as the paper proposes), initialised from :class:`SubspaceLDS` and Gaussian (Kalman) EM.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputShapeError, listed
from ..series import AngleSeries
from ._base import GaitModel, as_series_list, check_series
from ._bounded import bound_state_space
from ._linear import eigen_summary, spectral_radius
from ._particle_em import gaussian_start, particle_em
from ._particle_params import checked_params, set_params
from ._random import RandomStateLike, fit_generator
from ._scoring import rms_deg
from ._smc import FilterResult, backward_simulate, particle_filter
from ._smc_density import DENSITY_KINDS, InputDensity

__all__ = ["ParticleLDS", "SmoothResult"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SmoothResult:
    """Smoothed states of :meth:`ParticleLDS.smooth`.

    Attributes
    ----------
    trajectories : ndarray of shape (n_trajectories, n_frames, n_states)
        Draws from ``p(x(0..T-1) | y(0..T-1))`` by backward simulation.
    means : ndarray of shape (n_frames, n_states)
    covs : ndarray of shape (n_frames, n_states, n_states)
        Moments over the trajectories.
    log_likelihood : float
        Of the forward pass.
    """

    trajectories: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    log_likelihood: float


class ParticleLDS(GaitModel):
    """Linear state-space gait model with output noise and non-Gaussian input, by particle methods.

    Parameters
    ----------
    n_states : int, optional
        State dimension; ``None`` lets :class:`SubspaceLDS` choose it from its canonical correlations.
    n_particles : int, default 1000
    density : {'laplace', 'histogram', 'mixture', 'gaussian'}, default 'laplace'
        Input density of each (unit-variance) component: fixed Laplace, or re-fitted at each EM step
        from the smoothed inputs (histogram, 3-component Gaussian mixture); 'gaussian' gives the
        linear-Gaussian model.
    n_em_iter : int, default 10
        Particle EM iterations (after up to 30 Gaussian EM iterations from the subspace start).
    n_smooth : int, default 10
        Backward-simulated trajectories per E-step.
    stable : bool, default True
        After each M-step, pull eigenvalues of A above ``max_radius`` onto that circle.
    max_radius : float, default 0.995
    diagonal_R : bool, default True
        Output noise independent per joint (fewer parameters on short gaits); False: full R.
    m_step : {'ica', 'deconv'}, default 'ica'
        How A and B are updated for non-Gaussian input. ``'ica'``: least-squares A, then static ICA of
        the smoothed increments (two-stage, as the paper's section 3.3). ``'deconv'``: then a
        generalised M-step that maximises the non-Gaussian transition likelihood of the smoothed
        trajectories over A and B jointly (natural-gradient blind deconvolution, as ``DynamicICA``);
        measured no better on 4-state Laplace systems (eigenvalue error 0.110 vs 0.107, 5 seeds).
    rng : int, numpy.random.Generator or None
        Seeds the fit and the filter (the keyword of model files written before ``random_state``;
        ``random_state`` wins when both are given).
    random_state : int, numpy.random.Generator, RandomState or None, default None
        As ``rng``, by scikit-learn's name (``fit``'s ``rng`` overrides both).
    max_range_ratio : float or None, default None (the registry's gait kinds: 1.0, ``GAIT_RANGE``)
        Bound on the syntheses' stationary reach: past it EM's ``A`` is scaled to smaller radii, or the
        fit is refused with ``UnboundedModelError`` (``_bounded.bound_state_space``); None: no bound.

    Attributes
    ----------
    A_, B_, C_, R_ : ndarray
        (n_states, n_states), (n_states, n_states), (n_joints, n_states), (n_joints, n_joints).
    x0_mean_, x0_cov_ : ndarray
        Initial state distribution.
    mean_ : ndarray of shape (n_joints,)
    density_ : InputDensity
    sources_ : ndarray of shape (n_samples, n_states)
        Smoothed inputs of the last E-step (pooled over trajectories).
    log_likelihoods_ : list of float
        Particle estimate of the log-likelihood at each particle-EM iteration.
    gaussian_params_ : dict
        The Gaussian (Kalman) EM estimate the particle EM started from.
    """

    kind = "particle"
    format_version = 1

    def __init__(self, n_states: int | None = None, *, n_particles: int = 1000, density: str = "laplace",
                 n_em_iter: int = 10, n_smooth: int = 10, stable: bool = True, max_radius: float = 0.995,
                 diagonal_R: bool = True, m_step: str = "ica",
                 rng: np.random.Generator | int | None = None, random_state: RandomStateLike = None,
                 max_range_ratio: float | None = None) -> None:
        self.n_states = n_states
        self.n_particles = n_particles
        self.density = density
        self.n_em_iter = n_em_iter
        self.n_smooth = n_smooth
        self.stable = stable
        self.max_radius = max_radius
        self.diagonal_R = diagonal_R
        self.m_step = m_step
        self.rng = rng
        self.random_state = random_state
        self.max_range_ratio = max_range_ratio

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_params(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray, R: np.ndarray, *,
                    density: str | InputDensity = "gaussian", x0_mean: np.ndarray | None = None,
                    x0_cov: np.ndarray | None = None, mean: np.ndarray | None = None, fps: float = 30.0,
                    joint_names: Sequence[str] | None = None, n_particles: int = 1000,
                    rng: np.random.Generator | int | None = None) -> ParticleLDS:
        """A fitted model with given parameters (for filtering, or checks against the Kalman filter).

        Parameters
        ----------
        A : ndarray of shape (n_states, n_states)
        B : ndarray of shape (n_states, n_inputs)
        C : ndarray of shape (n_outputs, n_states)
        R : ndarray of shape (n_outputs, n_outputs)
            Positive definite.
        density : str or InputDensity
            ``'gaussian'`` or ``'laplace'`` (fixed shapes), or a fitted :class:`InputDensity`.
        x0_mean, x0_cov : ndarray, optional
            Initial state distribution (default zero mean, the stationary covariance when A is stable,
            else the identity).
        mean : ndarray of shape (n_outputs,), optional
            Added to ``C x`` (default zero).

        Raises
        ------
        InputShapeError
            If the shapes do not chain.
        ValueError
            If ``R`` is not positive definite or the density kind is unknown.
        """
        A, B, C, R, dens = checked_params(A, B, C, R, density)
        kind = dens.kind if isinstance(density, InputDensity) else str(density)
        model = cls(A.shape[0], n_particles=n_particles, density=kind, rng=rng)
        set_params(model, A, B, C, R, dens, x0_mean=x0_mean, x0_cov=x0_cov, mean=mean, fps=fps,
                   joint_names=joint_names, rng=rng)
        return model

    # ------------------------------------------------------------------ fitting
    def _check_params(self) -> None:
        if self.density not in DENSITY_KINDS:
            raise ValueError(f"ParticleLDS density must be one of {DENSITY_KINDS}; got {self.density!r}")
        for name in ("n_particles", "n_smooth"):
            val = getattr(self, name)
            if not (isinstance(val, int | np.integer) and val >= 2):
                raise ValueError(f"ParticleLDS {name} must be an int >= 2; got {val!r}")
        if self.m_step not in ("deconv", "ica"):
            raise ValueError(f"ParticleLDS m_step must be 'deconv' or 'ica'; got {self.m_step!r}")
        if not 0 < float(self.max_radius) < 1:
            raise ValueError(f"ParticleLDS max_radius must be in (0, 1); got {self.max_radius!r}")
        if not (isinstance(self.n_em_iter, int | np.integer) and self.n_em_iter >= 0):
            raise ValueError(f"ParticleLDS n_em_iter must be an int >= 0; got {self.n_em_iter!r}")

    def fit(self, series: AngleSeries | Sequence[AngleSeries], *,
            rng: np.random.Generator | int | None = None) -> ParticleLDS:
        """Particle-EM maximum likelihood from a :class:`SubspaceLDS` + Gaussian-EM start.

        E-step: guided particle filter and backward simulation (``n_smooth`` trajectories). M-step:
        ``C, R`` and ``A`` in closed form (least squares over the trajectories); ``B`` and the sources
        by static ICA of the smoothed state increments ``x(t+1) - A x(t)``; the input density re-fitted
        on those sources (``histogram``, ``mixture``); the initial state from ``x(0)``.

        Parameters
        ----------
        series : AngleSeries
            One series, shape (n_frames, n_joints); at least ``6 * n_joints + 20`` frames.
        rng : int, numpy.random.Generator or None
            Overrides the constructor's ``rng``.

        Raises
        ------
        SequenceTooShortError, NonFiniteError, ValueError
            Too few frames (both numbers given), NaN angles, a constant joint, several series, or
            invalid hyperparameters.
        """
        self._check_params()
        items = as_series_list(series)
        if len(items) != 1:
            raise ValueError(f"ParticleLDS fits one series at a time; got {len(items)}")
        s = items[0]
        y = check_series(s, min_frames=6 * s.n_joints + 20, who="ParticleLDS")
        rng = fit_generator(rng, self.random_state, self.rng)
        mu = y.mean(axis=0)
        max_r = float(self.max_radius) if self.stable else None
        g = gaussian_start(s, y - mu, n_states=self.n_states, diagonal_R=bool(self.diagonal_R),
                           max_radius=max_r)
        self.gaussian_params_ = g
        A, B, C, R, m0, P0, dens, V, lls = particle_em(
            y - mu, g, density=self.density, n_iter=int(self.n_em_iter), n_particles=int(self.n_particles),
            n_smooth=int(self.n_smooth), diagonal_R=bool(self.diagonal_R), max_radius=max_r,
            m_step=self.m_step, rng=rng)
        if self.max_range_ratio is not None:  # EM's A left the range on short takes (docs/synthesis.md)
            A = bound_state_space(A, B, C, R, mu, [s], float(self.max_range_ratio), "ParticleLDS")
        self.A_, self.B_, self.C_, self.R_ = A, B, C, R
        self.x0_mean_, self.x0_cov_ = m0, P0
        self.mean_ = mu
        self.density_ = dens
        self.sources_ = V
        self.log_likelihoods_ = lls
        self.fps_ = s.fps
        self.joint_names_ = s.joint_names
        self._rng = rng
        return self

    # ------------------------------------------------------------------ inference
    def _data(self, series: AngleSeries | np.ndarray) -> np.ndarray:
        self._check_fitted()
        if isinstance(series, AngleSeries):
            if tuple(series.joint_names) != tuple(self.joint_names_):
                raise ValueError(f"series joints {listed(series.joint_names)} differ from the model's "
                                 f"{listed(self.joint_names_)}")
            y = check_series(series, min_frames=2, who="ParticleLDS") if series.n_frames >= 2 else None
            if y is None:
                y = series.values
        else:
            y = np.atleast_2d(np.asarray(series, dtype=float))
            if y.shape[1] != self.C_.shape[0]:
                raise InputShapeError(f"observations must have shape (n_frames, {self.C_.shape[0]}); "
                                      f"got {y.shape}")
        if not np.isfinite(y).all():
            raise ValueError("observations contain NaN or infinite values; fill or trim them")
        return y - self.mean_

    def _rng_for(self, rng: np.random.Generator | int | None) -> np.random.Generator:
        return self._rng if rng is None else np.random.default_rng(rng)

    def filter(self, series: AngleSeries | np.ndarray, *, rng: np.random.Generator | int | None = None,
               store: bool = False) -> FilterResult:
        """Guided particle filter: filtered means/covariances, one-step predictions, log-likelihood.

        Parameters
        ----------
        series : AngleSeries or ndarray of shape (n_frames, n_outputs)
        rng : int, numpy.random.Generator or None
            Default: the model's own generator.
        store : bool
            Keep every particle cloud (needed for smoothing).
        """
        y = self._data(series)
        return particle_filter(y, self.A_, self.B_, self.C_, self.R_, self.x0_mean_, self.x0_cov_,
                               self.density_, n_particles=int(self.n_particles),
                               rng=self._rng_for(rng), store=store)

    def log_likelihood(self, series: AngleSeries | np.ndarray, *,
                       rng: np.random.Generator | int | None = None) -> float:
        """Particle estimate of ``log p(y)`` (nats, whole series)."""
        return self.filter(series, rng=rng).log_likelihood

    def smooth(self, series: AngleSeries | np.ndarray, *, n_trajectories: int | None = None,
               rng: np.random.Generator | int | None = None) -> SmoothResult:
        """Smoothed states by forward filtering and backward simulation.

        Raises
        ------
        ValueError
            If ``B_`` is not square and invertible (the transition density is degenerate).
        """
        if self.B_.shape[0] != self.B_.shape[1] or np.linalg.cond(self.B_) > 1e12:
            raise ValueError(f"smooth needs a square invertible B; got B of shape {self.B_.shape} "
                             f"(condition {np.linalg.cond(self.B_):.3g})")
        r = self._rng_for(rng)
        res = self.filter(series, rng=r, store=True)
        X = backward_simulate(res, self.A_, self.B_, self.density_,
                              n_trajectories=int(n_trajectories or self.n_smooth), rng=r)
        m = X.mean(axis=0)
        dx = X - m[None]
        covs = np.einsum("jti,jtk->tik", dx, dx) / max(X.shape[0] - 1, 1)
        return SmoothResult(X, m, covs, res.log_likelihood)

    # ------------------------------------------------------------------ use
    def simulate(self, n_frames: int, *, rng: np.random.Generator | int | None = None) -> AngleSeries:
        """Sample ``n_frames`` outputs (output noise included) from the model's initial state density."""
        self._check_fitted()
        n_frames = int(n_frames)
        if n_frames < 1:
            raise ValueError(f"simulate needs n_frames >= 1; got {n_frames}")
        rng = np.random.default_rng(rng)
        d = self.A_.shape[0]
        x = self.x0_mean_ + np.linalg.cholesky(self.x0_cov_ + 1e-12 * np.eye(d)) @ rng.standard_normal(d)
        v = self.density_.sample(n_frames, rng)
        w = rng.standard_normal((n_frames, len(self.R_))) @ np.linalg.cholesky(self.R_).T
        y = np.empty((n_frames, len(self.R_)))
        for t in range(n_frames):
            y[t] = self.C_ @ x + w[t]
            x = self.A_ @ x + self.B_ @ v[t]
        return AngleSeries(values=y + self.mean_, fps=self.fps_, joint_names=self.joint_names_)

    def predict(self, series: AngleSeries, *, k: int = 1,
                rng: np.random.Generator | int | None = None) -> np.ndarray:
        """k-step-ahead predictions ``E[y(t) | y(0..t-k)]`` from the particle filter.

        Returns
        -------
        ndarray of shape (n_frames, n_joints)
            Radians; NaN for the first ``k`` frames.
        """
        k = int(k)
        if k < 1:
            raise ValueError(f"predict needs k >= 1; got {k}")
        res = self.filter(series, rng=rng)
        return self._predict_from(res, k)

    def _predict_from(self, res: FilterResult, k: int) -> np.ndarray:
        n = res.means.shape[0]
        out = np.full((n, self.C_.shape[0]), np.nan)
        if n > k:
            out[k:] = res.means[:n - k] @ (self.C_ @ np.linalg.matrix_power(self.A_, k)).T + self.mean_
        return out

    def score(self, series: AngleSeries, *, ks: Sequence[int] = (1, 5, 15),
              rng: np.random.Generator | int | None = None) -> dict[str, Any]:
        """Scores on ``series`` with this model (no refit).

        Returns
        -------
        dict
            ``residual_rms_deg`` (one-step prediction RMS, degrees), ``kl`` (mean over inputs of the
            histogram KL between the smoothed inputs of the series and the model's input densities,
            nats; :func:`vid2gait.evaluate.kl_divergence`), ``prediction_rms_deg`` ({k: RMS degrees}),
            ``log_likelihood`` (nats per frame), ``spectral_radius``, ``stable`` and ``min_ess``.
        """
        from ._scoring import kl_divergence

        r = self._rng_for(rng)
        res = self.filter(series, rng=r, store=self.B_.shape[0] == self.B_.shape[1])
        kl = float("nan")
        if res.particles is not None and series.n_frames > 2:
            X = backward_simulate(res, self.A_, self.B_, self.density_, n_trajectories=int(self.n_smooth),
                                  rng=r)
            inc = (X[:, 1:] - X[:, :-1] @ self.A_.T).reshape(-1, self.A_.shape[0])
            v = np.linalg.solve(self.B_, inc.T).T
            kl = float(np.mean([kl_divergence(v[:, i], self.density_.component(i))
                                for i in range(v.shape[1])]))
        return {
            "residual_rms_deg": rms_deg(res.pred_y[1:] + self.mean_, series.values[1:]),
            "kl": kl,
            "prediction_rms_deg": {int(k): rms_deg(self._predict_from(res, int(k)), series.values)
                                   for k in ks},
            "log_likelihood": res.log_likelihood / series.n_frames,
            "spectral_radius": spectral_radius(self.A_),
            "stable": bool(spectral_radius(self.A_) < 1),
            "min_ess": float(res.ess[1:].min()) if series.n_frames > 1 else float(self.n_particles),
        }

    def summary(self) -> dict[str, Any]:
        """Kind, order, density, spectral radius, eigenvalues and the EM log-likelihood trace."""
        self._check_fitted()
        return {"kind": self.kind, "order": int(self.A_.shape[0]), "density": self.density_.kind,
                "spectral_radius": spectral_radius(self.A_), "stable": bool(spectral_radius(self.A_) < 1),
                "eigenvalues": eigen_summary(self.A_, self.fps_), "log_likelihoods": self.log_likelihoods_}

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params = {"fps": self.fps_, "joint_names": list(self.joint_names_),
                  "density_kind": self.density_.kind, "log_likelihoods": list(self.log_likelihoods_)}
        arrays = {"A": self.A_, "B": self.B_, "C": self.C_, "R": self.R_, "x0_mean": self.x0_mean_,
                  "x0_cov": self.x0_cov_, "mean": self.mean_, "sources": self.sources_}
        arrays.update({f"density_{k}": v for k, v in self.density_.arrays.items()})
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.A_, self.B_, self.C_, self.R_ = arrays["A"], arrays["B"], arrays["C"], arrays["R"]
        self.x0_mean_, self.x0_cov_ = arrays["x0_mean"], arrays["x0_cov"]
        self.mean_, self.sources_ = arrays["mean"], arrays["sources"]
        dens = {k[8:]: v for k, v in arrays.items() if k.startswith("density_")}
        self.density_ = InputDensity(params["density_kind"], self.B_.shape[1], dens)
        self.fps_ = float(params["fps"])
        self.joint_names_ = tuple(params["joint_names"])
        self.log_likelihoods_ = list(params["log_likelihoods"])
        self.gaussian_params_ = {}
        self._rng = fit_generator(None, self.random_state, self.rng)
