"""Bridging the frames where a limb was hidden (held while hidden by the tracker).

Three estimates, for frames between tracked frames of the same run (consecutive frames not lost),
tried in this order:

* gait phase: the stride phase is read off the legs (tracked throughout, to ~0.1 deg): the Hilbert
  phase of the left-minus-right hip angle, refined by fitting one periodic template per leg joint with
  the right side half a cycle after the left. The hidden limb's joint follows its contralateral joint's
  periodic template half a cycle away, scaled and offset by an affine map fitted on the limb's tracked
  frames on both sides of each gap (amplitude and offset drift from stride to stride), and corrected to
  meet the tracked values at both ends of the gap; used when the legs fit their template (the motion
  is a gait), the limb is tracked in at least a quarter of the run, the contralateral limb over every
  phase of the stride, and the map fits the limb's tracked frames to within ``SYMMETRY_MAX_RMS_DEG``.
  A gap at an end of the run of at most half a stride follows the template from the tracked side;
* gait symmetry: the contralateral limb shifted by the left/right lag (a whole number of frames,
  measured on the hips) with one affine map, corrected at both ends of each gap the same way (also at
  the ends of a run);
* otherwise a natural cubic spline through the limb's tracked frames.

With the gait phase, the first tracked frame after a gap (the re-acquired fit, measured the least
accurate: 1-3 deg at the far elbow against 0.1-0.2 two frames later) is bridged too; and a tracked
stretch of at most a quarter of a stride between two gaps, the limb passing the edge of the body and
partly hidden, is bridged with them where its distal joint disagrees with the bridge over the merged gap
by more than ``EDGE_MAX_RMS_DEG`` (in a side-view run the far elbow there was measured 2-6 deg off; its
shoulder, within 0.5 deg, is kept).
"""

from __future__ import annotations

import math

import numpy as np

from ._search import LIMBS

__all__ = ["fill_hidden", "gait_phase", "SYMMETRY_MAX_RMS_DEG", "EDGE_MAX_RMS_DEG"]

#: Largest RMS error (degrees) of the symmetry map on tracked frames for it to be used (a spline over a
#: half-stride gap is worse than that).
SYMMETRY_MAX_RMS_DEG = 6.0
#: Largest RMS difference (degrees) between a short tracked stretch between two gaps and the bridge over
#: them for the stretch to be kept as measured (the bridge itself is within ~0.5 deg of the truth there).
EDGE_MAX_RMS_DEG = 1.5
#: Largest RMS residual of the legs' periodic template, relative to their RMS swing, for the motion to be
#: taken as a gait (measured 0.06-0.13 on the tracked synthetic walks and runs, whose strides vary by
#: 4-6 %).
_PHASE_MAX_RESIDUAL = 0.25
_LEG_HARMONICS = 4  # harmonics of the leg templates (phase) and of the contralateral templates (bridge)
_ARM_HARMONICS = 7
_SLOPE = (0.8, 1.25)  # range of a gap's map slope (stride-to-stride amplitude changes are ~6 %)
_WINDOW = 0.55  # strides of tracked frames each side of a gap that fit its map
_EDGE_FRACTION = 0.25  # strides: the longest tracked stretch between gaps that is checked
_END_FRACTION = 0.5  # strides: the longest gap at an end of a run that is bridged by the phase
_CONTRA = {0: 2, 1: 3, 2: 0, 3: 1}  # limb index -> contralateral limb index


def _runs(lost: np.ndarray):
    """``(start, stop)`` of each run of consecutive frames that are not lost."""
    ok = np.concatenate([[0], (~np.asarray(lost, dtype=bool)).astype(np.int8), [0]])
    edges = np.flatnonzero(np.diff(ok))
    return zip(edges[::2].tolist(), edges[1::2].tolist())


def _lag(angles: np.ndarray, ok: np.ndarray) -> int | None:
    """Frames between the left and right hip curves (half a stride), by least squares over lags 4..60."""
    left, right = angles[:, 2], angles[:, 6]
    best, best_lag = math.inf, None
    n = len(angles)
    for L in range(4, min(61, n // 2)):
        m = ok[:-L] & ok[L:]
        if np.sum(m) < 20:
            continue
        d = left[:-L][m] - right[L:][m]
        c = float(np.mean((d - d.mean()) ** 2))
        if c < best:
            best, best_lag = c, L
    if best_lag is None or best > math.radians(8.0) ** 2:
        return None
    return best_lag


def _symmetric(angles, frozen, i, t, e, lag) -> np.ndarray:
    """Fill limb ``i`` in frames [t, e) from its contralateral limb; return the mask of frames filled.

    The contralateral limb half a stride earlier and later each give an affine map fitted on the tracked
    frames (RMS over the best 80 %, robust to the odd misfit frame); a hidden frame takes the better
    direction that is available there. Frames neither reaches are left (to the spline).
    """
    c = _CONTRA[i]
    j_own, j_con = LIMBS[i][:2], LIMBS[c][:2]
    idx = np.arange(t, e)
    hid = frozen[t:e, i]
    filled = np.zeros(len(idx), dtype=bool)
    tracked = np.flatnonzero(~hid)
    if len(tracked) < 10:
        return filled
    cands = []
    for shift in (-lag, lag):
        src = idx + shift
        ok = (src >= t) & (src < e)
        ok[ok] &= ~frozen[src[ok], c]
        rows = ~hid & ok
        if np.sum(rows) < 10:
            continue
        pred = np.empty((len(idx), 2))
        worst = 0.0
        for k, (jo, jc) in enumerate(zip(j_own, j_con)):
            x, y = angles[src[rows], jc], angles[idx[rows], jo]
            keep = np.ones(len(x), dtype=bool)
            for _ in range(2):  # fit, drop the worst 20 %, refit
                coef = np.polyfit(x[keep], y[keep], 1)
                r = np.abs(np.polyval(coef, x) - y)
                keep = r <= np.quantile(r, 0.8)
            b = float(np.clip(coef[0], 0.8, 1.25))
            a = float(np.mean(y[keep] - b * x[keep]))
            worst = max(worst, math.degrees(float(np.sqrt(np.mean((a + b * x[keep] - y[keep]) ** 2)))))
            pred[:, k] = a + b * angles[np.clip(src, t, e - 1), jc]
        if worst <= SYMMETRY_MAX_RMS_DEG:
            cands.append((worst, pred, ok))
    if not cands:
        return filled
    cands.sort(key=lambda c_: c_[0])
    pred = np.full((len(idx), 2), np.nan)
    for _, p, ok in reversed(cands):  # the better direction written last wins
        pred[ok] = p[ok]
    inner = hid & np.isfinite(pred[:, 0])  # edges too: the map needs no tracked frame beyond them
    if not np.any(inner):
        return filled
    for k, jo in enumerate(j_own):  # meet the tracked values at both ends of each gap
        have = ~hid & np.isfinite(pred[:, k])
        if np.sum(have) < 2:
            return filled
        corr = np.interp(idx, idx[have], angles[idx[have], jo] - pred[have, k])
        angles[idx[inner], jo] = pred[inner, k] + corr[inner]
    filled[inner] = True
    return filled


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
    return _runs(~np.asarray(hid, dtype=bool))


def _phase_joint(y: np.ndarray, template: np.ndarray, hid: np.ndarray, window: int,
                 max_end: int = 0, only: tuple[int, int] | None = None) -> np.ndarray | None:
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
        if s == 0 or e == n:  # an end of the run: the clip's map, offset to the tracked side's values
            if e - s <= max_end and np.sum(near) >= 3:
                side = s - 1 if s > 0 else e
                out[s:e] = y[side] + coef[1] * (template[s:e] - template[side])
            continue
        b = float(coef[1])
        if np.sum(left) >= 3 and np.sum(right) >= 3:
            b = float(np.clip(np.linalg.lstsq(design[near], y[near], rcond=None)[0][1], *_SLOPE))
        a = float(np.mean(y[near] - b * template[near]))
        pred = a + b * template[s - 1:e + 1]
        out[s:e] = pred[1:-1] + np.interp(idx[s:e], [s - 1, e], [y[s - 1] - pred[0], y[e] - pred[-1]])
    return out


def _phase_fill(angles: np.ndarray, frozen: np.ndarray, t: int, e: int) -> np.ndarray | None:
    """Bridge the hidden frames of run [t, e) by the gait phase; return the (n, 8) mask of joints filled.

    None when the legs give no gait phase. Limbs whose contralateral limb is hidden too often, or whose
    map does not fit, are left (mask false) for the other estimates.
    """
    n = e - t
    legs = angles[t:e][:, [2, 3, 6, 7]].copy()
    for k, i in enumerate((1, 1, 3, 3)):  # the legs' own hidden frames: linear, only for the phase
        hid = frozen[t:e, i]
        if np.all(hid):
            return None
        if np.any(hid):
            legs[hid, k] = np.interp(np.flatnonzero(hid), np.flatnonzero(~hid), legs[~hid, k])
    phase = gait_phase(legs)
    if phase is None:
        return None
    period = 2 * np.pi * (n - 1) / (phase[-1] - phase[0])
    filled = np.zeros((n, angles.shape[1]), dtype=bool)
    for i, (j1, j2, _) in enumerate(LIMBS):
        hid0 = frozen[t:e, i].copy()
        hid0[1:] |= hid0[:-1]  # the first frame after a gap is the re-acquired fit, the least accurate
        chid = frozen[t:e, _CONTRA[i]]
        bins = np.floor((phase[~chid] % (2 * np.pi)) / (2 * np.pi) * 12).astype(int)
        if (not np.any(frozen[t:e, i]) or np.sum(~hid0) < max(10, n // 4) or len(np.unique(bins)) < 12
                or np.sum(~chid) < 4 * _ARM_HARMONICS):
            continue  # the contralateral template needs every phase of the stride
        outs = []
        for jo, jc in zip((j1, j2), LIMBS[_CONTRA[i]][:2]):
            coef = np.linalg.lstsq(_fourier(phase[~chid] + np.pi, _ARM_HARMONICS), angles[t:e][~chid, jc],
                                   rcond=None)[0]
            template = _fourier(phase, _ARM_HARMONICS) @ coef
            y = angles[t:e, jo]
            hid = _edge_stretches(y, template, hid0, period) if jo == j2 else hid0
            out = _phase_joint(y, template, hid, max(int(round(_WINDOW * period)), 4),
                               max_end=int(_END_FRACTION * period))
            if out is None:
                break
            outs.append((jo, out, hid & (out != y)))
        if len(outs) == 2:
            for jo, out, done in outs:
                angles[t:e, jo] = out
                filled[:, jo] = done
    return filled


def _edge_stretches(y: np.ndarray, template: np.ndarray, hid: np.ndarray, period: float) -> np.ndarray:
    """``hid`` plus the short tracked stretches between gaps that disagree with the bridge over them."""
    out = hid.copy()
    window = max(int(round(_WINDOW * period)), 4)
    gaps = list(_gaps(hid))
    for (s0, e0), (s1, e1) in zip(gaps[:-1], gaps[1:]):
        if s1 - e0 > _EDGE_FRACTION * period or s0 == 0 or e1 == len(y):
            continue
        merged = hid.copy()
        merged[e0:s1] = True
        bridge = _phase_joint(y, template, merged, window, only=(s0, e1))
        if bridge is None:
            continue
        if math.degrees(float(np.sqrt(np.mean((bridge[e0:s1] - y[e0:s1]) ** 2)))) > EDGE_MAX_RMS_DEG:
            out[e0:s1] = True
    return out


def _spline_fill(angles: np.ndarray, frozen: np.ndarray, lost: np.ndarray) -> list[int]:
    """Bridge the frames where a limb was hidden by a natural cubic spline through its tracked frames.

    Works run by run (a run = consecutive frames not lost); hidden frames before the first or after the
    last tracked frame of a run are left as they are (the tracker then reports them unknown).
    Returns the number of frames filled per limb.
    """
    from scipy.interpolate import CubicSpline

    counts = [0] * len(LIMBS)
    for t, e in _runs(lost):
        idx = np.arange(t, e)
        for i, (j1, j2, _) in enumerate(LIMBS):
            hid = frozen[t:e, i]
            if not np.any(hid) or np.sum(~hid) < 2:
                continue
            x = idx[~hid]
            inner = idx[hid & (idx > x[0]) & (idx < x[-1])]
            if len(inner) == 0:
                continue
            for j in (j1, j2):
                if len(x) >= 3:
                    angles[inner, j] = CubicSpline(x, angles[x, j], bc_type="natural")(inner)
                else:
                    angles[inner, j] = np.interp(inner, x, angles[x, j])
            counts[i] += len(inner)
    return counts


def fill_hidden(angles: np.ndarray, frozen: np.ndarray, lost: np.ndarray) -> list[int]:
    """Bridge hidden-limb frames in place (module docstring); return frames filled per limb.

    Parameters
    ----------
    angles : ndarray of shape (n_frames, 8)
        Radians; modified in place.
    frozen : ndarray of bool, shape (n_frames, 4)
        Per frame and limb (:data:`LIMBS` order), whether the limb was hidden or misfit.
    lost : ndarray of bool, shape (n_frames,)

    Returns
    -------
    list of int
        Per limb, the frames where at least one of its joints was bridged (hidden frames, and short
        tracked stretches between them that were bridged as well).
    """
    counts = np.zeros(len(LIMBS), dtype=int)
    rest = frozen.copy()  # limbs and frames still to bridge
    for t, e in _runs(lost):
        got = _phase_fill(angles, frozen, t, e)
        if got is None:
            continue
        for i, (j1, j2, _) in enumerate(LIMBS):
            if np.any(got[:, j1]) or np.any(got[:, j2]):
                counts[i] += int(np.sum(got[:, j1] | got[:, j2]))
                rest[t:e, i] = False
    ok = ~lost & ~frozen[:, 1] & ~frozen[:, 3]
    lag = _lag(angles, ok) if np.sum(ok) >= 40 else None
    done = np.zeros_like(rest)
    if lag is not None:
        for t, e in _runs(lost):
            for i in range(len(LIMBS)):
                if np.any(rest[t:e, i]):
                    got_sym = _symmetric(angles, frozen, i, t, e, lag)
                    done[t:e, i] = got_sym & rest[t:e, i]
                    counts[i] += int(np.sum(done[t:e, i]))
    spline = _spline_fill(angles, rest & ~done, lost)
    return [int(a + b) for a, b in zip(counts, spline)]
