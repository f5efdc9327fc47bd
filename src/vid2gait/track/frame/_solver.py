"""Gauss-Newton fits of the chain's motion: to a flow field (points) and to brightness (templates).

Convention
----------
The update is the 14-vector of :data:`vid2gait.body.ROOT_JACOBIAN_COLUMNS` plus the eight joint angles
(16 with the skeleton's two ankles): a left (camera-frame) root twist with the pelvis at the camera
origin, the log-scale rate in the ``v_z`` slot, then joint angle increments (radians). Only the
``active`` entries are estimated.
"""

from __future__ import annotations

import math

import numpy as np

from ...body import Pose
from ...body._twist import _log_rotation

__all__ = ["apply_update", "pose_difference", "Prior", "solve_rows", "flow_rows",
           "JOINT_LIMITS_DEG", "ANKLE_LIMITS_DEG"]

#: Soft joint limits (degrees) in JOINT_NAMES order: shoulder, elbow, hip, knee per side.
JOINT_LIMITS_DEG = np.array([[-100, 160], [-15, 170], [-80, 130], [-20, 170]] * 2, dtype=float)
#: ... and of the ankles (left, right) where the skeleton has them: plantar- and dorsiflexion in a walk
#: or a run stay within about 30 degrees of neutral (foot at 90 degrees to the shank)
ANKLE_LIMITS_DEG = np.array([[-30, 30]] * 2, dtype=float)


def apply_update(pose: Pose, d: np.ndarray) -> Pose:
    """The pose moved by the update ``d`` (6 + n_angles,)."""
    s = float(pose.scale)
    d0, d1, d2, w0, w1, w2 = d[:6].tolist()  # (scalars: a Gauss-Newton step moves one pose)
    p0, p1 = np.asarray(pose.position, dtype=float).tolist()
    pos = np.array([p0 + s * d0, p1 + s * d1])
    R = pose.rotation
    if w0 != 0.0 or w1 != 0.0 or w2 != 0.0:
        R = _rodrigues(np.array([w0, w1, w2])) @ R
    return Pose(position=pos, scale=s * math.exp(d2), rotation=R, angles=pose.angles + d[6:],
                facing=pose.facing, yaw=pose.yaw)


def _rodrigues(w: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` (3,): ``I + a K + b K^2`` with ``K`` the
    cross-product matrix of ``w`` and ``K^2 = w w^T - |w|^2 I``."""
    x, y, z = (float(v) for v in w)
    t2 = x * x + y * y + z * z
    t = math.sqrt(t2)
    if t < 1e-4:  # series: sin t / t, (1 - cos t) / t^2
        a, b = 1.0 - t * t / 6.0, 0.5 - t * t / 24.0
    else:
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / (t * t)
    bx, by, bz = b * x, b * y, b * z
    return np.array([[1.0 + bx * x - b * t2, bx * y - a * z, bx * z + a * y],
                     [bx * y + a * z, 1.0 + by * y - b * t2, by * z - a * x],
                     [bx * z - a * y, by * z + a * x, 1.0 + bz * z - b * t2]])


def _log_small(R: np.ndarray) -> np.ndarray:
    """Rotation vector of ``R`` (3, 3); closed form away from pi (the tracker's relative rotations)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    if c < -0.9:
        return _log_rotation(R)
    v0, v1, v2 = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)  # sin(t) * axis
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    t = math.atan2(s, min(c, 1.0))
    f = 1.0 + t * t / 6.0 if t < 1e-4 else t / math.sin(t)
    return np.array([v0 * f, v1 * f, v2 * f])


def pose_difference(a: Pose, b: Pose) -> np.ndarray:
    """The update ``d`` (6 + n_angles,) with ``apply_update(b, d) ~= a``."""
    d = np.empty(6 + len(b.angles))
    sb = float(b.scale)
    pa = np.asarray(a.position, dtype=float).tolist()
    pb = np.asarray(b.position, dtype=float).tolist()
    d[0] = (pa[0] - pb[0]) / sb
    d[1] = (pa[1] - pb[1]) / sb
    d[2] = math.log(float(a.scale) / sb)
    d[3:6] = _log_small(a.rotation @ b.rotation.T)
    np.subtract(a.angles, b.angles, out=d[6:])
    return d


class Prior:
    """Quadratic priors on the update: damping toward a predicted pose and soft joint limits.

    Parameters
    ----------
    predicted : Pose
    sigma : ndarray of shape (6 + n_angles,)
        Prior standard deviation of each parameter around the prediction (units, log-scale, radians).
    limit_sigma : float
        Standard deviation (radians) of the soft wall outside :data:`JOINT_LIMITS_DEG` (and
        :data:`ANKLE_LIMITS_DEG` for a pose with ankles).
    neutral_sigma : float, optional
        Standard deviation (radians) of a pull of the joints after the eight (the ankles) toward 0, their
        neutral pose: a foot has few points, and without it the ankle takes up the leg's misfit.
    """

    def __init__(self, predicted: Pose, sigma: np.ndarray, *, limit_sigma: float = math.radians(1.0),
                 neutral_sigma: float | None = None) -> None:
        self.predicted = predicted
        self.lam = 1.0 / np.asarray(sigma, dtype=float) ** 2
        n_extra = len(predicted.angles) - len(JOINT_LIMITS_DEG)
        self.neutral_lam = 0.0 if neutral_sigma is None or n_extra <= 0 else 1.0 / neutral_sigma ** 2
        self.limit_lam = 1.0 / limit_sigma ** 2
        limits = JOINT_LIMITS_DEG if len(predicted.angles) == len(JOINT_LIMITS_DEG) else np.concatenate(
            [JOINT_LIMITS_DEG, ANKLE_LIMITS_DEG])
        self.limits = np.radians(limits)
        self._lo, self._hi = self.limits[:, 0].copy(), self.limits[:, 1].copy()

    def diagonal_terms(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(h, g)`` (6 + n_angles,) each: the prior's (diagonal) Hessian and gradient at ``pose``."""
        dev = pose_difference(pose, self.predicted)
        h = self.lam.copy()
        g = self.lam * dev
        th = pose.angles
        # below the lower limit th - lo < 0, above the upper th - hi > 0, else 0 (both terms vanish)
        out = np.minimum(th - self._lo, 0.0)
        out += np.maximum(th - self._hi, 0.0)
        if out.any():
            h[6:] += self.limit_lam * (out != 0)
            g[6:] += self.limit_lam * out
        if self.neutral_lam:
            n = 6 + len(JOINT_LIMITS_DEG)
            h[n:] += self.neutral_lam
            g[n:] += self.neutral_lam * th[n - 6:]
        return h, g

    def terms(self, pose: Pose, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(H, g)`` on the active parameters: the prior's Gauss-Newton terms at ``pose``."""
        h, g = self.diagonal_terms(pose)
        return np.diag(h[active]), g[active]


def huber(e: np.ndarray, k: float) -> np.ndarray:
    """Huber weights of residuals ``e`` with threshold ``k``."""
    a = np.abs(e)
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-12))


def abs_median(e: np.ndarray):
    """``np.median(np.abs(e))`` (the same value) by one in-place partition, without np.median's
    call overhead (it runs once per Gauss-Newton step); a scalar of ``e``'s dtype, NaN when empty."""
    a = np.abs(e)
    n = a.size
    if n == 0:
        return math.nan
    k = n // 2
    if n % 2:
        a.partition(k)
        return a[k]
    a.partition((k - 1, k))
    return a[k - 1:k + 1].mean()


def tukey(e: np.ndarray, c: float) -> np.ndarray:
    """Tukey biweight weights of residuals ``e`` with cut-off ``c`` (zero beyond it)."""
    u = np.minimum(np.abs(e) / c, 1.0)  # (not np.clip: the same, with less call overhead)
    return (1.0 - u * u) ** 2


def solve_rows(H_data: np.ndarray, g_data: np.ndarray, prior: Prior | None, pose: Pose,
               active: np.ndarray) -> np.ndarray:
    """Solve ``(H_data + H_prior) d = -(g_data + g_prior)`` for the active parameters; return d
    (6 + n_angles,)."""
    import cv2

    H, g = H_data.copy(), g_data.copy()
    diag = H.reshape(-1)[::len(H) + 1]  # (a view: H is a fresh contiguous copy)
    if prior is not None:
        hp, gp = prior.diagonal_terms(pose)
        diag += hp[active]
        g += gp[active]
    diag *= 1.0 + 1e-6
    ok, x = cv2.solve(H, -g.reshape(-1, 1), flags=cv2.DECOMP_CHOLESKY)  # H: symmetric, positive
    if not ok or not math.isfinite(float(x.sum())):  # (a NaN or inf entry makes the sum one)
        x = -np.linalg.lstsq(H, g, rcond=None)[0]
    d = np.zeros(6 + len(pose.angles))
    d[active] = x.ravel()
    return d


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
