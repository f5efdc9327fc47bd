"""se(3) twists: hat, vee, exponential, logarithm and adjoint.

Convention
----------
A twist is ``xi = (v, w)`` in R^6, translation first (``docs/conventions.md``); its hat is the 4x4
matrix ``[[w^, v], [0, 0]]`` with ``w^`` the cross-product matrix of ``w``. ``exp(xi, theta)`` is the
rigid motion ``exp(xi^ theta)``; ``log`` returns the twist with the angle folded in (``|w|`` = rotation
angle, in [0, pi]). All functions accept stacks: leading axes are batch axes. Every branch is exact and
finite at ``theta = 0`` (Taylor series below 1e-2 rad) and near ``pi``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputShapeError

__all__ = ["hat", "vee", "exp", "log", "adjoint", "skew"]

_SMALL = 1e-4  # rotation log: below this, theta/sin(theta) by its series (next term ~theta^4/360)
_SERIES = 1e-2  # exp/log coefficients: series to theta^6 below this (next term < 1e-16); above, the
# closed forms lose no more than ~eps/theta^2 < 1e-12 to cancellation


def _check_last(x: np.ndarray, shape: tuple[int, ...], name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape[x.ndim - len(shape):] != shape:
        raise InputShapeError(f"{name} must have shape (..., {', '.join(map(str, shape))}); got {x.shape}")
    return x


def skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrix of ``w``.

    Parameters
    ----------
    w : ndarray of shape (..., 3)

    Returns
    -------
    ndarray of shape (..., 3, 3)
        ``W`` with ``W @ u == cross(w, u)``.
    """
    w = _check_last(w, (3,), "w")
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def hat(xi: np.ndarray) -> np.ndarray:
    """The 4x4 matrix of a twist.

    Convention
    ----------
    ``xi = (v, w)``, translation first; ``hat(xi) = [[skew(w), v], [0, 0]]``.

    Parameters
    ----------
    xi : ndarray of shape (..., 6)

    Returns
    -------
    ndarray of shape (..., 4, 4)
    """
    xi = _check_last(xi, (6,), "xi")
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = skew(xi[..., 3:])
    out[..., :3, 3] = xi[..., :3]
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat`: the twist ``(v, w)`` of a 4x4 se(3) matrix.

    Parameters
    ----------
    m : ndarray of shape (..., 4, 4)

    Returns
    -------
    ndarray of shape (..., 6)
    """
    m = _check_last(m, (4, 4), "m")
    return np.stack(
        [m[..., 0, 3], m[..., 1, 3], m[..., 2, 3], m[..., 2, 1], m[..., 0, 2], m[..., 1, 0]], axis=-1
    )


def _coefficients(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sin(t)/t, (1-cos t)/t^2, (t-sin t)/t^3 with Taylor series near zero."""
    small = theta < _SERIES
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    t4 = t2 * t2
    a = np.where(small, 1.0 - t2 / 6.0 + t4 / 120.0 - t4 * t2 / 5040.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0 + t4 / 720.0 - t4 * t2 / 40320.0, (1.0 - np.cos(t)) / (t * t))
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t4 * t2 / 362880.0,
                 (t - np.sin(t)) / (t * t * t))
    return a, b, c


def exp(xi: np.ndarray, theta: np.ndarray | float | None = None) -> np.ndarray:
    """Exponential of a twist: the rigid motion ``exp(hat(xi) * theta)``.

    Convention
    ----------
    ``xi = (v, w)``, translation first. For a revolute joint (unit ``w`` through point ``q``,
    ``v = -w x q``) this is ``[[R, (I - R) q], [0, 1]]`` with Rodrigues' ``R``. ``theta`` defaults to 1
    (the angle is then ``|w|``).

    Parameters
    ----------
    xi : ndarray of shape (..., 6)
    theta : float or ndarray broadcastable to xi.shape[:-1], optional

    Returns
    -------
    ndarray of shape (..., 4, 4)
        A rigid transform (rotation block orthonormal, last row ``[0, 0, 0, 1]``).
    """
    xi = _check_last(xi, (6,), "xi")
    if theta is not None:
        xi = xi * np.asarray(theta, dtype=float)[..., None]
    v, w = xi[..., :3], xi[..., 3:]
    angle = np.linalg.norm(w, axis=-1)
    a, b, c = _coefficients(angle)
    W = skew(w)
    W2 = W @ W
    eye = np.eye(3)
    R = eye + a[..., None, None] * W + b[..., None, None] * W2
    V = eye + b[..., None, None] * W + c[..., None, None] * W2
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = np.einsum("...ij,...j->...i", V, v)
    out[..., 3, 3] = 1.0
    return out


def _log_rotation(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle in [0, pi]) of rotation matrices ``R`` (..., 3, 3)."""
    anti = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
                    axis=-1) / 2.0  # sin(theta) * axis
    s = np.linalg.norm(anti, axis=-1)
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arctan2(s, c)
    small = theta < _SMALL
    # generic / small branch: axis*theta = anti * theta / sin(theta)
    ts = np.where(small, 1.0, theta)
    factor = np.where(small, 1.0 + theta * theta / 6.0, ts / np.where(small, 1.0, np.sin(ts)))
    w = anti * factor[..., None]
    # near pi: sin(theta) is tiny, take the axis from the symmetric part (1 - cos) k k^T
    near_pi = theta > np.pi - 1e-2
    if np.any(near_pi):
        Rp = R[near_pi]
        cp = c[near_pi]
        B = (Rp + np.swapaxes(Rp, -1, -2)) / 2.0 - cp[:, None, None] * np.eye(3)
        idx = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = B[np.arange(len(idx)), :, idx]
        k = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.sign(np.einsum("ij,ij->i", k, anti[near_pi]))
        sign = np.where(sign == 0, 1.0, sign)
        w[near_pi] = k * (sign * theta[near_pi])[:, None]
    return w


def log(g: np.ndarray) -> np.ndarray:
    """Logarithm of a rigid motion: the twist ``xi`` with ``exp(xi) == g``.

    Convention
    ----------
    Returns ``xi = (v, w)``, translation first, with the rotation angle ``|w|`` in [0, pi].

    Parameters
    ----------
    g : ndarray of shape (..., 4, 4)
        Rigid transforms.

    Returns
    -------
    ndarray of shape (..., 6)
    """
    g = _check_last(g, (4, 4), "g")
    w = _log_rotation(g[..., :3, :3])
    angle = np.linalg.norm(w, axis=-1)
    a, b, _ = _coefficients(angle)
    small = angle < _SERIES
    bs = np.where(small, 1.0, b)
    t2 = np.where(small, 1.0, angle * angle)
    # V^-1 = I - W/2 + k W^2, k = (1 - a / (2 b)) / theta^2 = 1/12 + theta^2/720 + theta^4/30240 + ...
    k = np.where(small, 1.0 / 12.0 + angle * angle / 720.0 + angle ** 4 / 30240.0,
                 (1.0 - a / (2.0 * bs)) / t2)
    W = skew(w)
    Vinv = np.eye(3) - 0.5 * W + k[..., None, None] * (W @ W)
    v = np.einsum("...ij,...j->...i", Vinv, g[..., :3, 3])
    return np.concatenate([v, w], axis=-1)


def adjoint(g: np.ndarray) -> np.ndarray:
    """Adjoint of a rigid motion, acting on twists ``(v, w)``.

    Convention
    ----------
    ``hat(adjoint(g) @ xi) == g @ hat(xi) @ inv(g)``; for ``g = [[R, t], [0, 1]]`` and translation-first
    twists, ``adjoint(g) = [[R, skew(t) R], [0, R]]``.

    Parameters
    ----------
    g : ndarray of shape (..., 4, 4)

    Returns
    -------
    ndarray of shape (..., 6, 6)
    """
    g = _check_last(g, (4, 4), "g")
    R, t = g[..., :3, :3], g[..., :3, 3]
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., :3, 3:] = skew(t) @ R
    out[..., 3:, 3:] = R
    return out
