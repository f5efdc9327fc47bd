"""`ARModel`: the paper's autoregressive gait model (section 3.3), y(t+1) = A y(t) + B v(t) about the mean.

A is the least-squares estimate of eq. 15; order p > 1 stacks the state (companion form). The input is
Gaussian (``B = chol(cov(e))``) or, as in the paper, split by static ICA of the residuals into a mixing
``B`` and independent sources with histogram densities.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import listed
from ..series import AngleSeries
from ._ar_order import ar_least_squares, bic_order, holdout_order, lagged
from ._base import as_series_list
from ._input import GaussianInput, ICAInput, InputDrivenModel, input_from_state
from ._linear import companion, eigen_summary, pca_basis, prepare_series, spectral_radius
from ._random import RandomStateLike, fit_generator
from ._scoring import prediction_scores

__all__ = ["ARModel"]

logger = logging.getLogger(__name__)


_lagged = lagged  # used by DynamicICA


class ARModel(InputDrivenModel):
    """Vector autoregressive gait model with Gaussian or ICA (non-Gaussian) input.

    ``y(t) - mu = sum_{i=1..p} A_i (y(t-i) - mu) + B v(t)``. For ``p = 1`` this is eq. 14 of the paper
    and ``A_`` is the least-squares solution of eq. 15; higher orders stack the state
    ``x(t) = [y(t); ...; y(t-p+1)]`` (companion form).

    Parameters
    ----------
    order : int or 'auto', default 1
        AR order p. ``'auto'`` picks p in 1..``max_order`` by ``order_criterion``.
    order_criterion : {'bic', 'holdout'}, default 'bic'
        How ``order='auto'`` chooses: ``'bic'`` minimises ``N log det(Sigma_p) + log(N) dim^2 p``
        among the orders with at least 3 regression rows per coefficient of an equation;
        ``'holdout'`` fits each order on the first 75 % of every series and keeps the one with the
        smallest mean RMS error of 1-, 5- and 15-step predictions of the last 25 % (this targets the
        gait's long-range dynamics: its periodicity), among the orders the heads can support.
    input : {'gaussian', 'ica'}, default 'gaussian'
        ``'gaussian'``: ``B = chol(cov(e))``, ``v ~ N(0, I)``. ``'ica'``: static ICA of the residuals,
        one density per source (the paper, section 3.3).
    stable : bool, default True
        If the fitted companion matrix has spectral radius above ``max_radius``, scale the lag-i
        coefficients by ``c^i`` with ``c = max_radius / radius``; this multiplies every eigenvalue by
        ``c`` (so the radius becomes ``max_radius``) and keeps each mode's frequency. Residuals are then
        recomputed with the scaled coefficients.
    max_radius : float, default 0.995
        Largest eigenvalue modulus kept when ``stable``.
    max_range_ratio : float or None, default None (the registry's gait kinds: 1.0, ``GAIT_RANGE``)
        Bound on the syntheses' stationary reach (``|mean - centre| + 4 sd`` per joint, the input
        drawn as the residuals) over the data's half range plus 45 degrees: past it the lags are
        scaled to smaller radii (``_bounded.BOUND_RADII``), or the fit is refused with
        ``UnboundedModelError`` naming the series' length (``_bounded.bound_ar_lags``); None: none.
    ridge : float, default 0.0
        Tikhonov regularisation, relative: ``ridge * trace(G) / dim(G)`` is added to the regressors'
        Gram matrix ``G`` (0 gives eq. 15 exactly).
    n_components : int or float, optional
        Fit the AR on the first principal components of the angles: an int is the number kept, a
        float in (0, 1) the fraction of variance kept. Keeps ``dim * order`` small against short
        series. ``None`` models every joint.
    density : {'histogram', 'kde'}, default 'histogram'
        Source densities for ``input='ica'``.
    n_bins : int, optional
        Histogram bins (default Freedman-Diaconis).
    ica_restarts : int, default 4
        FastICA restarts (python-picard competes too).
    max_order : int, default 6
        Largest order tried by ``order='auto'``.
    random_state : int, numpy.random.Generator, RandomState or None, default None
        Seeds the fit's random draws (the ICA restarts) when ``fit`` is given no ``rng``
        (scikit-learn's convention; :func:`make_model` makes models with a fixed seed).

    Attributes
    ----------
    order_ : int
    mean_ : ndarray of shape (n_joints,)
    A_ : ndarray of shape (dim, dim * order)
        ``[A_1, ..., A_p]``; ``dim = n_joints`` unless ``n_components`` is set.
    components_ : ndarray of shape (n_joints, dim)
        Orthonormal basis of the modelled space (identity without ``n_components``).
    residuals_ : ndarray of shape (n_rows, dim)
    noise_cov_ : ndarray of shape (dim, dim)
    B_ : ndarray of shape (dim, dim)
    sources_ : ndarray of shape (n_rows, dim)
        Input ``v`` of the training residuals (unit variance).
    densities_ : list
        Per-source densities (standard normal for ``input='gaussian'``).
    spectral_radius_ : float
        Of the companion matrix, after the stability fix.
    raw_spectral_radius_ : float
        Before it.
    initial_ : ndarray of shape (order, n_joints)
        First frames of the first training series (radians): where ``simulate`` starts.

    Examples
    --------
    >>> import numpy as np
    >>> from vid2gait import AngleSeries
    >>> t = np.arange(200) / 30
    >>> y = np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])
    >>> y = y + 0.01 * np.random.default_rng(0).normal(size=y.shape)
    >>> s = AngleSeries(y, fps=30, joint_names=["left_hip", "right_hip"])
    >>> m = ARModel(order=2).fit(s, rng=0)
    >>> m.simulate(50, rng=0).n_frames
    50
    """

    kind = "ar"
    format_version = 1

    def __init__(
        self,
        order: int | str = 1,
        *,
        input: str = "gaussian",
        order_criterion: str = "bic",
        stable: bool = True,
        max_radius: float = 0.995,
        ridge: float = 0.0,
        n_components: int | float | None = None,
        density: str = "histogram",
        n_bins: int | None = None,
        ica_restarts: int = 4,
        max_order: int = 6,
        random_state: RandomStateLike = None,
        max_range_ratio: float | None = None,
    ) -> None:
        self.order = order
        self.input = input
        self.order_criterion = order_criterion
        self.stable = stable
        self.max_radius = max_radius
        self.ridge = ridge
        self.n_components = n_components
        self.density = density
        self.n_bins = n_bins
        self.ica_restarts = ica_restarts
        self.max_order = max_order
        self.random_state = random_state
        self.max_range_ratio = max_range_ratio

    # ------------------------------------------------------------------ fitting
    def _check_params(self) -> None:
        if self.order != "auto" and not (isinstance(self.order, int | np.integer) and self.order >= 1):
            raise ValueError(f"ARModel order must be a positive int or 'auto'; got {self.order!r}")
        if self.input not in ("gaussian", "ica"):
            raise ValueError(f"ARModel input must be 'gaussian' or 'ica'; got {self.input!r}")
        if not 0 < self.max_radius < 1:
            raise ValueError(f"ARModel max_radius must be in (0, 1); got {self.max_radius!r}")
        if self.density not in ("histogram", "kde"):
            raise ValueError(f"ARModel density must be 'histogram' or 'kde'; got {self.density!r}")
        if getattr(self, "order_criterion", "bic") not in ("bic", "holdout"):
            raise ValueError(
                f"ARModel order_criterion must be 'bic' or 'holdout'; got {self.order_criterion!r}")

    def _who(self) -> str:
        return f"ARModel(order={self.order})"

    def fit(
        self,
        series: AngleSeries | Sequence[AngleSeries],
        *,
        rng: np.random.Generator | int | None = None,
    ) -> ARModel:
        """Fit on one series or several (same joints and fps; no regression across their boundaries).

        Parameters
        ----------
        series : AngleSeries or sequence of AngleSeries
            Finite angles, shape (n_frames, n_joints) each.
        rng : int, numpy.random.Generator, RandomState or None
            Seeds the ICA restarts (``input='ica'``); default the model's ``random_state``. The same
            data and seed give the same model bit for bit.

        Raises
        ------
        SequenceTooShortError
            If there are fewer frames than the order and number of joints need (both numbers given).
        NonFiniteError
            If a series has NaN.
        ValueError
            If a joint is constant, or a hyperparameter is invalid.
        """
        self._check_params()
        gen = fit_generator(rng, self.random_state)
        p_min = 1 if self.order == "auto" else int(self.order)
        items = as_series_list(series)
        need = items[0].n_joints * p_min + 1 + p_min * len(items)
        items = prepare_series(items, min_frames_each=p_min + 2, min_total=need, who=self._who())
        mean = np.mean(np.vstack([s.values for s in items]), axis=0)
        centred = [s.values - mean for s in items]
        basis = self._basis(np.vstack(centred))
        zs = [c @ basis for c in centred]
        p = self._choose_order(zs) if self.order == "auto" else int(self.order)
        a = self._least_squares(zs, p)
        raw = spectral_radius(companion(a))
        shrink = 1.0
        if self.stable and raw > self.max_radius:
            shrink = self.max_radius / raw
            dim = a.shape[0]
            for i in range(p):
                a[:, i * dim : (i + 1) * dim] *= shrink ** (i + 1)
            logger.info("ARModel: spectral radius %.4f > %.4f; lag coefficients scaled by c^i, c=%.4f",
                        raw, self.max_radius, shrink)
        a = self._bounded(a, zs, mean, basis, items)
        resid = np.vstack([tgt - phi @ a.T for phi, tgt in (_lagged(z, p) for z in zs)])
        inp: GaussianInput
        if self.input == "ica":
            inp = ICAInput(density=self.density, n_bins=self.n_bins, restarts=self.ica_restarts)
        else:
            inp = GaussianInput()
        inp.fit(resid, rng=gen)
        self.order_ = p
        self.mean_ = mean
        self.components_ = basis
        self.A_ = a
        self.residuals_ = resid
        self.input_ = inp
        self.raw_spectral_radius_ = raw
        self.spectral_radius_ = spectral_radius(companion(a))
        self.shrink_ = shrink
        self.initial_ = np.array(items[0].values[:p])
        self.fps_ = items[0].fps
        self.joint_names_ = items[0].joint_names
        return self

    def _bounded(self, a: np.ndarray, zs: list[np.ndarray], mean: np.ndarray, basis: np.ndarray,
                 items: list[AngleSeries]) -> np.ndarray:
        """``a``, or its lags scaled until the syntheses' reach is within ``max_range_ratio``
        (``_bounded.bound_ar_lags``; raises ``UnboundedModelError`` where no radius cap does)."""
        limit = getattr(self, "max_range_ratio", None)  # models loaded from files before it existed
        if limit is None:
            return a
        from ._bounded import bound_ar_lags

        rows = [lagged(z, a.shape[1] // a.shape[0]) for z in zs]
        phi, y = np.vstack([r[0] for r in rows]), np.vstack([r[1] for r in rows])
        return bound_ar_lags(a, phi, y, mean, basis, items, float(limit), self._who())

    def _basis(self, y0: np.ndarray) -> np.ndarray:
        return pca_basis(y0, self.n_components, who="ARModel")

    def _least_squares(self, zs: list[np.ndarray], p: int) -> np.ndarray:
        return ar_least_squares(zs, p, ridge=float(self.ridge))

    def _choose_order(self, zs: list[np.ndarray]) -> int:
        if getattr(self, "order_criterion", "bic") == "holdout":
            return holdout_order(zs, max_order=int(self.max_order), ridge=float(self.ridge),
                                 max_radius=float(self.max_radius) if self.stable else None)
        return bic_order(zs, max_order=int(self.max_order), ridge=float(self.ridge))

    # ------------------------------------------------------------------ fitted views
    @property
    def noise_cov_(self) -> np.ndarray:
        self._check_fitted()
        return np.cov(self.residuals_, rowvar=False, bias=True).reshape(self.A_.shape[0], -1)

    @property
    def companion_(self) -> np.ndarray:
        """Companion matrix of ``A_``, shape (dim * order, dim * order)."""
        self._check_fitted()
        return companion(self.A_)

    # ------------------------------------------------------------------ use
    def simulate(
        self,
        n_frames: int,
        *,
        rng: np.random.Generator | int | None = None,
        initial: np.ndarray | AngleSeries | None = None,
    ) -> AngleSeries:
        """Synthesize ``n_frames`` frames, starting from ``initial`` (default: ``initial_``).

        Parameters
        ----------
        n_frames : int
        rng : int, numpy.random.Generator or None
        initial : ndarray of shape (order, n_joints) or AngleSeries, optional
            The first ``order`` frames (radians); the output begins with them.

        Returns
        -------
        AngleSeries
            Shape (n_frames, n_joints), the training fps and joint names.
        """
        n_frames, init = self._simulation_start(n_frames, initial)
        p = self.order_
        if init.shape != (p, self.mean_.size):
            raise ValueError(
                f"initial must have shape ({p}, {self.mean_.size}) (order, n_joints); got {init.shape}")
        rng = np.random.default_rng(rng)
        basis = self.components_
        z = np.zeros((max(n_frames, p), basis.shape[1]))
        z[:p] = (init - self.mean_) @ basis
        e = self.input_.sample(max(n_frames - p, 0), rng=rng)
        a_lags = [self.A_[:, i * basis.shape[1] : (i + 1) * basis.shape[1]] for i in range(p)]
        for t in range(p, n_frames):
            z[t] = sum(a_lags[i] @ z[t - 1 - i] for i in range(p)) + e[t - p]
        y = z[:n_frames] @ basis.T + self.mean_
        y[: min(p, n_frames)] = init[: min(p, n_frames)]
        return AngleSeries(values=y, fps=self.fps_, joint_names=self.joint_names_)

    def predict(self, series: AngleSeries, *, k: int = 1) -> np.ndarray:
        """k-step-ahead predictions from the true past frames.

        Row t predicts frame t from frames ``t-k, t-k-1, ...`` (the deterministic part iterated k
        times); NaN for the first ``order + k - 1`` frames.

        Returns
        -------
        ndarray of shape (n_frames, n_joints)
            Radians.
        """
        self._check_fitted()
        self._check_joints(series)
        k = int(k)
        if k < 1:
            raise ValueError(f"predict needs k >= 1; got {k}")
        p, basis = self.order_, self.components_
        dim = basis.shape[1]
        z = (series.values - self.mean_) @ basis
        n = z.shape[0]
        out = np.full((n, self.mean_.size), np.nan)
        if n < p + k:
            return out
        states = np.hstack([z[p - 1 - i : n - k - i] for i in range(p)])  # state at s = p-1 .. n-1-k
        ck = np.linalg.matrix_power(companion(self.A_), k)
        pred = states @ ck[:dim].T
        out[p - 1 + k :] = pred @ basis.T + self.mean_
        return out

    def _check_joints(self, series: AngleSeries) -> None:
        if tuple(series.joint_names) != tuple(self.joint_names_):
            raise ValueError(
                f"series joints {listed(series.joint_names)} differ from the model's "
                f"{listed(self.joint_names_)}")

    def score(self, series: AngleSeries, *, ks: Sequence[int] = (1, 5, 15)) -> dict[str, Any]:
        """Scores on ``series`` with this model (no refit).

        Returns
        -------
        dict
            ``residual_rms_deg`` (one-step RMS error, degrees), ``kl`` (mean over sources of the
            histogram KL between the series' inputs and the model's input densities, nats; see
            :func:`vid2gait.evaluate.kl_divergence`) and ``prediction_rms_deg`` ({k: RMS degrees}).
        """
        self._check_fitted()
        return prediction_scores(self, series, ks)

    def summary(self) -> dict[str, Any]:
        """Order, spectral radius (before and after the stability fix) and eigenvalues, for ``fit.json``."""
        self._check_fitted()
        return {
            "kind": self.kind, "order": self.order_, "input": self.input, "dim": int(self.A_.shape[0]),
            "spectral_radius": self.spectral_radius_, "raw_spectral_radius": self.raw_spectral_radius_,
            "stable": bool(self.spectral_radius_ < 1), "ica_method": getattr(self.input_, "method_", None),
            "eigenvalues": eigen_summary(self.companion_, self.fps_),
        }

    # ------------------------------------------------------------------ persistence
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        ip, ia = self.input_.get_state()
        params = {"order_": self.order_, "fps": self.fps_, "joint_names": list(self.joint_names_),
                  "raw_spectral_radius": self.raw_spectral_radius_, "shrink": self.shrink_, "input": ip}
        arrays = {"mean": self.mean_, "A": self.A_, "components": self.components_,
                  "residuals": self.residuals_, "initial": self.initial_}
        arrays.update({f"input_{k}": v for k, v in ia.items()})
        return params, arrays

    def _set_state(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.order_ = int(params["order_"])
        self.fps_ = float(params["fps"])
        self.joint_names_ = tuple(params["joint_names"])
        self.raw_spectral_radius_ = float(params["raw_spectral_radius"])
        self.shrink_ = float(params["shrink"])
        self.mean_ = arrays["mean"]
        self.components_ = arrays["components"]
        self.residuals_ = arrays["residuals"]
        self.initial_ = arrays["initial"]
        self.input_ = self._input_from_state(
            params["input"], {k[6:]: v for k, v in arrays.items() if k.startswith("input_")})
        self.A_ = arrays["A"]
        self.spectral_radius_ = spectral_radius(companion(self.A_))

    def _input_from_state(self, state: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
        """The input model of a saved state (a subclass with its own input kind overrides this)."""
        return input_from_state(state, arrays)
