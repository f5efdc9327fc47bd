"""Input models of the linear gait models: e = B v with v Gaussian, or ICA sources with learned densities.

``GaussianInput``: ``B = chol(cov(e))``, ``v ~ N(0, I)``. ``ICAInput`` (paper, section 3.3): static ICA of
the (centred) residuals ``e = B v`` into the mixing ``B`` and unit-variance independent sources ``v``, one
density per source (histogram with Freedman-Diaconis bins, or a Gaussian KDE), sampled independently.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._base import GaitModel
from ._densities import GaussianDensity, HistogramDensity, KDEDensity, density_from_state
from ._ica import fit_ica

Density = GaussianDensity | HistogramDensity | KDEDensity

__all__ = ["GaussianInput", "ICAInput", "InputDrivenModel", "input_from_state"]


class GaussianInput:
    """Gaussian input: ``e = B v``, ``B`` the Cholesky factor of the residual covariance, ``v ~ N(0, I)``.

    Attributes (after ``fit``)
    --------------------------
    mixing_ : ndarray of shape (dim, dim)
    mean_ : ndarray of shape (dim,)
        Zero (residuals of a least-squares fit about the mean are centred by construction).
    densities_ : list of GaussianDensity
    """

    kind = "gaussian"

    def fit(self, residuals: np.ndarray, *, rng: np.random.Generator | int | None = None) -> GaussianInput:
        """Fit on ``residuals`` of shape (n_samples, dim)."""
        e = np.asarray(residuals, dtype=float)
        cov = np.cov(e, rowvar=False, bias=True).reshape(e.shape[1], e.shape[1])
        cov = cov + 1e-12 * max(float(np.trace(cov)), 1e-12) * np.eye(cov.shape[0])
        self.mixing_ = np.linalg.cholesky(cov)
        self.mean_ = np.zeros(e.shape[1])
        self.densities_: list[Density] = [GaussianDensity() for _ in range(e.shape[1])]
        return self

    @property
    def dim(self) -> int:
        return int(self.mixing_.shape[0])

    def sources(self, residuals: np.ndarray) -> np.ndarray:
        """Input ``v`` that explains ``residuals``: ``v = B^-1 (e - mu)``, shape (n_samples, dim)."""
        e = np.asarray(residuals, dtype=float) - self.mean_
        return np.linalg.solve(self.mixing_, e.T).T

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` residual samples ``e = B v + mu``, shape (n, dim)."""
        rng = np.random.default_rng(rng)
        v = np.column_stack([d.sample(n, rng=rng) for d in self.densities_])
        return v @ self.mixing_.T + self.mean_

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"kind": self.kind}, {"mixing": self.mixing_, "mean": self.mean_}

    def _set_arrays(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.mixing_ = np.asarray(arrays["mixing"], dtype=float)
        self.mean_ = np.asarray(arrays["mean"], dtype=float)
        self.densities_ = [GaussianDensity() for _ in range(self.mixing_.shape[1])]


class ICAInput(GaussianInput):
    """Non-Gaussian input by static ICA of the residuals, with one learned density per source.

    Parameters
    ----------
    density : {'histogram', 'kde'}, default 'histogram'
        Per-source density: a histogram with Freedman-Diaconis bins (the paper) or a Gaussian KDE.
    n_bins : int, optional
        Histogram bins (default: Freedman-Diaconis).
    restarts : int, default 4
        FastICA random restarts (python-picard competes as well); see :func:`fit_ica`.

    Attributes (after ``fit``)
    --------------------------
    mixing_ : ndarray of shape (dim, dim)
        ``B``: residuals ``e = B v``.
    mean_ : ndarray of shape (dim,)
        Zero: like the Gaussian input, the ICA input is zero-mean, so the simulated series keep the
        training mean (the residuals are centred before ICA).
    sources_ : ndarray of shape (n_samples, dim)
        Unit-variance independent sources of the training residuals.
    densities_ : list of HistogramDensity or KDEDensity
    method_ : str
        Which ICA run was kept (``'fastica'`` or ``'picard'``).
    """

    kind = "ica"

    def __init__(self, *, density: str = "histogram", n_bins: int | None = None, restarts: int = 4) -> None:
        if density not in ("histogram", "kde"):
            raise ValueError(f"density must be 'histogram' or 'kde'; got {density!r}")
        self.density = density
        self.n_bins = n_bins
        self.restarts = int(restarts)

    def fit(self, residuals: np.ndarray, *, rng: np.random.Generator | int | None = None) -> ICAInput:
        """ICA of ``residuals`` (n_samples, dim), then one density per source."""
        res = fit_ica(np.asarray(residuals, dtype=float), n_restarts=self.restarts, rng=rng)
        self.mixing_ = np.ascontiguousarray(res.mixing)
        # zero-mean input, as GaussianInput: the residuals' sample mean is an artifact of the fit (no
        # intercept, ridge, burn-in) and a mode near eigenvalue 1 would integrate it into a drift
        self.mean_ = np.zeros(res.mean.shape[0])
        self.sources_ = np.ascontiguousarray(res.sources)
        self.method_ = res.method
        if self.density == "histogram":
            self.densities_ = [HistogramDensity.fit(s, n_bins=self.n_bins) for s in res.sources.T]
        else:
            self.densities_ = [KDEDensity.fit(s) for s in res.sources.T]
        return self

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params: dict[str, Any] = {"kind": self.kind, "density": self.density, "n_bins": self.n_bins,
                                  "restarts": self.restarts, "method": self.method_, "densities": []}
        arrays = {"mixing": self.mixing_, "mean": self.mean_, "sources": self.sources_}
        for i, d in enumerate(self.densities_):
            p, a = d.get_state()
            params["densities"].append(p)
            arrays.update({f"density{i}_{k}": v for k, v in a.items()})
        return params, arrays

    def _set_arrays(self, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.mixing_ = np.asarray(arrays["mixing"], dtype=float)
        self.mean_ = np.asarray(arrays["mean"], dtype=float)
        self.sources_ = np.asarray(arrays["sources"], dtype=float)
        self.method_ = params.get("method", "")
        self.densities_ = []
        for i, p in enumerate(params["densities"]):
            pre = f"density{i}_"
            a = {k[len(pre):]: v for k, v in arrays.items() if k.startswith(pre)}
            self.densities_.append(density_from_state(p, a))


def input_from_state(params: dict[str, Any], arrays: dict[str, np.ndarray]) -> GaussianInput:
    """Rebuild an input model from ``get_state()`` output."""
    kind = params.get("kind")
    if kind == "gaussian":
        inp: GaussianInput = GaussianInput()
    elif kind == "ica":
        inp = ICAInput(density=params["density"], n_bins=params["n_bins"], restarts=params["restarts"])
    else:
        raise ValueError(f"unknown input kind {kind!r}; expected 'gaussian' or 'ica'")
    inp._set_arrays(params, arrays)
    return inp


class InputDrivenModel(GaitModel):
    """Base of the models driven by an input model ``input_`` (Gaussian or ICA) whose one-step
    residuals (innovations) are ``residuals_``: the fitted views every such model shares."""

    input_: Any
    residuals_: np.ndarray

    @property
    def B_(self) -> np.ndarray:
        """Input matrix: the residuals are ``B_ v`` with unit-variance inputs ``v``."""
        self._check_fitted()
        return self.input_.mixing_

    @property
    def sources_(self) -> np.ndarray:
        """The training inputs ``v(t)``, shape (n_samples, n_inputs)."""
        self._check_fitted()
        return self.input_.sources(self.residuals_)

    @property
    def densities_(self) -> list:
        """One fitted density per input component."""
        self._check_fitted()
        return self.input_.densities_
