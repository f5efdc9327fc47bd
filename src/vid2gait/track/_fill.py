"""Bridging the frames where a limb was hidden (held while hidden by the tracker).

Two estimates, both only for frames between tracked frames of the same run:

* gait symmetry: in walking and running the two sides repeat each other half a stride apart, so a hidden
  limb is predicted from its tracked contralateral limb shifted by the left/right lag (measured on the
  hips, which are tracked throughout), with an affine map fitted on the frames where both are tracked,
  corrected to meet the tracked values at both ends of each gap; used when that map fits the tracked
  frames to within ``SYMMETRY_MAX_RMS_DEG``;
* otherwise a natural cubic spline through the limb's tracked frames.
"""

from __future__ import annotations

import math

import numpy as np

from ._search import LIMBS

__all__ = ["fill_hidden", "SYMMETRY_MAX_RMS_DEG"]

#: Largest RMS error (degrees) of the symmetry map on tracked frames for it to be used (a spline over a
#: half-stride gap is worse than that).
SYMMETRY_MAX_RMS_DEG = 6.0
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
    """
    ok = ~lost & ~frozen[:, 1] & ~frozen[:, 3]
    lag = _lag(angles, ok) if np.sum(ok) >= 40 else None
    done = np.zeros_like(frozen)
    counts = np.zeros(len(LIMBS), dtype=int)
    if lag is not None:
        for t, e in _runs(lost):
            for i in range(len(LIMBS)):
                if np.any(frozen[t:e, i]):
                    got = _symmetric(angles, frozen, i, t, e, lag)
                    done[t:e, i] = got
                    counts[i] += int(np.sum(got))
    spline = _spline_fill(angles, frozen & ~done, lost)
    return [int(a + b) for a, b in zip(counts, spline)]
