"""`SubspaceLDS`: Gaussian (or ICA-input) linear dynamical system by stochastic subspace identification.

Innovation form about the mean: ``x(t+1) = A x(t) + K e(t)``, ``y(t) = C x(t) + e(t) + mu``, identified
output-only by :func:`~vid2gait.models._subspace_id.ssi_stochastic` (the paper's section 3.1 Gaussian
model). With ``input='ica'`` the innovations are split by static ICA, ``e = B v``, as for the AR model.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import SequenceTooShortError
from ..series import AngleSeries
from ._base import as_series_list
from ._input import GaussianInput, ICAInput, InputDrivenModel, input_from_state
from ._linear import eigen_summary, pca_basis, prepare_series, spectral_radius
from ._random import RandomStateLike, fit_generator
from ._scoring import prediction_scores
from ._subspace_id import ssi_stochastic

__all__ = ["SubspaceLDS"]

logger = logging.getLogger(__name__)


class SubspaceLDS(InputDrivenModel):
    """Linear dynamical system identified by stochastic subspace identification (CVA weights).

    Parameters
    ----------
    order : int, optional
        State dimension. ``None`` chooses it from the canonical correlations ``singular_values_``
        (:func:`~vid2gait.models._subspace_id.choose_order`: BIC on the one-step prediction error of
        the canonical states, stopping early once less than ``order_tol`` of the variance is left).
    order_tol : float, default 0.01
        Fraction of output variance left unexplained at which the order search stops (0: BIC only).
        Smooth gait data are nearly deterministic, and BIC alone then picks dozens of states and an
        unstable ``A``.
    input : {'gaussian', 'ica'}, default 'gaussian'
        Innovations Gaussian with covariance ``innovation_cov_``, or split by static ICA into
        ``B_`` and independent sources with histogram/KDE densities (beyond the paper).
    horizon : int, optional
        Block rows of the future Hankel matrix; the largest identifiable order is
        ``(horizon - 1) * n_joints``. Default: ``n_frames / (3 n_joints + 2)`` (keeps the Hankel matrix
        at least 1.5 times as wide as it is tall on short gaits), clipped to 2..5. Longer horizons add
        variance: on 200 random 6-state, 4-output systems with 2000 samples (scripts/bench_models.py
        part a) the mean eigenvalue error is 0.055 at horizon 5 and 0.064 at 6.
    past : int, optional
        Block rows of the past Hankel matrix (default ``horizon``): the Kalman states are projections
        on ``past`` past frames.
    n_components : int or float, optional
        Identify the system on the leading principal components of the angles (an int, or the
        fraction of variance kept), so that short series (runs of 36-46 frames at 30 Hz) fill the
        Hankel matrix. ``C_``, ``K_`` and ``innovation_cov_`` are mapped back to the joints; the input
        model (``B_``, sources) lives in the component space. ``None``: every joint.
    stable : bool, default True
        Pull eigenvalues of ``A`` above ``max_radius`` onto that circle (``A = V diag(l) V^-1``), before
        the noise covariances are estimated.
    max_radius : float, default 0.995
    density : {'histogram', 'kde'}, default 'histogram'
    n_bins : int, optional
    ica_restarts : int, default 4
    max_sd_ratio : float or None, default 1.5
        Bound on the stationary output sd (the input drawn as the training innovations) over the
        data's sd, every joint: a model past it is identified again with its eigenvalues capped at a
        smaller radius (``_bounded.BOUND_RADII``), or refused with ``UnboundedModelError`` if no cap
        brings it within. 1.5: the fits that left the data's range on the issue's 16 series were at
        1.9-3.3, the others at 0.6-1.0; on 44 longer walks a bound of 1.0 capped 12 fits and damped
        their stride (held-out gap +0.04), 1.5 leaves the stride as it was (docs/synthesis.md); None:
        no bound.
    max_range_ratio : float or None, default None (the registry's gait kinds: 1.0, ``GAIT_RANGE``)
        Bound on :func:`_bounded.range_ratio`: the stationary reach (``|mean - centre| + 4 sd``) over
        the data's half range plus 45 degrees, every joint; handled as ``max_sd_ratio`` (caps, then
        ``UnboundedModelError`` naming the series' length). The sd bound alone let 4-7 of 17 short
        series (sd ratio up to 1.5, reach at 3 sd 1.19-1.23) leave the range in 600-frame syntheses:
        over a stride a gait spans +-1.4 of its sds, a synthesis 3-4 (docs/synthesis.md, round 4).
        The registry's ``lds``/``lds-ica`` use 0.89 (``GAIT_RANGE_LDS``). None: no bound.

    Attributes
    ----------
    order_, horizon_, past_ : int
    mean_ : ndarray of shape (n_joints,)
    A_ : ndarray of shape (order, order)
    C_ : ndarray of shape (n_joints, order)
    K_ : ndarray of shape (order, n_joints)
        Steady-state Kalman gain.
    innovation_cov_ : ndarray of shape (n_joints, n_joints)
    singular_values_ : ndarray of shape (min(horizon, past) * n_joints,)
        Canonical correlations between past and future outputs.
    residuals_ : ndarray of shape (n_rows, dim)
        Training innovations (after a burn-in of ``horizon`` frames per series), in the component
        space (``dim = n_joints`` without ``n_components``).
    components_ : ndarray of shape (n_joints, dim)
    B_, sources_, densities_
        As for :class:`ARModel` (``B_ = chol(innovation_cov_)`` for Gaussian input).
    spectral_radius_, raw_spectral_radius_ : float
    initial_ : ndarray of shape (horizon, n_joints)
        First frames of the first training series: ``simulate`` starts with them.
    """

    kind = "lds"
    format_version = 1

    def __init__(
        self,
        order: int | None = None,
        *,
        input: str = "gaussian",
        horizon: int | None = None,
        past: int | None = None,
        order_tol: float = 0.01,
        n_components: int | float | None = None,
        stable: bool = True,
        max_radius: float = 0.995,
        density: str = "histogram",
        n_bins: int | None = None,
        ica_restarts: int = 4,
        random_state: RandomStateLike = None,
        max_sd_ratio: float | None = 1.5,
        max_range_ratio: float | None = None,
    ) -> None:
        self.order = order
        self.input = input
        self.horizon = horizon
        self.past = past
        self.order_tol = order_tol
        self.n_components = n_components
        self.stable = stable
        self.max_radius = max_radius
        self.density = density
        self.n_bins = n_bins
        self.ica_restarts = ica_restarts
        self.random_state = random_state
        self.max_sd_ratio = max_sd_ratio
        self.max_range_ratio = max_range_ratio

    def _who(self) -> str:
        return f"SubspaceLDS(order={self.order}, horizon={self.horizon}, past={self.past})"

    def fit(
        self, series: AngleSeries | Sequence[AngleSeries], *, rng: np.random.Generator | int | None = None
    ) -> SubspaceLDS:
        """Identify the model from one series or several (Hankel columns never straddle two series).

        Raises
        ------
        SequenceTooShortError
            If the frames cannot fill a Hankel matrix 1.5 times as wide as tall (both numbers given).
        NonFiniteError, ValueError
            NaN angles, constant joints or invalid hyperparameters.
        """
        if self.input not in ("gaussian", "ica"):
            raise ValueError(f"SubspaceLDS input must be 'gaussian' or 'ica'; got {self.input!r}")
        gen = fit_generator(rng, self.random_state)
        items = as_series_list(series)
        basis = None
        if self.n_components is not None:
            items = prepare_series(items, min_frames_each=2, min_total=2, who="SubspaceLDS")
            stacked = np.vstack([s.values for s in items])
            basis = pca_basis(stacked - stacked.mean(axis=0), self.n_components, who="SubspaceLDS")
        m = items[0].n_joints if basis is None else basis.shape[1]
        total = sum(s.n_frames for s in items)
        if self.horizon is not None:
            i = int(self.horizon)
        else:
            i = int(np.clip(total // (3 * m + 2), 2, 5))
        if i < 2:
            raise ValueError(f"SubspaceLDS horizon must be >= 2; got {i}")
        p = i if self.past is None else int(self.past)
        if p < 1:
            raise ValueError(f"SubspaceLDS past must be >= 1; got {p}")
        if self.order is not None and not 1 <= int(self.order) <= (i - 1) * m:
            raise ValueError(
                f"SubspaceLDS order must be in 1..{(i - 1) * m} for horizon {i} on {m} joints; "
                f"got {self.order}; raise horizon")
        # Hankel columns >= 1.5 x rows: sum(n_k - (p + i) + 1) >= 1.5 (p + i) m
        rows = p + i
        need = math.ceil(1.5 * rows * m) + len(items) * (rows - 1)
        who = f"SubspaceLDS(horizon={i})" if p == i else f"SubspaceLDS(horizon={i}, past={p})"
        if basis is None:
            items = prepare_series(items, min_frames_each=rows, min_total=need, who=who)
            basis = np.eye(m)
        elif total < need or min(s.n_frames for s in items) < rows:
            raise SequenceTooShortError(
                f"{who} on {m} principal components needs at least {need} frames "
                f"(and {rows} per series); got {total}")
        mean = np.mean(np.vstack([s.values for s in items]), axis=0)
        ys = [(s.values - mean) @ basis for s in items]
        res = ssi_stochastic(ys, horizon=i, past=p, order=self.order, order_tol=float(self.order_tol),
                             max_radius=self.max_radius if self.stable else None)
        self._set_system(res, basis, mean, items, i, p)
        if self.max_sd_ratio is not None or self.max_range_ratio is not None:
            from ._bounded import bound_system

            bound_system(self, ys, items, _float_or_none(self.max_sd_ratio),
                         _float_or_none(self.max_range_ratio))
        inp: GaussianInput
        if self.input == "ica":
            inp = ICAInput(density=self.density, n_bins=self.n_bins, restarts=self.ica_restarts)
        else:
            inp = GaussianInput()
        inp.fit(self.residuals_, rng=gen)
        self.input_ = inp
        return self

    def _set_system(self, res: Any, basis: np.ndarray, mean: np.ndarray, items: list[AngleSeries], i: int,
                    p: int) -> None:
        """The identified system's attributes (joint space) and its training innovations."""
        self.horizon_, self.past_, self.order_ = i, p, res.order
        self.mean_ = mean
        self.components_ = basis
        self.A_ = np.ascontiguousarray(res.A)
        self.C_ = np.ascontiguousarray(basis @ res.C)
        self.K_ = np.ascontiguousarray(res.K @ basis.T)
        self.innovation_cov_ = np.ascontiguousarray(basis @ res.innovation_cov @ basis.T)
        self.singular_values_ = res.singular_values
        self.raw_spectral_radius_ = res.raw_spectral_radius
        self.spectral_radius_ = spectral_radius(res.A)
        self.fps_ = items[0].fps
        self.joint_names_ = items[0].joint_names
        self.initial_ = np.array(items[0].values[:i])
        innov = [self._innovations(s.values - mean)[i:] @ basis for s in items]
        self.residuals_ = np.vstack(innov)

    # ------------------------------------------------------------------ filtering
    def _filter(self, y0: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Predicted states ``x(t | t-1)`` for t = 0..n (shape (n + 1, order)) of centred outputs.

        ``x(t+1) = F x(t) + K y(t)`` with ``F = A - K C``, run mode by mode (``F = V diag(l) V^-1``,
        one first-order recursion per eigenvalue via ``scipy.signal.lfilter``); a plain loop when
        ``V`` is ill-conditioned.
        """
        from scipy.signal import lfilter

        a, c, k = self.A_, self.C_, self.K_
        f = a - k @ c
        n_s = a.shape[0]
        x_init = np.zeros(n_s) if x0 is None else np.asarray(x0, dtype=float)
        u = np.vstack([y0 @ k.T, np.zeros((1, n_s))])
        lam, v = np.linalg.eig(f)
        if np.linalg.cond(v) < 1e6:
            w_u = u @ np.linalg.inv(v).T
            w0 = np.linalg.solve(v, x_init)
            w = np.empty(w_u.shape, dtype=complex)
            powers = np.arange(u.shape[0])
            for j in range(n_s):
                w[:, j] = lfilter([0.0, 1.0], [1.0, -lam[j]], w_u[:, j])
                if w0[j] != 0:  # free response of the initial state (none from the zero state)
                    w[:, j] += w0[j] * lam[j] ** powers
            return np.real(w @ v.T)
        x = np.zeros((u.shape[0], n_s))
        x[0] = x_init
        for t in range(y0.shape[0]):
            x[t + 1] = f @ x[t] + u[t]
        return x

    def _innovations(self, y0: np.ndarray) -> np.ndarray:
        x = self._filter(y0)
        return y0 - x[:-1] @ self.C_.T

    def predict(self, series: AngleSeries, *, k: int = 1) -> np.ndarray:
        """k-step-ahead Kalman predictions ``y(t | t-k) = C A^(k-1) x(t-k+1 | t-k) + mu``.

        The steady-state filter starts from the mean; rows ``t < horizon + k - 1`` are NaN (burn-in).

        Returns
        -------
        ndarray of shape (n_frames, n_joints)
            Radians.
        """
        self._check_fitted()
        if tuple(series.joint_names) != tuple(self.joint_names_):
            raise ValueError(
                f"series joints {list(series.joint_names)} differ from the model's {list(self.joint_names_)}")
        k = int(k)
        if k < 1:
            raise ValueError(f"predict needs k >= 1; got {k}")
        y0 = series.values - self.mean_
        n = y0.shape[0]
        x = self._filter(y0)
        out = np.full((n, self.mean_.size), np.nan)
        start = self.horizon_ + k - 1
        if n <= start:
            return out
        m_k = self.C_ @ np.linalg.matrix_power(self.A_, k - 1)
        # x[t - k + 1] is x(t-k+1 | t-k)
        out[start:] = x[start - k + 1 : n - k + 1] @ m_k.T + self.mean_
        return out

    # ------------------------------------------------------------------ fitted views
    def simulate(
        self,
        n_frames: int,
        *,
        rng: np.random.Generator | int | None = None,
        initial: np.ndarray | AngleSeries | None = None,
    ) -> AngleSeries:
        """Synthesize ``n_frames`` frames.

        The output begins with ``initial`` (default ``initial_``, the first ``horizon`` training frames);
        the Kalman filter run over them gives the state the simulation continues from, with innovations
        drawn from the input model.

        Parameters
        ----------
        n_frames : int
        rng : int, numpy.random.Generator or None
        initial : ndarray of shape (n_initial, n_joints) or AngleSeries, optional
        """
        n_frames, init = self._simulation_start(n_frames, initial)
        if init.ndim != 2 or init.shape[1] != self.mean_.size or not np.isfinite(init).all():
            raise ValueError(
                f"initial must be finite with shape (n_initial, {self.mean_.size}); got {init.shape}")
        rng = np.random.default_rng(rng)
        n0 = init.shape[0]
        x = self._filter(init - self.mean_)[-1]
        n_new = max(n_frames - n0, 0)
        e = self.input_.sample(n_new, rng=rng) @ self.components_.T
        y = np.empty((n_new, self.mean_.size))
        for t in range(n_new):
            y[t] = self.C_ @ x + e[t]
            x = self.A_ @ x + self.K_ @ e[t]
        out = np.vstack([init, y + self.mean_])[:n_frames]
        return AngleSeries(values=out, fps=self.fps_, joint_names=self.joint_names_)

    def score(self, series: AngleSeries, *, ks: Sequence[int] = (1, 5, 15)) -> dict[str, Any]:
        """Scores on ``series`` (no refit): as :meth:`ARModel.score`."""
        self._check_fitted()
        return prediction_scores(self, series, ks)

    def summary(self) -> dict[str, Any]:
        """Order, horizon, spectral radius, eigenvalues and leading canonical correlations."""
        self._check_fitted()
        return {
            "kind": self.kind, "order": self.order_, "horizon": self.horizon_, "past": self.past_,
            "input": self.input,
            "spectral_radius": self.spectral_radius_, "raw_spectral_radius": self.raw_spectral_radius_,
            "stable": bool(self.spectral_radius_ < 1), "ica_method": getattr(self.input_, "method_", None),
            "eigenvalues": eigen_summary(self.A_, self.fps_),
            "singular_values": [float(s) for s in self.singular_values_[: max(self.order_ + 4, 8)]],
        }

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        ip, ia = self.input_.get_state()
        params = {"order_": self.order_, "horizon_": self.horizon_, "past_": self.past_, "fps": self.fps_,
                  "joint_names": list(self.joint_names_), "raw_spectral_radius": self.raw_spectral_radius_,
                  "input": ip}
        arrays = {"mean": self.mean_, "A": self.A_, "C": self.C_, "K": self.K_,
                  "innovation_cov": self.innovation_cov_, "singular_values": self.singular_values_,
                  "residuals": self.residuals_, "initial": self.initial_, "components": self.components_}
        arrays.update({f"input_{k}": v for k, v in ia.items()})
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.order_ = int(params["order_"])
        self.horizon_ = int(params["horizon_"])
        self.past_ = int(params.get("past_", self.horizon_))  # models saved before `past` existed
        self.fps_ = float(params["fps"])
        self.joint_names_ = tuple(params["joint_names"])
        self.raw_spectral_radius_ = float(params["raw_spectral_radius"])
        for name in ("mean", "C", "K", "innovation_cov", "singular_values", "residuals", "initial",
                     "components"):
            setattr(self, name + "_", arrays[name])
        self.input_ = input_from_state(
            params["input"], {k[6:]: v for k, v in arrays.items() if k.startswith("input_")})
        self.A_ = arrays["A"]
        self.spectral_radius_ = spectral_radius(self.A_)
        if not math.isfinite(self.spectral_radius_):  # pragma: no cover - defensive
            raise ValueError("loaded SubspaceLDS has a non-finite A")


def _float_or_none(value: float | None) -> float | None:
    return None if value is None else float(value)
