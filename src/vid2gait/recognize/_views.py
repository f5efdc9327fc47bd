"""The state-space view of a fitted gait model that every model distance works on.

Each model kind of :mod:`vid2gait.models` is, about its mean, a linear system driven by unit-variance
inputs ``v``: ``x(t+1) = A x(t) + G v(t)``, ``y(t) = C x(t) + mu``. The AR model's state is its stacked
lags (companion form, ``C = [basis, 0, ..., 0]``); the subspace LDS's input matrix is ``K`` times the
innovations' mixing; the particle LDS gives ``A, B, C`` directly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputShapeError
from ..models import ARModel, GaitModel, ParticleLDS, SubspaceLDS
from ..models._linear import companion

__all__ = ["LinearView", "linear_view", "common_joints"]


@dataclass(frozen=True)
class LinearView:
    """A fitted model as ``x(t+1) = A x(t) + G v(t)``, ``y(t) = C x(t) + mean``, ``v`` unit variance.

    Attributes
    ----------
    A : ndarray of shape (n_states, n_states)
        Per frame, at ``fps``.
    C : ndarray of shape (n_joints, n_states)
    G : ndarray of shape (n_states, n_inputs)
    mean : ndarray of shape (n_joints,)
        Mean posture (radians).
    sources : ndarray of shape (n_samples, n_inputs)
        The training inputs ``v(t)`` (independent components for ICA input).
    joint_names : tuple of str
    fps : float
    kind : str
        The model's ``kind``.
    """

    A: np.ndarray
    C: np.ndarray
    G: np.ndarray
    mean: np.ndarray
    sources: np.ndarray
    joint_names: tuple[str, ...]
    fps: float
    kind: str

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def select(self, joints: Sequence[str]) -> LinearView:
        """The view observed on ``joints`` only (rows of ``C`` and ``mean``), in that order."""
        missing = [j for j in joints if j not in self.joint_names]
        if missing:
            raise InputShapeError(
                f"model ({self.kind}) has no joints {missing}; its joints are {list(self.joint_names)}")
        idx = [self.joint_names.index(j) for j in joints]
        return replace(self, C=self.C[idx], mean=self.mean[idx], joint_names=tuple(joints))


def linear_view(model: GaitModel | LinearView) -> LinearView:
    """The :class:`LinearView` of a fitted ``ARModel`` (and ``DynamicICA``), ``SubspaceLDS`` or
    ``ParticleLDS``; a ``LinearView`` is returned as it is.

    Raises
    ------
    NotFittedError
        If the model is not fitted.
    TypeError
        For a model kind without a linear state-space form.
    """
    if isinstance(model, LinearView):
        return model
    if not isinstance(model, GaitModel):
        raise TypeError(f"expected a fitted vid2gait model or LinearView; got {type(model).__name__}")
    model._check_fitted()
    fps, names = float(model.fps_), tuple(model.joint_names_)  # type: ignore[attr-defined]
    if isinstance(model, ARModel):
        basis = model.components_
        dim, p = basis.shape[1], model.order_
        a = companion(model.A_)
        c = np.zeros((basis.shape[0], dim * p))
        c[:, :dim] = basis
        g = np.zeros((dim * p, model.B_.shape[1]))
        g[:dim] = model.B_
        return LinearView(a, c, g, model.mean_, model.sources_, names, fps, model.kind)
    if isinstance(model, SubspaceLDS):
        g = model.K_ @ model.components_ @ model.B_
        return LinearView(model.A_, model.C_, g, model.mean_, model.sources_, names, fps, model.kind)
    if isinstance(model, ParticleLDS):
        return LinearView(model.A_, model.C_, model.B_, model.mean_, model.sources_, names, fps, model.kind)
    raise TypeError(f"model kind {model.kind!r} has no linear state-space view; use an AR or LDS model")


def common_joints(views: Sequence[LinearView]) -> tuple[str, ...]:
    """The joints every view observes, in the first view's order.

    Raises
    ------
    InputShapeError
        If the views share no joint.
    """
    if not views:
        return ()
    shared = set(views[0].joint_names).intersection(*(v.joint_names for v in views[1:]))
    if not shared:
        raise InputShapeError(
            "the models share no joint: "
            + "; ".join(f"model {i}: {list(v.joint_names)}" for i, v in enumerate(views[:4]))
            + "; compare models fitted on overlapping joints")
    return tuple(j for j in views[0].joint_names if j in shared)
