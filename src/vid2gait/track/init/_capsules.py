"""A 2-D side-view capsule model of the default gait skeleton, for fitting to a silhouette.

Convention
----------
Lengths are in units of the thigh length (``docs/conventions.md``). The parameter vector is
``[x_px, y_px, lean, log_scale, hip_a, knee_a, hip_b, knee_b, shoulder_a, elbow_a, shoulder_b, elbow_b]``:
pelvis centre in pixels, trunk lean from the image vertical (radians, positive toward the facing
direction), the log of the scale in pixels per unit, and the flexion angles (radians, clinical convention)
of two legs and two arms, ``a`` and ``b``, not yet assigned to the near or far side. The body frame has X
forward and Y up; a point ``(X, Y)`` is drawn at ``u = x_px + s·f·X``, ``v = y_px − s·Y`` with ``f = +1``
facing right and ``−1`` facing left. A segment at angle ``α`` from the downward vertical (positive forward)
points along ``(sin α, −cos α)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import compiled

# Proportions (units of thigh length) and capsule radii of the default skeleton.
TRUNK, NECK_HEAD, HEAD_R = 1.35, 0.35, 0.22
THIGH, SHANK, FOOT = 1.0, 1.0, 0.35
UPPER_ARM, FOREARM = 0.75, 0.7
R_TRUNK, R_THIGH, R_SHANK, R_FOOT, R_UPPER, R_FORE = 0.22, 0.13, 0.10, 0.06, 0.09, 0.075
#: Standing height, head top to sole, units.
STANDING_HEIGHT = HEAD_R + NECK_HEAD + TRUNK + THIGH + SHANK + R_FOOT

N_PARAMS = 12
LEG_A, LEG_B, ARM_A, ARM_B = (4, 5), (6, 7), (8, 9), (10, 11)

#: Segment order of :func:`segments`: name, chain, radius (units).
SEGMENTS: tuple[tuple[str, str, float], ...] = (
    ("trunk", "trunk", R_TRUNK),
    ("head", "trunk", HEAD_R),
    ("thigh_a", "leg_a", R_THIGH),
    ("shank_a", "leg_a", R_SHANK),
    ("foot_a", "leg_a", R_FOOT),
    ("thigh_b", "leg_b", R_THIGH),
    ("shank_b", "leg_b", R_SHANK),
    ("foot_b", "leg_b", R_FOOT),
    ("upper_a", "arm_a", R_UPPER),
    ("fore_a", "arm_a", R_FORE),
    ("upper_b", "arm_b", R_UPPER),
    ("fore_b", "arm_b", R_FORE),
)
RADII = np.array([r for _, _, r in SEGMENTS])
CHAIN_SEGMENTS = {c: [i for i, (_, ch, _) in enumerate(SEGMENTS) if ch == c] for c in
                  ("trunk", "leg_a", "leg_b", "arm_a", "arm_b")}


def _dir(alpha: np.ndarray | float) -> np.ndarray:
    return np.array([np.sin(alpha), -np.cos(alpha)])


def joints(p: np.ndarray) -> dict[str, np.ndarray]:
    """Body-frame positions (units, X forward, Y up) of the model's joints for parameters ``p``."""
    lean = p[2]
    up = np.array([np.sin(lean), np.cos(lean)])
    out = {"pelvis": np.zeros(2), "neck": TRUNK * up}
    out["head"] = out["neck"] + NECK_HEAD * up
    for side, (ih, ik) in (("a", LEG_A), ("b", LEG_B)):
        a_thigh = -lean + p[ih]
        a_shank = a_thigh - p[ik]
        knee = THIGH * _dir(a_thigh)
        ankle = knee + SHANK * _dir(a_shank)
        out[f"knee_{side}"] = knee
        out[f"ankle_{side}"] = ankle
        out[f"toe_{side}"] = ankle + FOOT * np.array([np.cos(a_shank), np.sin(a_shank)])
    for side, (is_, ie) in (("a", ARM_A), ("b", ARM_B)):
        a_up = -lean + p[is_]
        elbow = out["neck"] + UPPER_ARM * _dir(a_up)
        out[f"elbow_{side}"] = elbow
        out[f"wrist_{side}"] = elbow + FOREARM * _dir(a_up + p[ie])
    return out


def to_image(p: np.ndarray, facing: int, body: np.ndarray) -> np.ndarray:
    """Pixel positions ``(..., 2)`` of body-frame points ``body`` ``(..., 2)``."""
    s = np.exp(p[3])
    return np.stack([p[0] + s * facing * body[..., 0], p[1] - s * body[..., 1]], axis=-1)


def image_joints(p: np.ndarray, facing: int) -> dict[str, np.ndarray]:
    """Pixel positions of the joints of :func:`joints`."""
    return {k: to_image(p, facing, v) for k, v in joints(p).items()}


_PAIRS = (
    ("pelvis", "neck"), ("head", "head"),
    ("pelvis", "knee_a"), ("knee_a", "ankle_a"), ("ankle_a", "toe_a"),
    ("pelvis", "knee_b"), ("knee_b", "ankle_b"), ("ankle_b", "toe_b"),
    ("neck", "elbow_a"), ("elbow_a", "wrist_a"),
    ("neck", "elbow_b"), ("elbow_b", "wrist_b"),
)
_NAMES = ("pelvis", "neck", "head", "knee_a", "ankle_a", "toe_a", "knee_b", "ankle_b", "toe_b",
          "elbow_a", "wrist_a", "elbow_b", "wrist_b")
_PAIR_INDEX = np.array([[_NAMES.index(a), _NAMES.index(b)] for a, b in _PAIRS])


def _body_array(p: np.ndarray) -> np.ndarray:
    """:func:`joints` as an array ``(13, 2)`` in ``_NAMES`` order (scalar math: this runs thousands of
    times per fit)."""
    q = [float(v) for v in p]
    lean = q[2]
    su, cu = math.sin(lean), math.cos(lean)
    nx, ny = TRUNK * su, TRUNK * cu
    out = [(0.0, 0.0), (nx, ny), (nx + NECK_HEAD * su, ny + NECK_HEAD * cu)]
    for ih, ik in (LEG_A, LEG_B):
        a_t = q[ih] - lean
        a_s = a_t - q[ik]
        kx, ky = THIGH * math.sin(a_t), -THIGH * math.cos(a_t)
        ax, ay = kx + SHANK * math.sin(a_s), ky - SHANK * math.cos(a_s)
        out += [(kx, ky), (ax, ay), (ax + FOOT * math.cos(a_s), ay + FOOT * math.sin(a_s))]
    for is_, ie in (ARM_A, ARM_B):
        a_u = q[is_] - lean
        ex, ey = nx + UPPER_ARM * math.sin(a_u), ny - UPPER_ARM * math.cos(a_u)
        a_f = a_u + q[ie]
        out += [(ex, ey), (ex + FOREARM * math.sin(a_f), ey - FOREARM * math.cos(a_f))]
    return np.array(out)


def segments(p: np.ndarray, facing: int) -> tuple[np.ndarray, np.ndarray]:
    """Capsule axes and radii in pixels.

    Returns
    -------
    ends : ndarray of shape (12, 2, 2)
        Start and end pixel of each segment of :data:`SEGMENTS` (the head is a zero-length capsule).
    radii : ndarray of shape (12,)
        Capsule radii, pixels.
    """
    kernel = compiled(_segments_jit)
    if kernel is not None:  # the same operations, compiled (math.sin and the rest: the same libm calls)
        ends = np.empty((len(_PAIR_INDEX), 2, 2))
        kernel(np.asarray(p, dtype=float), float(facing), _PAIR_INDEX, ends)
        return ends, RADII * math.exp(float(p[3]))
    body = _body_array(p)
    s = math.exp(float(p[3]))
    pts = np.empty_like(body)
    pts[:, 0] = p[0] + s * facing * body[:, 0]
    pts[:, 1] = p[1] - s * body[:, 1]
    return pts[_PAIR_INDEX], RADII * s


def _segments_jit(q, facing, pairs, ends):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`segments`' capsule ends into ``ends`` (12, 2, 2): :func:`_body_array`'s scalar math, then
    the pixels, in the same order."""
    body = np.empty((13, 2))
    lean = q[2]
    su, cu = math.sin(lean), math.cos(lean)
    nx, ny = TRUNK * su, TRUNK * cu
    body[0, 0], body[0, 1] = 0.0, 0.0
    body[1, 0], body[1, 1] = nx, ny
    body[2, 0], body[2, 1] = nx + NECK_HEAD * su, ny + NECK_HEAD * cu
    for leg in range(2):
        a_t = q[4 + 2 * leg] - lean
        a_s = a_t - q[5 + 2 * leg]
        kx, ky = THIGH * math.sin(a_t), -THIGH * math.cos(a_t)
        ax, ay = kx + SHANK * math.sin(a_s), ky - SHANK * math.cos(a_s)
        r = 3 + 3 * leg
        body[r, 0], body[r, 1] = kx, ky
        body[r + 1, 0], body[r + 1, 1] = ax, ay
        body[r + 2, 0], body[r + 2, 1] = ax + FOOT * math.cos(a_s), ay + FOOT * math.sin(a_s)
    for arm in range(2):
        a_u = q[8 + 2 * arm] - lean
        ex, ey = nx + UPPER_ARM * math.sin(a_u), ny - UPPER_ARM * math.cos(a_u)
        a_f = a_u + q[9 + 2 * arm]
        r = 9 + 2 * arm
        body[r, 0], body[r, 1] = ex, ey
        body[r + 1, 0], body[r + 1, 1] = ex + FOREARM * math.sin(a_f), ey - FOREARM * math.cos(a_f)
    s = math.exp(q[3])
    sf = s * facing
    for k in range(pairs.shape[0]):
        for e in range(2):
            b = pairs[k, e]
            ends[k, e, 0] = q[0] + sf * body[b, 0]
            ends[k, e, 1] = q[1] - s * body[b, 1]


def distances(ends: np.ndarray, radii: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Signed distance ``(n_segments, n_points)`` of pixels ``pts`` ``(n_points, 2)`` to each capsule."""
    a = ends[:, 0, None, :]
    d = ends[:, 1, None, :] - a
    dd = np.maximum((d * d).sum(-1), 1e-12)
    t = np.clip(((pts[None] - a) * d).sum(-1) / dd, 0.0, 1.0)
    q = a + t[..., None] * d
    return np.sqrt(((pts[None] - q) ** 2).sum(-1)) - radii[:, None]


def covered(ends: np.ndarray, radii: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Boolean ``(n_points,)``: the pixels ``pts`` inside any capsule (:func:`distances` <= 0), compiled
    where Numba is (the same operations per point and capsule: the same pixels)."""
    kernel = compiled(_covered_jit)
    if kernel is None:
        return np.asarray((distances(ends, radii, pts) <= 0).any(0))
    out = np.zeros(len(pts), np.bool_)
    kernel(np.ascontiguousarray(ends, dtype=float), np.ascontiguousarray(radii, dtype=float),
           np.ascontiguousarray(pts, dtype=float), out)
    return out


def _covered_jit(ends, radii, pts, out):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`covered` into ``out``: :func:`distances`' arithmetic, one point and capsule at a time."""
    for k in range(ends.shape[0]):
        ax, ay = ends[k, 0, 0], ends[k, 0, 1]
        dx, dy = ends[k, 1, 0] - ax, ends[k, 1, 1] - ay
        dd = max(dx * dx + dy * dy, 1e-12)
        for i in range(pts.shape[0]):
            if out[i]:
                continue
            px, py = pts[i, 0], pts[i, 1]
            t = min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
            ex, ey = px - (ax + t * dx), py - (ay + t * dy)
            if np.sqrt(ex * ex + ey * ey) - radii[k] <= 0:
                out[i] = True


def axis_samples(ends: np.ndarray, radii: np.ndarray, *, n_along: int = 5) -> np.ndarray:
    """Points inside each capsule: along the axis and at ±0.6 radius across it.

    ``ends`` (..., n_seg, 2, 2) and ``radii`` (..., n_seg) give points (..., n_seg * 3 * n_along, 2),
    pixels; leading axes are batch axes.
    """
    t = np.linspace(0.0, 1.0, n_along)
    kernel = compiled(_axis_samples_jit)
    if kernel is not None:
        lead, n_seg = ends.shape[:-3], ends.shape[-3]
        flat_ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, n_seg, 2, 2)
        flat_radii = np.ascontiguousarray(np.broadcast_to(radii, ends.shape[:-2]),
                                          dtype=float).reshape(-1, n_seg)
        out = np.empty((len(flat_ends), n_seg * 3 * n_along, 2))
        kernel(flat_ends, flat_radii, t, out)
        return out.reshape(*lead, -1, 2)
    a, b = ends[..., 0, :], ends[..., 1, :]
    d = b - a
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    nrm = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.maximum(norm, 1e-9)
    nrm = np.where(norm < 1e-6, np.array([1.0, 0.0]), nrm)
    base = a[..., None, :] + t[:, None] * d[..., None, :]
    off = 0.6 * radii[..., None, None] * nrm[..., None, :]
    out = np.concatenate([base, base + off, base - off], axis=-2)
    return out.reshape(*out.shape[:-3], -1, 2)


def _axis_samples_jit(ends, radii, t, out):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`axis_samples` for ``ends`` (batch, n_seg, 2, 2) and ``radii`` (batch, n_seg) into ``out``
    (batch, n_seg * 3 * len(t), 2): the same operations in the same order."""
    n_t = t.shape[0]
    for bt in range(ends.shape[0]):
        for k in range(ends.shape[1]):
            ax, ay = ends[bt, k, 0, 0], ends[bt, k, 0, 1]
            dx, dy = ends[bt, k, 1, 0] - ax, ends[bt, k, 1, 1] - ay
            norm = np.sqrt(dx * dx + dy * dy)
            den = norm if norm >= 1e-9 else 1e-9
            nx, ny = -dy / den, dx / den
            if norm < 1e-6:
                nx, ny = 1.0, 0.0
            r6 = 0.6 * radii[bt, k]
            ox, oy = r6 * nx, r6 * ny
            row = k * 3 * n_t
            for i in range(n_t):
                bx, by = ax + t[i] * dx, ay + t[i] * dy
                out[bt, row + i, 0], out[bt, row + i, 1] = bx, by
                out[bt, row + n_t + i, 0], out[bt, row + n_t + i, 1] = bx + ox, by + oy
                out[bt, row + 2 * n_t + i, 0], out[bt, row + 2 * n_t + i, 1] = bx - ox, by - oy
