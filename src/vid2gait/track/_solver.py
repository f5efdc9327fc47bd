"""Gauss-Newton fits of the chain's motion: to a flow field (points) and to brightness (templates).

Convention
----------
The update is the 14-vector of :data:`vid2gait.body.ROOT_JACOBIAN_COLUMNS` plus the eight joint angles:
a left (camera-frame) root twist with the pelvis at the camera origin, the log-scale rate in the
``v_z`` slot, then joint angle increments (radians). Only the ``active`` entries are estimated.
"""

from __future__ import annotations

import math

import numpy as np

from ..body import Camera, Pose, exp
from ..body._twist import _log_rotation
from ._points import sample

__all__ = ["apply_update", "pose_difference", "Prior", "solve_rows", "photometric_rows", "flow_rows",
           "JOINT_LIMITS_DEG"]

#: Soft joint limits (degrees) in JOINT_NAMES order: shoulder, elbow, hip, knee per side.
JOINT_LIMITS_DEG = np.array([[-100, 160], [-15, 170], [-80, 130], [-20, 170]] * 2, dtype=float)


def apply_update(pose: Pose, d: np.ndarray) -> Pose:
    """The pose moved by the update ``d`` (14,)."""
    s = float(pose.scale)
    pos = np.asarray(pose.position, dtype=float) + s * d[:2]
    R = pose.rotation
    w = d[3:6]
    if np.any(w != 0):
        R = exp(np.r_[0.0, 0.0, 0.0, w])[:3, :3] @ R
    return Pose(position=pos, scale=s * math.exp(float(d[2])), rotation=R, angles=pose.angles + d[6:],
                facing=pose.facing, yaw=pose.yaw)


def pose_difference(a: Pose, b: Pose) -> np.ndarray:
    """The update ``d`` (14,) with ``apply_update(b, d) ~= a``."""
    d = np.zeros(14)
    d[:2] = (np.asarray(a.position) - np.asarray(b.position)) / float(b.scale)
    d[2] = math.log(float(a.scale) / float(b.scale))
    d[3:6] = _log_rotation(a.rotation @ b.rotation.T)
    d[6:] = a.angles - b.angles
    return d


class Prior:
    """Quadratic priors on the update: damping toward a predicted pose and soft joint limits.

    Parameters
    ----------
    predicted : Pose
    sigma : ndarray of shape (14,)
        Prior standard deviation of each parameter around the prediction (units, log-scale, radians).
    limit_sigma : float
        Standard deviation (radians) of the soft wall outside :data:`JOINT_LIMITS_DEG`.
    """

    def __init__(self, predicted: Pose, sigma: np.ndarray, *, limit_sigma: float = math.radians(1.0)) -> None:
        self.predicted = predicted
        self.lam = 1.0 / np.asarray(sigma, dtype=float) ** 2
        self.limit_lam = 1.0 / limit_sigma ** 2
        self.limits = np.radians(JOINT_LIMITS_DEG)

    def terms(self, pose: Pose, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(H, g)`` on the active parameters: the prior's Gauss-Newton terms at ``pose``."""
        dev = pose_difference(pose, self.predicted)
        H = np.diag(self.lam.copy())
        g = self.lam * dev
        th = pose.angles
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        out = np.where(th < lo, th - lo, np.where(th > hi, th - hi, 0.0))
        for j in np.flatnonzero(out):
            H[6 + j, 6 + j] += self.limit_lam
            g[6 + j] += self.limit_lam * out[j]
        return H[np.ix_(active, active)], g[active]


def huber(e: np.ndarray, k: float) -> np.ndarray:
    """Huber weights of residuals ``e`` with threshold ``k``."""
    a = np.abs(e)
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-12))


def tukey(e: np.ndarray, c: float) -> np.ndarray:
    """Tukey biweight weights of residuals ``e`` with cut-off ``c`` (zero beyond it)."""
    u = np.clip(np.abs(e) / c, 0.0, 1.0)
    return (1.0 - u * u) ** 2


def solve_rows(H_data: np.ndarray, g_data: np.ndarray, prior: Prior | None, pose: Pose,
               active: np.ndarray) -> np.ndarray:
    """Solve ``(H_data + H_prior) d = -(g_data + g_prior)`` for the active parameters; return d (14,)."""
    H, g = H_data.copy(), g_data.copy()
    if prior is not None:
        Hp, gp = prior.terms(pose, active)
        H += Hp
        g += gp
    H[np.diag_indices_from(H)] *= 1.0 + 1e-6
    try:
        x = -np.linalg.solve(H, g)
    except np.linalg.LinAlgError:
        x = -np.linalg.lstsq(H, g, rcond=None)[0]
    d = np.zeros(14)
    d[active] = x
    return d


def photometric_rows(skeleton, pose: Pose, pyramid_level: np.ndarray, level: int, segments: np.ndarray,
                     rest: np.ndarray, refs: list[tuple[np.ndarray, np.ndarray, float]],
                     vis: np.ndarray, active: np.ndarray, noise: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Normal equations of the brightness residuals ``I_t(x(phi)) - T`` against several references.

    Parameters
    ----------
    pyramid_level : ndarray of float32, shape (h, w, 3)
        ``(I, I_x, I_y)`` of the current frame at ``level``.
    refs : list of (intensities (n,), valid (n,) bool, weight)
        Template intensities at this level for each reference.
    vis : ndarray of bool, shape (n,)
        Points visible at the current pose.
    noise : float
        Residual scale (grey levels) for the Huber weights and the normalisation.

    Returns
    -------
    H, g : the data terms on the active parameters
    residuals : ndarray (m,) of the stacked residuals, weights : ndarray (m,) their robust weights
    """
    f = 0.5 ** level
    cam = Camera(scale=float(pose.scale) * f,
                 offset=(float(pose.position[0]) * f, float(pose.position[1]) * f))
    sel = vis.copy()
    any_ref = np.zeros_like(sel)
    for _, valid, _ in refs:
        any_ref |= valid
    sel &= any_ref
    idx = np.flatnonzero(sel)
    P = len(active)
    if len(idx) < 3 * P:
        return np.zeros((P, P)), np.zeros(P), np.zeros(0), np.zeros(0)
    uv, J = skeleton.chain.image_jacobian(pose.root, pose.angles, cam, segments[idx], rest[idx])
    smp = sample(pyramid_level, uv)
    Ja = J[:, :, active]
    A = smp[:, 1:2] * Ja[:, 0, :] + smp[:, 2:3] * Ja[:, 1, :]
    H = np.zeros((P, P))
    g = np.zeros(P)
    parts = []
    for inten, valid, weight in refs:
        m = valid[idx]
        if np.any(m):
            parts.append((m, smp[m, 0] - inten[idx][m], weight))
    if not parts:
        return H, g, np.zeros(0), np.zeros(0)
    # robust scale from the current residuals (wide while misaligned, the noise level once converged)
    scale = max(noise, 1.4826 * float(np.median(np.abs(np.concatenate([e for _, e, _ in parts])))))
    all_e, all_w = [], []
    for m, e, weight in parts:
        w = weight * tukey(e, 4.685 * scale) / scale ** 2
        Am = A[m]
        H += (Am * w[:, None]).T @ Am
        g += (Am * w[:, None]).T @ e
        all_e.append(e)
        all_w.append(w * scale ** 2 / weight)
    if not all_e:
        return H, g, np.zeros(0), np.zeros(0)
    return H, g, np.concatenate(all_e), np.concatenate(all_w)


def flow_rows(skeleton, pose: Pose, segments: np.ndarray, rest: np.ndarray, targets: np.ndarray,
              active: np.ndarray, *, scale_px: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Normal equations of the point residuals ``x(phi) - target`` (pixels, Huber at ``scale_px``)."""
    uv, J = skeleton.chain.image_jacobian(pose.root, pose.angles, pose.camera, segments, rest)
    e = uv - targets
    w = huber(np.linalg.norm(e, axis=1), 1.345 * scale_px) / scale_px ** 2
    Ja = J[:, :, active]
    H = np.einsum("n,nci,ncj->ij", w, Ja, Ja)
    g = np.einsum("n,nci,nc->i", w, Ja, e)
    return H, g
