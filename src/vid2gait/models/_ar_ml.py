"""`ARMLModel` (``ar-ml``): the AR gait model fitted by exact maximum likelihood, not in two stages.

The paper fits ``y(t+1) = A y(t) + B v(t)`` by least squares, then static ICA of the residuals; that is a
shortcut to the maximum-likelihood problem it states. ``ar-ml`` starts from that two-stage estimate
(``ARModel(input='ica')``) and maximises the exact log-likelihood over ``A``, ``B`` and per-source
Gaussian-mixture densities jointly (``_ml_torch``). :func:`fit_many` fits many series in one batched
call. Figures: docs/ar_ml.md.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..series import AngleSeries
from ._ar import ARModel
from ._ar_order import lagged
from ._base import as_series_list
from ._linear import companion, spectral_radius
from ._mixture import MixtureDensity, MixtureInput
from ._ml_torch import DENSITY_STARTS, SIGMA_PRIOR, MLProblem, MLResult, fit_ml_batch

__all__ = ["ARMLModel", "fit_many", "innovation_loglik"]

logger = logging.getLogger(__name__)


class ARMLModel(ARModel):
    """Vector AR gait model with non-Gaussian input, ``A``, ``B`` and densities by joint maximum likelihood.

    Same model, simulation, prediction and scores as :class:`ARModel` (``input='ica'``); only the
    estimate differs: the two-stage fit is the start of L-BFGS on the exact log-likelihood
    ``sum_t sum_i log p_i((B^-1 e(t))_i) - T log|det B|``, each ``p_i`` a zero-mean, unit-variance
    mixture of ``n_mixture`` Gaussians.

    Parameters
    ----------
    order, order_criterion, max_order, stable, max_radius, ridge, n_components, ica_restarts
        As :class:`ARModel` (they shape the two-stage start and the stability limit). When the ML
        estimate has spectral radius above ``max_radius`` (and ``stable``), its lag coefficients are
        scaled as ARModel scales them and ``B`` and the densities are refitted with ``A`` held.
    max_range_ratio : float or None, default None (the registry's gait kinds: 1.0, ``GAIT_RANGE``)
        As :class:`ARModel`, applied to the start and again to the ML estimate (lags scaled, then
        ``B`` and the densities refitted with ``A`` held): the ML dynamics put modes at the radius
        limit, and their syntheses left the range on 13 of 88 held-out rows without it.
    n_mixture : int, default 4
        Gaussians per source density.
    max_iter : int, default 100
        L-BFGS iterations of the joint fit (the known-system figures of docs/ar_ml.md hold from about
        30; more iterations raise the training likelihood by < 0.005 nats per frame).
    sigma_prior : float, default ``SIGMA_PRIOR`` (0.3; the registry's gait kind: 0.1, ``GAIT_ML``)
        Scale of each mixture component's variance prior, relative to its source's sd (mode
        ``sigma_prior / sqrt(2)``): how narrow a component may become before the prior resists.
    density_starts : str, default ``"quantiles+scales"`` (the registry's gait kind: ``"quantiles"``)
        Starts of the densities, ``+``-joined: ``quantiles`` (means spread over the sources'
        quantiles) and ``scales`` (zero-mean scale mixture); with both, per source the one of
        higher held-out likelihood. On known systems both with 0.3 bring the Amari index level with
        ``ar-ica``'s; on short real gaits they raised the fits' reach (docs/ar_ml.md).
    random_state : int, numpy.random.Generator or None
        Seeds the ICA restarts of the start (scikit-learn's convention); the ML stage draws nothing,
        so the same data and seed give the same model bit for bit. ``fit(..., rng=...)`` overrides it.

    Attributes
    ----------
    As :class:`ARModel`, with ``input_`` a :class:`MixtureInput`, plus ``loglik_`` and ``loglik_start_``
    (mean per-frame training log-likelihood, nats, of the ML estimate and of the start) and
    ``ml_improved_`` (False when the joint fit did not raise the likelihood and the start was kept).
    """

    kind = "ar-ml"
    format_version = 1

    def __init__(
        self,
        order: int | str = 1,
        *,
        order_criterion: str = "bic",
        max_order: int = 6,
        stable: bool = True,
        max_radius: float = 0.995,
        ridge: float = 0.0,
        n_components: int | float | None = None,
        ica_restarts: int = 4,
        n_mixture: int = 4,
        max_iter: int = 100,
        random_state: np.random.Generator | int | None = None,
        max_range_ratio: float | None = None,
        sigma_prior: float = SIGMA_PRIOR,
        density_starts: str = "+".join(DENSITY_STARTS),
    ) -> None:
        super().__init__(order, input="ica", order_criterion=order_criterion, stable=stable,
                         max_radius=max_radius, ridge=ridge, n_components=n_components,
                         ica_restarts=ica_restarts, max_order=max_order, max_range_ratio=max_range_ratio)
        self.n_mixture = n_mixture
        self.max_iter = max_iter
        self.random_state = random_state
        self.sigma_prior = sigma_prior
        self.density_starts = density_starts

    def get_params(self) -> dict[str, Any]:
        params = super().get_params()
        if isinstance(params["random_state"], np.random.Generator):  # not JSON: a model file keeps None
            params["random_state"] = None
        return params

    def _who(self) -> str:
        return f"ARMLModel(order={self.order})"

    def _check_ml_params(self) -> None:
        if not (isinstance(self.n_mixture, int | np.integer) and self.n_mixture >= 1):
            raise ValueError(f"ARMLModel n_mixture must be a positive int; got {self.n_mixture!r}")
        if not (isinstance(self.max_iter, int | np.integer) and self.max_iter >= 0):
            raise ValueError(f"ARMLModel max_iter must be an int >= 0; got {self.max_iter!r}")
        if not (isinstance(self.sigma_prior, int | float) and np.isfinite(self.sigma_prior)
                and self.sigma_prior > 0):
            raise ValueError(f"ARMLModel sigma_prior must be a positive number; got {self.sigma_prior!r}")
        if not (isinstance(self.density_starts, str)
                and set(self.density_starts.split("+")) <= {"quantiles", "scales"}):
            raise ValueError("ARMLModel density_starts must be 'quantiles', 'scales' or "
                             f"'quantiles+scales'; got {self.density_starts!r}")

    def _ml_options(self) -> dict[str, Any]:
        """The keywords of :func:`fit_ml_batch` this model's parameters set."""
        return {"n_mix": int(self.n_mixture), "max_iter": int(self.max_iter),
                "sigma_prior": float(self.sigma_prior), "starts": tuple(self.density_starts.split("+"))}

    def fit(self, series: AngleSeries | Sequence[AngleSeries], *,
            rng: np.random.Generator | int | None = None) -> ARMLModel:
        """Fit on one series or several (same joints and fps): two-stage start, then joint ML.

        Raises as :meth:`ARModel.fit` does (too few frames, NaN, a constant joint, a bad parameter).
        """
        self._check_ml_params()
        problem = self._start(series, self.random_state if rng is None else rng)
        self._finish(fit_ml_batch([problem], **self._ml_options())[0], problem, as_series_list(series))
        return self

    # ------------------------------------------------------------------ the two steps
    def _start(self, series: AngleSeries | Sequence[AngleSeries], rng: Any) -> MLProblem:
        """The two-stage fit (ARModel, ICA input) and the regression it leaves for the ML stage."""
        ARModel.fit(self, series, rng=rng)
        zs = [(s.values - self.mean_) @ self.components_ for s in as_series_list(series)]
        rows = [lagged(z, self.order_) for z in zs]
        phi = np.vstack([r[0] for r in rows])
        y = np.vstack([r[1] for r in rows])
        gram = phi.T @ phi
        lam = float(self.ridge) * float(np.trace(gram)) / gram.shape[0]  # as ar_least_squares's ridge
        return MLProblem(phi=phi, y=y, a0=self.A_.copy(), w0=np.linalg.inv(self.input_.mixing_), lam=lam)

    def _finish(self, res: MLResult, problem: MLProblem, items: list[AngleSeries]) -> None:
        """Adopt the ML estimate (after the stability limit and the range bound) as ``A_``,
        ``input_``, ``residuals_``."""
        self.loglik_start_ = res.loglik0
        a = res.a
        if self.stable and spectral_radius(companion(res.a)) > self.max_radius:
            a = _scaled_lags(res.a, self.max_radius)
            logger.info("ARMLModel: ML radius %.4f > %.4f; lags scaled, B and densities refitted",
                        spectral_radius(companion(res.a)), self.max_radius)
        if self.max_range_ratio is not None:
            from ._bounded import bound_ar_lags

            a = bound_ar_lags(a, problem.phi, problem.y, self.mean_, self.components_, items,
                              float(self.max_range_ratio), self._who())
        if a is not res.a:
            held = MLProblem(phi=problem.phi, y=problem.y, a0=a, w0=res.w, lam=problem.lam)
            res = fit_ml_batch([held], fix_a=True, **self._ml_options())[0]
        self.residuals_ = problem.y - problem.phi @ res.a.T
        src = self.residuals_ @ res.w.T  # the training sources bound each density's draws
        dens = [MixtureDensity(res.weights[i], res.means[i], res.scales[i], low=float(src[:, i].min()),
                               high=float(src[:, i].max())) for i in range(res.w.shape[0])]
        self.A_ = res.a
        self.input_ = MixtureInput(np.linalg.inv(res.w), dens)
        self.loglik_ = res.loglik
        self.ml_improved_ = res.improved
        self.spectral_radius_ = spectral_radius(companion(self.A_))

    # ------------------------------------------------------------------ use
    def log_likelihood(self, series: AngleSeries) -> float:
        """Mean per-frame exact log-likelihood (nats) of ``series`` given its own past (no refit)."""
        return innovation_loglik(self, series)

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        out.update(kind=self.kind, input="ml-mixture", ica_method=None, loglik=self.loglik_,
                   loglik_start=self.loglik_start_, ml_improved=self.ml_improved_)
        return out

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params, arrays = super()._get_state()
        params.update(loglik=self.loglik_, loglik_start=self.loglik_start_, ml_improved=self.ml_improved_)
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        super()._set_state(params, arrays)
        self.loglik_ = float(params["loglik"])
        self.loglik_start_ = float(params["loglik_start"])
        self.ml_improved_ = bool(params["ml_improved"])

    def _input_from_state(self, state: dict[str, Any], arrays: dict[str, np.ndarray]) -> MixtureInput:
        return MixtureInput.from_state(state, arrays)


def _scaled_lags(a: np.ndarray, max_radius: float) -> np.ndarray:
    """Lag i scaled by ``c^i`` (every eigenvalue times ``c``) so the radius becomes ``max_radius``."""
    dim, dp = a.shape
    c = max_radius / spectral_radius(companion(a))
    out = a.copy()
    for i in range(dp // dim):
        out[:, i * dim:(i + 1) * dim] *= c ** (i + 1)
    return out


def innovation_loglik(model: Any, series: AngleSeries, *, floor: float = 1e-6) -> float:
    """Mean per-frame log-likelihood (nats) of ``series`` under an AR-type model, given its own past.

    For any model with ``predict``, ``components_`` and an input with ``mixing_`` and per-source
    ``densities_`` (``pdf``): ``mean_t [sum_i log p_i(v_i(t)) - log|det B|]`` over the frames that have
    a full past, ``v = B^-1 e``. Densities are floored at ``floor`` (a histogram is zero outside its
    training range, which would make one held-out frame -inf). Used to compare ``ar-ml`` with ``ar-ica``
    on held-out frames.
    """
    pred = model.predict(series, k=1)
    ok = np.isfinite(pred).all(axis=1)
    e = ((series.values - pred) @ model.components_)[ok]
    v = model.input_.sources(e)
    logp = sum(np.log(np.maximum(d.pdf(v[:, i]), floor)) for i, d in enumerate(model.input_.densities_))
    return float(np.mean(logp) - np.linalg.slogdet(model.input_.mixing_)[1])


def fit_many(series: Sequence[AngleSeries | Sequence[AngleSeries]], *,
             random_state: np.random.Generator | int | None = None, **params: Any) -> list[ARMLModel]:
    """One :class:`ARMLModel` per item of ``series`` (a series, or a list of series fitted together).

    The two-stage starts are fitted one by one; the ML stages of all items with the same state shape
    (joints, order) run as one batch. ``params`` are ARMLModel keywords; each model's ICA restarts are
    seeded by ``random_state`` and its position, so the result does not depend on the batching.
    """
    seeds = np.random.SeedSequence(None if random_state is None else _entropy(random_state))
    models = [ARMLModel(**params) for _ in series]
    for m in models:
        m._check_ml_params()
    problems = [m._start(s, np.random.default_rng(c))
                for m, s, c in zip(models, series, seeds.spawn(len(models)))]
    groups: dict[tuple[int, ...], list[int]] = {}
    for i, p in enumerate(problems):
        groups.setdefault(p.a0.shape, []).append(i)
    for idx in groups.values():
        m0 = models[idx[0]]
        results = fit_ml_batch([problems[i] for i in idx], **m0._ml_options())
        for i, r in zip(idx, results):
            models[i]._finish(r, problems[i], as_series_list(series[i]))
    return models


def _entropy(random_state: np.random.Generator | int) -> int:
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(0, 2**63 - 1))
    return int(random_state)
