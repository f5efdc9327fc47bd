"""`DynamicICA`: the paper's dynamic ICA (section 3.2), solved as multichannel blind deconvolution.

The two-stage model of section 3.3 (`ARModel(input="ica")`: least-squares A, then static ICA of the
residuals) is the starting point; A and B are then re-estimated *jointly* so that the recovered input
is maximally independent across components and white in time, by Amari's natural gradient on the FIR
demixing filter that inverts the block-Toeplitz mixing matrix of eq. 13 (see
:mod:`vid2gait.models._deconv` for the contrast and the algorithm).
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ConvergenceWarning
from ..series import AngleSeries
from ._ar import ARModel, _lagged
from ._base import as_series_list
from ._deconv import (
    ar_from_demixing,
    demixing_from_ar,
    impulse_response,
    lagged_dependence,
    natural_gradient_deconvolution,
)
from ._densities import HistogramDensity
from ._input import ICAInput
from ._linear import companion, spectral_radius
from ._random import RandomStateLike, fit_generator

__all__ = ["DynamicICA"]

logger = logging.getLogger(__name__)


class DynamicICA(ARModel):
    """Vector AR gait model whose A and B make the input independent and white (dynamic ICA).

    ``y(t) - mu = sum_{k=1..p} A_k (y(t-k) - mu) + B v(t-1)``, in state-space form ``x(t+1) = A x(t) +
    B v(t)``, ``y(t) = C x(t)`` with the companion state ``x(t) = [y(t); ...; y(t-p+1)]``. Fitted by
    maximising the blind-deconvolution likelihood (generalised-Gaussian sources with adaptive shape)
    over the demixing filter ``W_0 = B^-1``, ``W_k = -B^-1 A_k``, by natural gradient, from the
    two-stage ``ARModel(input="ica")`` estimate. Everything else (simulation from histogram densities,
    prediction, scores, persistence) is as in :class:`ARModel`.

    Parameters
    ----------
    order : int or 'auto', default 2
        AR order p (``'auto'``: BIC, as in :class:`ARModel`).
    n_lags : int, default 10
        Blocks ``C A^(k-1) B``, k = 1..n_lags, of the FIR-truncated block-Toeplitz mixing matrix
        (eq. 13) kept in ``mixing_filter_``; also the lags of the dependence score.
    max_iter : int, default 1000
        Natural-gradient steps.
    tol : float, default 1e-6
        Converged when a step gains less than ``tol`` in log-likelihood per frame. On short real gaits
        with a high order the likelihood keeps creeping up (the sparse, Laplace-like sources make it
        nearly piecewise linear) and held-out prediction gets slightly worse with more steps, so a
        large ``max_iter`` is not better there.
    lr : float, default 0.2
        Initial natural-gradient step (adapted by backtracking).
    rng : int, numpy.random.Generator or None
        Seeds the ICA restarts of the two-stage start (the keyword of model files written before
        ``random_state``; ``random_state`` wins when both are given).
    random_state : int, numpy.random.Generator, RandomState or None, default None
        As ``rng``, by scikit-learn's name (``fit``'s ``rng`` overrides both).
    stable : bool, default True
        Keep the spectral radius at most ``max_radius`` (as in :class:`ARModel`).
    max_radius : float, default 0.995
    n_components : int or float, optional
        Model the first principal components only (as in :class:`ARModel`).
    n_bins : int, optional
        Histogram bins of the source densities.
    order_criterion : {'bic', 'holdout'}, default 'bic'
        How ``order='auto'`` is chosen (as in :class:`ARModel`).
    max_order : int, default 6
        Largest order tried by ``order='auto'``.
    ridge : float, default 0.0
        Ridge of the two-stage least-squares start only; the deconvolution itself is unpenalised.

    Attributes
    ----------
    A_, B_, C_ : ndarray
        ``[A_1 .. A_p]`` (dim, dim p); input matrix (dim, dim); output map of the companion state
        (n_joints, dim p).
    sources_ : ndarray of shape (n_rows, dim)
        Recovered unit-variance inputs of the training series.
    densities_ : list of HistogramDensity
    beta_ : ndarray of shape (dim,)
        Generalised-Gaussian shape of each source (< 2 super-Gaussian, > 2 sub-Gaussian).
    demixing_filter_ : ndarray of shape (order + 1, dim, dim)
    mixing_filter_ : ndarray of shape (n_lags, dim, dim)
        ``C A^(k-1) B`` blocks (Markov parameters) of the fitted model.
    two_stage_A_, two_stage_B_ : ndarray
        The starting two-stage estimate, for comparison.
    log_likelihood_ : float
        Deconvolution log-likelihood per row at the solution.
    n_iter_ : int
    converged_ : bool

    References
    ----------
    Saisan & Bissacco, section 3.2 (the seed paper). S. Amari, S. Douglas, A. Cichocki,
    H. H. Yang, "Multichannel blind deconvolution and equalization using the natural gradient", 1997.
    """

    kind = "dynica"
    format_version = 1

    def __init__(
        self,
        order: int | str = 2,
        *,
        n_lags: int = 10,
        max_iter: int = 1000,
        tol: float = 1e-6,
        lr: float = 0.2,
        rng: np.random.Generator | int | None = None,
        stable: bool = True,
        max_radius: float = 0.995,
        n_components: int | float | None = None,
        n_bins: int | None = None,
        order_criterion: str = "bic",
        max_order: int = 6,
        ridge: float = 0.0,
        random_state: RandomStateLike = None,
        max_range_ratio: float | None = None,
    ) -> None:
        super().__init__(order, input="ica", order_criterion=order_criterion, stable=stable,
                         max_radius=max_radius, ridge=ridge, n_components=n_components, n_bins=n_bins,
                         max_order=max_order, max_range_ratio=max_range_ratio)
        self.n_lags = n_lags
        self.max_iter = max_iter
        self.tol = tol
        self.lr = lr
        self.rng = rng
        self.random_state = random_state

    def _who(self) -> str:
        return f"DynamicICA(order={self.order})"

    def _check_params(self) -> None:
        super()._check_params()
        if not (isinstance(self.n_lags, int | np.integer) and self.n_lags >= 1):
            raise ValueError(f"DynamicICA n_lags must be a positive int; got {self.n_lags!r}")
        if not (isinstance(self.max_iter, int | np.integer) and self.max_iter >= 0):
            raise ValueError(f"DynamicICA max_iter must be a non-negative int; got {self.max_iter!r}")
        if not (np.isfinite(self.tol) and self.tol > 0):
            raise ValueError(f"DynamicICA tol must be a positive number; got {self.tol!r}")
        if not (np.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"DynamicICA lr must be a positive number; got {self.lr!r}")

    def fit(self, series: AngleSeries | Sequence[AngleSeries], *,
            rng: np.random.Generator | int | None = None) -> DynamicICA:
        """Two-stage start (``ARModel(input="ica")``), then natural-gradient blind deconvolution.

        Parameters
        ----------
        series : AngleSeries or sequence of AngleSeries
            Finite angles, shape (n_frames, n_joints) each (same joints and fps).
        rng : int, numpy.random.Generator or None
            Overrides the constructor's ``rng``.

        Raises
        ------
        SequenceTooShortError, NonFiniteError, ValueError
            As :meth:`ARModel.fit`.

        Warns
        -----
        ConvergenceWarning
            If ``max_iter`` steps end before the likelihood stops increasing.
        """
        self._check_params()
        super().fit(series, rng=fit_generator(rng, self.random_state, self.rng))
        p, basis = self.order_, self.components_
        dim = basis.shape[1]
        self.two_stage_A_ = self.A_.copy()
        self.two_stage_B_ = self.input_.mixing_.copy()
        zs = [(s.values - self.mean_) @ basis for s in as_series_list(series)]
        res = natural_gradient_deconvolution(zs, demixing_from_ar(self.A_, self.two_stage_B_),
                                             max_iter=int(self.max_iter), lr=float(self.lr),
                                             tol=float(self.tol))
        if not res.converged and self.max_iter > 0:
            warnings.warn(
                f"DynamicICA: natural gradient did not converge in max_iter={self.max_iter} steps "
                f"(last gain above tolerance); raise max_iter", ConvergenceWarning, stacklevel=2)
        a, _ = ar_from_demixing(res.W)
        raw = spectral_radius(companion(a))
        shrink = 1.0
        if self.stable and raw > self.max_radius:
            shrink = self.max_radius / raw
            for i in range(p):
                a[:, i * dim:(i + 1) * dim] *= shrink ** (i + 1)
            logger.info("DynamicICA: spectral radius %.4f > %.4f; lags scaled by c^i, c=%.4f",
                        raw, self.max_radius, shrink)
        a = self._bounded(a, zs, self.mean_, basis, as_series_list(series))
        resid = np.vstack([tgt - phi @ a.T for phi, tgt in (_lagged(z, p) for z in zs)])
        e_mean = resid.mean(axis=0)
        v = np.linalg.solve(np.linalg.inv(res.W[0]), (resid - e_mean).T).T
        sd = v.std(axis=0)
        inp = ICAInput(n_bins=self.n_bins)
        inp.mixing_ = np.linalg.inv(res.W[0]) * sd[None, :]
        inp.mean_ = e_mean
        inp.sources_ = v / sd
        inp.method_ = "natural-gradient"
        inp.densities_ = [HistogramDensity.fit(s, n_bins=self.n_bins) for s in inp.sources_.T]
        self.A_ = a
        self.input_ = inp
        self.residuals_ = resid
        self.raw_spectral_radius_ = raw
        self.spectral_radius_ = spectral_radius(companion(a))
        self.shrink_ = shrink
        self.beta_ = res.beta
        self.demixing_filter_ = demixing_from_ar(a, inp.mixing_)
        self.log_likelihood_ = float(res.objective[-1])
        self.n_iter_ = int(res.n_iter)
        self.converged_ = bool(res.converged)
        return self

    @property
    def C_(self) -> np.ndarray:
        """Output map of the companion state, ``y - mu = C x``: shape (n_joints, dim * order)."""
        self._check_fitted()
        dim = self.components_.shape[1]
        return np.hstack([self.components_, np.zeros((self.components_.shape[0], dim * (self.order_ - 1)))])

    @property
    def mixing_filter_(self) -> np.ndarray:
        """Markov parameters ``C A^(k-1) B``, k = 1..n_lags, in the modelled space: (n_lags, dim, dim)."""
        self._check_fitted()
        return impulse_response(self.A_, self.B_, int(self.n_lags))

    def score(self, series: AngleSeries, *, ks: Sequence[int] = (1, 5, 15)) -> dict[str, Any]:
        """:meth:`ARModel.score` plus ``dependence``: :func:`lagged_dependence` of the recovered inputs.

        ``dependence`` is the mean absolute correlation of the inputs (and of their squares) across
        components and lags 0..``n_lags`` (0 for independent white inputs, up to ~0.8/sqrt(n_frames)).
        """
        out = super().score(series, ks=ks)
        p = self.order_
        z = (series.values - self.mean_) @ self.components_
        if z.shape[0] > p + self.n_lags + 2:
            phi, tgt = _lagged(z, p)
            src = self.input_.sources(tgt - phi @ self.A_.T)
            out["dependence"] = lagged_dependence(src, int(self.n_lags))
        else:
            out["dependence"] = float("nan")
        return out

    def summary(self) -> dict[str, Any]:
        """:meth:`ARModel.summary` plus the deconvolution's convergence and source shapes."""
        out = super().summary()
        out.update({"kind": self.kind, "n_iter": self.n_iter_, "converged": self.converged_,
                    "beta": [float(b) for b in self.beta_], "log_likelihood": self.log_likelihood_})
        return out

    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params, arrays = super()._get_state()
        params.update({"n_iter": self.n_iter_, "converged": self.converged_,
                       "log_likelihood": self.log_likelihood_})
        arrays.update({"beta": self.beta_, "demixing": self.demixing_filter_,
                       "two_stage_A": self.two_stage_A_, "two_stage_B": self.two_stage_B_})
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        super()._set_state(params, arrays)
        self.n_iter_ = int(params["n_iter"])
        self.converged_ = bool(params["converged"])
        self.log_likelihood_ = float(params["log_likelihood"])
        self.beta_ = arrays["beta"]
        self.demixing_filter_ = arrays["demixing"]
        self.two_stage_A_ = arrays["two_stage_A"]
        self.two_stage_B_ = arrays["two_stage_B"]
