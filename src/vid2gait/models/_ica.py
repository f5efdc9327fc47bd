"""Static ICA that holds up at gait lengths (50-300 samples): FastICA restarts plus python-picard.

``fit_ica`` runs scikit-learn's FastICA (``whiten="unit-variance"``) from several random starts and
python-picard (``ortho=True, extended=True``: orthogonal constraint, handles sub- and super-Gaussian
sources), then keeps the converged solution with the largest negentropy contrast. That solution is then
refined by maximum-likelihood ICA with per-source generalized-Gaussian densities (shape fitted per source:
Laplace-like or near-uniform alike; see ``_ica_refine``), kept only if it raises the likelihood. FastICA's
``ConvergenceWarning`` is caught here; a vid2gait :class:`~vid2gait.errors.ConvergenceWarning` is issued
only when no run converged.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceWarning, InputShapeError, NonFiniteError

__all__ = ["ICAResult", "fit_ica", "negentropy"]

logger = logging.getLogger(__name__)

# E[log cosh(nu)] for nu ~ N(0, 1) (numerical quadrature; used by the negentropy contrast)
_GAUSS_LOGCOSH = 0.37456720749


@dataclass(frozen=True)
class ICAResult:
    """Result of :func:`fit_ica`.

    Attributes
    ----------
    mixing : ndarray of shape (n_features, n_components)
        ``x ≈ mixing @ s + mean``.
    unmixing : ndarray of shape (n_components, n_features)
        ``s = unmixing @ (x - mean)``.
    mean : ndarray of shape (n_features,)
    sources : ndarray of shape (n_samples, n_components)
        Unit-variance independent components of the training samples.
    method : str
        ``'fastica'`` or ``'picard'``: the run that was kept; ``'+ml'`` appended when the
        maximum-likelihood refinement was accepted.
    converged : bool
        Whether the kept run converged.
    objective : float
        Negentropy contrast of the kept sources (larger is more non-Gaussian).
    n_runs : int
        How many runs were tried.
    refined : bool
        Whether the maximum-likelihood refinement was accepted.
    shapes : ndarray of shape (n_components,) or None
        Generalized-Gaussian shape fitted per source by the refinement (1 Laplace, 2 Gaussian, large
        near-uniform); None when the refinement was not run.
    """

    mixing: np.ndarray
    unmixing: np.ndarray
    mean: np.ndarray
    sources: np.ndarray
    method: str
    converged: bool
    objective: float
    n_runs: int
    refined: bool = False
    shapes: np.ndarray | None = None


def negentropy(sources: np.ndarray) -> float:
    """Sum over components of ``(E[log cosh s] - E[log cosh nu])^2``, ``nu ~ N(0, 1)``.

    Parameters
    ----------
    sources : ndarray of shape (n_samples, n_components)
        Standardised to unit variance inside.
    """
    s = np.asarray(sources, dtype=float)
    s = (s - s.mean(axis=0)) / s.std(axis=0)
    return float(np.sum((np.log(np.cosh(s)).mean(axis=0) - _GAUSS_LOGCOSH) ** 2))


def _standardise(unmixing: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scale unmixing rows so the sources have unit variance; return (unmixing, mixing, sources)."""
    s = x0 @ unmixing.T
    sd = s.std(axis=0)
    sd[sd == 0] = 1.0
    w = unmixing / sd[:, None]
    s = s / sd
    return w, np.linalg.pinv(w), s


def _fastica_run(x0: np.ndarray, seed: int, max_iter: int, tol: float) -> tuple[np.ndarray, bool]:
    from sklearn.decomposition import FastICA
    from sklearn.exceptions import ConvergenceWarning as SkConvergenceWarning

    ica = FastICA(
        n_components=x0.shape[1], whiten="unit-variance", fun="logcosh", max_iter=max_iter, tol=tol,
        random_state=seed,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ica.fit(x0)
    failed = any(issubclass(w.category, SkConvergenceWarning) for w in caught)
    for w in caught:
        if not issubclass(w.category, SkConvergenceWarning):
            logger.debug("FastICA warning: %s", w.message)
    return np.asarray(ica.components_), not failed


def _picard_run(x0: np.ndarray, seed: int, max_iter: int) -> tuple[np.ndarray, bool]:
    from picard import picard

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k, w, _ = picard(
            x0.T, ortho=True, extended=True, whiten=True, centering=False, max_iter=max_iter,
            random_state=seed,
        )
    failed = bool(caught)
    for c in caught:
        logger.debug("picard warning: %s", c.message)
    return w @ k, not failed


def _checked_samples(x: np.ndarray) -> np.ndarray:
    """``x`` as a finite float array (n_samples, n_features) with ``n_samples >= n_features + 2``."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2:
        raise InputShapeError(f"fit_ica needs x of shape (n_samples, n_features); got shape {x.shape}")
    n, m = x.shape
    if n <= m + 1:
        raise InputShapeError(f"fit_ica on {m} features needs at least {m + 2} samples; got {n}")
    if not np.isfinite(x).all():
        raise NonFiniteError(f"fit_ica: x contains {int((~np.isfinite(x)).sum())} non-finite values")
    return x


def _runs(
    x0: np.ndarray, seeds: np.ndarray, *, n_restarts: int, use_picard: bool, max_iter: int, tol: float
) -> list[tuple[float, bool, str, np.ndarray]]:
    """FastICA from ``n_restarts`` seeds; Picard from the last seed if asked or no FastICA run converged."""
    runs: list[tuple[float, bool, str, np.ndarray]] = []
    for seed in seeds[:n_restarts]:
        w, ok = _fastica_run(x0, int(seed), max_iter, tol)
        runs.append((0.0, ok, "fastica", w))
    if use_picard or not any(r[1] for r in runs):
        try:
            w, ok = _picard_run(x0, int(seeds[-1]), max_iter)
            runs.append((0.0, ok, "picard", w))
        except (np.linalg.LinAlgError, ValueError) as exc:  # pragma: no cover - defensive
            logger.debug("picard failed: %s", exc)
    return runs


_Best = tuple[tuple[bool, float], str, np.ndarray, np.ndarray, np.ndarray]
_Refined = tuple[np.ndarray, np.ndarray, np.ndarray, float, str, bool, "np.ndarray | None"]


def _best_run(runs: list[tuple[float, bool, str, np.ndarray]], x0: np.ndarray) -> _Best:
    """``((converged, negentropy), method, unmixing, mixing, sources)`` of the best finite run: converged
    first, then the highest negentropy."""
    best = None
    for _, ok, method, w in runs:
        if not np.isfinite(w).all():
            continue
        w_std, a, s = _standardise(w, x0)
        obj = negentropy(s)
        key = (ok, obj)
        if best is None or key > best[0]:
            best = (key, method, w_std, a, s)
    if best is None:
        raise np.linalg.LinAlgError("fit_ica: every ICA run produced non-finite unmixing matrices")
    return best


def _ml_refined(
    x0: np.ndarray, w: np.ndarray, a: np.ndarray, s: np.ndarray, obj: float, method: str
) -> _Refined:
    """``(w, a, s, obj, method, refined, shapes)`` after the maximum-likelihood refinement, kept only
    when it lowers the loss and stays finite (else the inputs, ``refined`` False)."""
    from ._ica_refine import ml_refine

    refined, shapes = False, None
    try:
        w_ml, loss0, loss1, shapes = ml_refine(w, x0)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - defensive
        logger.debug("ML refinement failed: %s", exc)
    else:
        if loss1 < loss0 and np.isfinite(w_ml).all():
            w, a, s = _standardise(w_ml, x0)
            obj = negentropy(s)
            method, refined = method + "+ml", True
            logger.debug("ML refinement: loss %.6g -> %.6g, shapes %s", loss0, loss1, shapes)
    return w, a, s, obj, method, refined, shapes


def fit_ica(
    x: np.ndarray,
    *,
    n_restarts: int = 4,
    use_picard: bool = True,
    max_iter: int = 500,
    tol: float = 1e-4,
    refine: bool = True,
    rng: np.random.Generator | int | None = None,
) -> ICAResult:
    """Independent components of ``x`` (as many as features), robust at short lengths.

    Parameters
    ----------
    x : ndarray of shape (n_samples, n_features)
        Samples (for example AR residuals), ``n_samples > n_features``.
    n_restarts : int, default 4
        FastICA runs from different random starts.
    use_picard : bool, default True
        Also run python-picard (orthogonal, extended) and compete on the contrast.
    max_iter, tol
        Iteration limit and tolerance of each run.
    refine : bool, default True
        Refine the kept solution by maximum-likelihood ICA with per-source generalized-Gaussian
        densities (quasi-Newton steps); accepted only when it lowers the negative log-likelihood and
        stays finite. At 300 samples of 2 Laplace + 2 uniform sources it lowers the mean Amari index
        from about 0.051 to 0.032 (scripts/bench_models.py part b).
    rng : int, numpy.random.Generator or None
        Seeds the random starts.

    Returns
    -------
    ICAResult

    Raises
    ------
    InputShapeError
        If ``x`` is not 2-D or has no more samples than features.
    NonFiniteError
        If ``x`` has NaN or inf.

    Warns
    -----
    ConvergenceWarning
        Only when no run converged; the best unconverged run is returned.
    """
    x = _checked_samples(x)
    n, m = x.shape
    rng = np.random.default_rng(rng)
    mean = x.mean(axis=0)
    x0 = x - mean
    seeds = rng.integers(0, 2**31 - 1, size=n_restarts + 1)
    runs = _runs(x0, seeds, n_restarts=n_restarts, use_picard=use_picard, max_iter=max_iter, tol=tol)
    (ok, obj), method, w, a, s = _best_run(runs, x0)
    refined, shapes = False, None
    if refine:
        w, a, s, obj, method, refined, shapes = _ml_refined(x0, w, a, s, float(obj), method)
    if not ok:
        warnings.warn(
            f"ICA did not converge in any of {len(runs)} runs on {n} samples x {m} features "
            f"(max_iter={max_iter}); the sources may be poorly separated",
            ConvergenceWarning,
            stacklevel=2,
        )
    return ICAResult(
        mixing=a, unmixing=w, mean=mean, sources=s, method=method, converged=bool(ok), objective=obj,
        n_runs=len(runs), refined=refined, shapes=shapes,
    )
