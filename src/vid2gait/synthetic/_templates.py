"""Periodic sagittal gait templates: Fourier series fitted to textbook normative curves.

Convention
----------
Phase is in gait cycles (strides) in [0, 1), 0 at initial contact (heel strike) of the same-side foot.
Angles in degrees, sagittal flexion in the conventions of ``docs/conventions.md``. The control points
are read off the normative curves of Winter (1991) and Perry (1992) for walking and of Novacheck (1998)
for running; arm swing is in antiphase with the same-side hip.

References
----------
D. A. Winter, *The Biomechanics and Motor Control of Human Gait*, 2nd ed., 1991.
J. Perry, *Gait Analysis: Normal and Pathological Function*, 1992.
T. F. Novacheck, "The biomechanics of running", *Gait & Posture* 7:77-95, 1998.
"""

from __future__ import annotations

from functools import cache

import numpy as np

__all__ = ["TEMPLATE_LIMBS", "GAITS", "template_coefficients", "evaluate_template"]

#: The four per-side curves, in the order of each side's columns of ``JOINT_NAMES``.
TEMPLATE_LIMBS: tuple[str, ...] = ("shoulder", "elbow", "hip", "knee")
GAITS: tuple[str, ...] = ("walk", "run")

#: Harmonics kept in the fitted Fourier series.
N_HARMONICS = 7

# (percent of the gait cycle, degrees); the curve is periodic, 100 % == 0 %.
_CONTROL: dict[str, dict[str, list[tuple[float, float]]]] = {
    "walk": {
        "hip": [(0, 30), (10, 27), (20, 18), (30, 8), (40, 0), (48, -8), (53, -10), (58, -7), (63, 2),
                (68, 12), (74, 22), (80, 29), (86, 32), (92, 32), (96, 31)],
        "knee": [(0, 5), (5, 10), (11, 16), (15, 18), (20, 16), (28, 10), (38, 5), (44, 6), (50, 11),
                 (55, 20), (60, 34), (65, 49), (70, 60), (73, 63), (77, 61), (81, 55), (86, 40), (91, 23),
                 (96, 9)],
        "shoulder": [(0, -19), (10, -17), (25, -8), (40, 6), (52, 13), (60, 15), (70, 10), (85, -5),
                     (94, -16)],
        "elbow": [(0, 12), (10, 11), (25, 15), (40, 25), (53, 35), (62, 39), (72, 36), (85, 25), (94, 15)],
    },
    "run": {
        "hip": [(0, 42), (10, 32), (20, 15), (30, 0), (37, -11), (42, -14), (48, -10), (55, 4), (65, 28),
                (74, 44), (82, 49), (88, 48), (95, 45)],
        "knee": [(0, 22), (8, 35), (15, 42), (22, 38), (31, 28), (37, 25), (44, 38), (52, 68), (60, 100),
                 (67, 120), (71, 124), (76, 118), (83, 90), (90, 52), (96, 29)],
        "shoulder": [(0, -34), (12, -28), (25, -12), (40, 10), (52, 22), (60, 24), (70, 14), (82, -8),
                     (92, -28)],
        "elbow": [(0, 76), (12, 73), (28, 80), (42, 95), (55, 107), (62, 109), (72, 102), (85, 86),
                  (94, 79)],
    },
}


@cache
def template_coefficients(gait: str, limb: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Fourier coefficients of one template: ``(a0, a, b)`` with ``a, b`` of shape (N_HARMONICS,).

    The curve is ``a0 + sum_k a[k] cos(2 pi (k+1) phase) + b[k] sin(2 pi (k+1) phase)`` degrees. It is
    fitted by least squares to a periodic cubic spline through the control points.
    """
    from scipy.interpolate import CubicSpline

    if gait not in _CONTROL:
        raise ValueError(f"gait must be one of {GAITS}; got {gait!r}")
    if limb not in TEMPLATE_LIMBS:
        raise ValueError(f"limb must be one of {TEMPLATE_LIMBS}; got {limb!r}")
    pts = np.array(_CONTROL[gait][limb], dtype=float)
    x = np.append(pts[:, 0], 100.0) / 100.0
    y = np.append(pts[:, 1], pts[0, 1])
    spline = CubicSpline(x, y, bc_type="periodic")
    phase = np.arange(512) / 512
    spectrum = np.fft.rfft(spline(phase)) / phase.size
    a0 = float(spectrum[0].real)
    a = 2 * spectrum[1 : N_HARMONICS + 1].real
    b = -2 * spectrum[1 : N_HARMONICS + 1].imag
    a.flags.writeable = False
    b.flags.writeable = False
    return a0, a, b


def evaluate_template(gait: str, limb: str, phase: np.ndarray) -> np.ndarray:
    """The template in degrees at ``phase`` (cycles, any real values), same shape as ``phase``."""
    a0, a, b = template_coefficients(gait, limb)
    phase = np.asarray(phase, dtype=float)
    k = np.arange(1, N_HARMONICS + 1)
    arg = 2 * np.pi * phase[..., None] * k
    return a0 + (np.cos(arg) * a).sum(-1) + (np.sin(arg) * b).sum(-1)
