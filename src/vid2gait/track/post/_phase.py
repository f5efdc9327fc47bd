"""The stride phase of a gait read off the legs, and the periodic templates that bridge a hidden limb
(:func:`gait_phase`; private helpers of :mod:`._fill`)."""

from __future__ import annotations

import math

import numpy as np

from .._shared import LIMBS, runs

__all__ = ["gait_phase"]

#: Largest RMS residual of the legs' periodic template, relative to their RMS swing, for the motion to be
#: taken as a gait (measured 0.06-0.13 on the tracked synthetic walks and runs, whose strides vary by
#: 4-6 %).
_PHASE_MAX_RESIDUAL = 0.25
_LEG_HARMONICS = 4  # harmonics of the leg templates (phase) and of the contralateral templates (bridge)
_ARM_HARMONICS = 7
#: Largest RMS error (degrees) of a gap's map on tracked frames for it to be used (a spline over a
#: half-stride gap is worse than that).
SYMMETRY_MAX_RMS_DEG = 6.0
_SLOPE = (0.8, 1.25)  # range of a gap's map slope (stride-to-stride amplitude changes are ~6 %)
_CONTRA = {0: 2, 1: 3, 2: 0, 3: 1}  # limb index -> contralateral limb index


def _fourier(phase: np.ndarray, order: int) -> np.ndarray:
    """Design matrix ``[1, cos(k phase), sin(k phase)]``, k = 1..order; shape (len(phase), 2 order + 1)."""
    k = np.arange(1, order + 1)
    arg = np.asarray(phase, dtype=float)[..., None] * k
    return np.concatenate([np.ones_like(arg[..., :1]), np.cos(arg), np.sin(arg)], axis=-1)


def _leg_template(legs: np.ndarray, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Periodic templates (hip, knee coefficients) with the right leg half a cycle after the left.

    ``legs`` columns: left hip, left knee, right hip, right knee. Returns the coefficients, shape
    (2 order + 1, 2), and the fitted legs, shape ``legs.shape``.
    """
    b_left, b_right = _fourier(phase, _LEG_HARMONICS), _fourier(phase + np.pi, _LEG_HARMONICS)
    design = np.concatenate([b_left, b_right])
    coef = np.linalg.lstsq(design, np.concatenate([legs[:, :2], legs[:, 2:]]), rcond=None)[0]
    return coef, np.concatenate([b_left @ coef, b_right @ coef], axis=1)


def gait_phase(legs: np.ndarray) -> np.ndarray | None:
    """Stride phase (radians, increasing, unwrapped) of the left leg per frame, from the leg angles.

    The Hilbert phase of the left-minus-right hip angle (half-cycle antisymmetric, so nearly a pure
    fundamental) starts it; three passes then fit one periodic template per leg joint, the right side
    half a cycle after the left (so the phase keeps the gait's half-cycle symmetry), move each frame's
    phase to the best fit of its four leg angles to the templates and smooth the phase in time
    (the stride rate drifts slowly). Measured on the tracked synthetic runs: 0.008-0.013 rad RMS
    phase error (walks 0.03).

    Parameters
    ----------
    legs : ndarray of shape (n_frames, 4)
        Left hip, left knee, right hip, right knee angles (radians), finite.

    Returns
    -------
    ndarray of shape (n_frames,) or None
        None when the legs do not move like a gait: fewer than two strides, or a template residual
        over ``_PHASE_MAX_RESIDUAL`` of the legs' swing.
    """
    from scipy.interpolate import make_smoothing_spline
    from scipy.signal import hilbert

    n = len(legs)
    x = legs[:, 0] - legs[:, 2]
    x = x - x.mean()
    if n < 20 or not np.any(x):
        return None
    pad = min(n - 1, 30)  # mirrored ends: smaller Hilbert edge errors (the refinement removes the rest)
    padded = np.concatenate([x[pad:0:-1], x, x[-2:-pad - 2:-1]])
    phase = np.unwrap(np.angle(hilbert(padded)))[pad:pad + n]
    if phase[-1] - phase[0] < 4 * np.pi:
        return None
    scale = 1.0 / np.maximum(np.std(legs, axis=0), 1e-6)
    t = np.arange(n, dtype=float)
    for span in (1.2, 0.4, 0.2):  # radians searched around the current phase, each pass
        coef = _leg_template(legs, phase)[0]
        offsets = np.linspace(-span, span, 81)
        grid = (phase[:, None] + offsets).ravel()
        pred = np.concatenate([_fourier(grid, _LEG_HARMONICS) @ coef,
                               _fourier(grid + np.pi, _LEG_HARMONICS) @ coef], axis=1)
        cost = (((pred.reshape(n, len(offsets), 4) - legs[:, None]) * scale) ** 2).sum(-1)
        phase = make_smoothing_spline(t, phase + offsets[np.argmin(cost, axis=1)], lam=20.0)(t)
    resid = _leg_template(legs, phase)[1] - legs
    rel = np.sqrt(np.mean(resid ** 2)) / np.sqrt(np.mean((legs - legs.mean(axis=0)) ** 2))
    if not np.all(np.diff(phase) > 0) or rel > _PHASE_MAX_RESIDUAL:
        return None
    return phase


def _gaps(hid: np.ndarray):
    """``(start, stop)`` of each run of true values."""
    return runs(np.asarray(hid, dtype=bool))


def _phase_joint(y: np.ndarray, template: np.ndarray, hid: np.ndarray, window: int,
                 only: tuple[int, int] | None = None) -> np.ndarray | None:
    """Bridge one joint's gaps (``hid``) from its template in phase; None if the map does not fit.

    Per gap, an affine map ``a + b * template`` is fitted on the tracked frames within ``window`` frames
    on both sides (``b`` within ``_SLOPE``; the clip's own slope where one side has fewer than 3 tracked
    frames), then corrected linearly to meet the tracked values next to the gap. A gap at an end (no
    tracked frame on one side) of at most ``max_end`` frames follows the template with the clip's slope
    from the tracked frame next to it; longer ones are left. ``only=(start, stop)``: bridge only the
    gaps within those frames. Returns the bridged copy of ``y``.
    """
    n = len(y)
    idx = np.arange(n)
    design = np.stack([np.ones(n), template], axis=1)
    coef = np.linalg.lstsq(design[~hid], y[~hid], rcond=None)[0]
    if math.degrees(float(np.sqrt(np.mean((design[~hid] @ coef - y[~hid]) ** 2)))) > SYMMETRY_MAX_RMS_DEG:
        return None
    out = y.copy()
    for s, e in _gaps(hid):
        if only is not None and not only[0] <= s < e <= only[1]:
            continue
        left = ~hid & (idx >= s - window) & (idx < s)
        right = ~hid & (idx >= e) & (idx < e + window)
        near = left | right
        if s == 0 or e == n:  # an end of the run: left (an extrapolation, measured 4-9 deg off on mocap)
            continue
        b = float(coef[1])
        if np.sum(left) >= 3 and np.sum(right) >= 3:
            b = float(np.clip(np.linalg.lstsq(design[near], y[near], rcond=None)[0][1], *_SLOPE))
        a = float(np.mean(y[near] - b * template[near]))
        pred = a + b * template[s - 1:e + 1]
        out[s:e] = pred[1:-1] + np.interp(idx[s:e], [s - 1, e], [y[s - 1] - pred[0], y[e] - pred[-1]])
    return out


def _run_phase(angles: np.ndarray, frozen: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Gait phase of one run (its legs' own hidden frames interpolated linearly) and the stride, frames."""
    n = len(angles)
    legs = angles[:, [2, 3, 6, 7]].copy()
    for k, i in enumerate((1, 1, 3, 3)):
        hid = frozen[:, i]
        if np.all(hid):
            return None
        if np.any(hid):
            legs[hid, k] = np.interp(np.flatnonzero(hid), np.flatnonzero(~hid), legs[~hid, k])
    phase = gait_phase(legs)
    if phase is None:
        return None
    return phase, 2 * np.pi * (n - 1) / (phase[-1] - phase[0])


def _phase_templates(angles: np.ndarray, frozen: np.ndarray, i: int, phase: np.ndarray) -> np.ndarray | None:
    """Templates of limb ``i``'s two joints over one run: the contralateral joints' periodic fits half
    a cycle away, shape (n, 2); None when the contralateral limb does not cover every phase of the stride.
    """
    chid = frozen[:, _CONTRA[i]]
    bins = np.floor((phase[~chid] % (2 * np.pi)) / (2 * np.pi) * 12).astype(int)
    if len(np.unique(bins)) < 12 or np.sum(~chid) < 4 * _ARM_HARMONICS:
        return None
    cols = list(LIMBS[_CONTRA[i]][:2])
    coef = np.linalg.lstsq(_fourier(phase[~chid] + np.pi, _ARM_HARMONICS), angles[~chid][:, cols],
                           rcond=None)[0]
    return _fourier(phase, _ARM_HARMONICS) @ coef
