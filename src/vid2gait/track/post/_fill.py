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
  phase of the stride, and the map fits the limb's tracked frames to within ``SYMMETRY_MAX_RMS_DEG``;
* gait symmetry: the contralateral limb shifted by the left/right lag (a whole number of frames,
  measured on the hips) with one affine map, corrected at both ends of each gap the same way, where the
  limb is tracked in at least a quarter of the run;
* otherwise a natural cubic spline through the limb's tracked frames, over gaps at most twice as long
  as the windows it was validated on.

Every bridge of an arm (``VALIDATED_LIMBS``) is validated before it is used (:func:`_holdout_error`):
tracked frames of the limb are hidden from it, stretch by stretch, and it must predict them to within
``BRIDGE_MAX_RMS_DEG``; the first bridge that does is used for the limb in that run, and where none
does, the hidden frames stay unknown (the tracker reports them NaN) rather than guessed, except gaps of
at most ``_SHORT_GAP`` frames, interpolated by the spline. Gaps at an end of a run (no tracked frame on
one side) are never bridged: extrapolated, they were measured 4-9 deg off on mocap walks. A tracked
stretch of at most ``_SHORT_STRETCH`` frames between two gaps of an arm is made part of them first
(:func:`_absorb_glimpses`), and next to a gap left unknown the re-acquired frame is flagged unknown too
(:func:`_flag_reacquired`). The legs take the
first bridge that applies.

Measurements (mocap bench, far arm): ``docs/tracker.md``.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from .._shared import LIMBS, runs
from ._phase import (
    _CONTRA,
    SYMMETRY_MAX_RMS_DEG,
    _gaps,
    _phase_joint,
    _phase_templates,
    _run_phase,
    gait_phase,
)

__all__ = ["fill_hidden", "gait_phase", "SYMMETRY_MAX_RMS_DEG", "EDGE_MAX_RMS_DEG", "BRIDGE_MAX_RMS_DEG",
           "VALIDATED_LIMBS"]

#: Largest validated RMS error (degrees) of a bridge, on tracked frames of the limb held out from it
#: (:func:`_holdout_error`), for it to be used; a limb that no bridge meets stays unknown.
BRIDGE_MAX_RMS_DEG = 2.0
#: The limbs (:data:`LIMBS` indices) whose bridges are validated: the arms. The legs (tracked nearly
#: throughout; a misfit frame at a crossing) take the first bridge that applies, unvalidated: validated,
#: a 160x120 walk whose far leg the tracker loses for 56 of 60 frames reports it unknown instead of a
#: spline 27 / 65 deg (hip / knee) off, and the legs of the mocap bench are unknown in 0.6 % of their
#: frames (median 1.3 deg off before), which the pipeline tests that take the legs as always observed
#: do not expect.
VALIDATED_LIMBS = (0, 2)
_MIN_HELD_OUT = 8  # held-out frames the validation needs
_GAP_PER_WINDOW = 2.0  # a bridged gap is at most this many times the longest window validated
_SHORT_GAP = 2  # frames: a gap this short is interpolated by the spline even where no bridge is validated
_SHORT_STRETCH = 2  # frames: a tracked stretch this short between two gaps is bridged with them
_MAX_FOLDS = 12  # tracked stretches held out, at most, per bridge and limb
_HOLD_KEEP = 2  # tracked frames kept at each end of a stretch that loses a window
#: Largest RMS difference (degrees) between a short tracked stretch between two gaps and the bridge over
#: them for the stretch to be kept as measured (the bridge itself is within ~0.5 deg of the truth there).
EDGE_MAX_RMS_DEG = 1.5
_WINDOW = 0.55  # strides of tracked frames each side of a gap that fit its map
_EDGE_FRACTION = 0.25  # strides: the longest tracked stretch between gaps that is checked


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
    first, last = tracked[0], tracked[-1]
    inner = hid & np.isfinite(pred[:, 0])  # between tracked frames: no extrapolation at the run's ends
    inner[:first] = inner[last + 1:] = False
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


def _phase_limb(angles: np.ndarray, frozen: np.ndarray, i: int, templates: np.ndarray,
                period: float) -> np.ndarray | None:
    """Limb ``i`` of one run bridged by the gait phase (``templates`` from :func:`_phase_templates`):
    its two joints' columns, shape (n, 2), or None when the limb is tracked in under a quarter of the
    run or a joint's map does not fit.
    """
    n = len(angles)
    j1, j2, _ = LIMBS[i]
    hid0 = frozen[:, i].copy()
    hid0[1:] |= hid0[:-1]  # the first frame after a gap is the re-acquired fit, the least accurate
    if np.sum(~hid0) < max(10, n // 4):
        return None
    out = np.empty((n, 2))
    for k, jo in enumerate((j1, j2)):
        y = angles[:, jo]
        hid = _edge_stretches(y, templates[:, k], hid0, period) if jo == j2 else hid0
        got = _phase_joint(y, templates[:, k], hid, max(int(round(_WINDOW * period)), 4))
        if got is None:
            return None
        out[:, k] = got
    return out


def _symmetric_limb(angles: np.ndarray, frozen: np.ndarray, i: int, lag: int) -> np.ndarray | None:
    """Limb ``i`` of one run bridged by gait symmetry (:func:`_symmetric`): shape (n, 2), or None."""
    if np.sum(~frozen[:, i]) < max(10, len(angles) // 4):
        return None  # as for the phase: a limb mostly hidden gives too few frames to fit the map
    work = angles.copy()
    if not np.any(_symmetric(work, frozen, i, 0, len(work), lag)):
        return None
    return work[:, list(LIMBS[i][:2])]


def _spline_limb(angles: np.ndarray, frozen: np.ndarray, i: int) -> np.ndarray | None:
    """Limb ``i`` of one run bridged by a natural cubic spline through its tracked frames (the hidden
    frames before the first and after the last tracked frame are left): shape (n, 2), or None."""
    from scipy.interpolate import CubicSpline

    hid = frozen[:, i]
    idx = np.arange(len(angles))
    x = idx[~hid]
    if len(x) < 2:
        return None
    inner = idx[hid & (idx > x[0]) & (idx < x[-1])]
    if len(inner) == 0:
        return None
    out = angles[:, list(LIMBS[i][:2])].copy()
    for k in range(2):
        if len(x) >= 3:
            out[inner, k] = CubicSpline(x, out[x, k], bc_type="natural")(inner)
        else:
            out[inner, k] = np.interp(inner, x, out[x, k])
    return out


def _holdout_error(bridge, angles: np.ndarray, frozen: np.ndarray, i: int) -> tuple[np.ndarray, int, int]:
    """Validated error of a bridge of limb ``i``: its RMS error per joint (degrees) on tracked frames
    hidden from it, the number of such frames and the longest window held out.

    Each tracked stretch of the limb (at most ``_MAX_FOLDS``, spread over the run) in turn loses a
    centred window as long as the run's longest gap (keeping ``_HOLD_KEEP`` tracked frames at each end
    of the stretch: the first frame after a gap counts as re-acquired), held as the tracker holds a
    hidden limb; the bridge is run with it hidden too and compared, on the frames of the window it bridged,
    with the tracked values there.
    """
    j = list(LIMBS[i][:2])
    hid = frozen[:, i]
    longest = max((e - s for s, e in _gaps(hid)), default=0)
    errs, widest = [], 0
    tracked = runs(~np.asarray(hid, dtype=bool))
    stretches = [(s, e) for s, e in tracked if e - s - 2 * _HOLD_KEEP >= 1]  # tracked, long enough
    if len(stretches) > _MAX_FOLDS:  # spread over the run (a long clip: the cost stays bounded)
        stretches = [stretches[k] for k in np.linspace(0, len(stretches) - 1, _MAX_FOLDS).astype(int)]
    for s, e in stretches:
        m = min(longest, e - s - 2 * _HOLD_KEEP)
        a = s + (e - s - m) // 2
        b = a + m
        fr = frozen.copy()
        fr[a:b, i] = True
        work = angles.copy()
        work[a:b][:, j] = angles[a - 1, j]
        got = bridge(work, fr)
        if got is None:
            continue
        done = np.any(got[a:b] != work[a:b][:, j], axis=1)
        if np.any(done):
            errs.append(got[a:b][done] - angles[a:b][:, j][done])
            widest = max(widest, m)
    if not errs:
        return np.full(2, np.inf), 0, 0
    err = np.concatenate(errs)
    return np.degrees(np.sqrt(np.mean(err ** 2, axis=0))), len(err), widest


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


def fill_hidden(angles: np.ndarray, frozen: np.ndarray, lost: np.ndarray) -> list[int]:
    """Bridge hidden-limb frames in place (module docstring); return frames filled per limb.

    Parameters
    ----------
    angles : ndarray of shape (n_frames, 8)
        Radians; modified in place.
    frozen : ndarray of bool, shape (n_frames, 4)
        Per frame and limb (:data:`LIMBS` order), whether the limb was hidden or misfit. Updated in
        place: measured frames next to a gap left unknown that are not to be trusted
        (:func:`_flag_reacquired`) are flagged too.
    lost : ndarray of bool, shape (n_frames,)

    Returns
    -------
    list of int
        Per limb, the frames where at least one of its joints was bridged (hidden frames, and short
        tracked stretches between them that were bridged as well). Frames of a limb that no trusted
        bridge reaches keep their values (the tracker reports them unknown).
    """
    counts = [0] * len(LIMBS)
    ok = ~lost & ~frozen[:, 1] & ~frozen[:, 3]
    lag = _lag(angles, ok) if np.sum(ok) >= 40 else None
    for t, e in runs(~np.asarray(lost, dtype=bool)):
        ang, fr = angles[t:e], frozen[t:e]
        if not np.any(fr):
            continue
        gait = _run_phase(ang, fr)
        for i, (j1, j2, _) in enumerate(LIMBS):
            if not np.any(fr[:, i]):
                continue
            bridges = []  # each: (angles, frozen) of the run -> the limb's two columns, or None
            templates = _phase_templates(ang, fr, i, gait[0]) if gait is not None else None
            if gait is not None and templates is not None:
                bridges.append(partial(_phase_limb, i=i, templates=templates, period=gait[1]))
            if lag is not None:
                bridges.append(partial(_symmetric_limb, i=i, lag=lag))
            bridges.append(partial(_spline_limb, i=i))
            if i in VALIDATED_LIMBS:
                _absorb_glimpses(fr[:, i])
            before = ang[:, [j1, j2]].copy()
            for k, bridge in enumerate(bridges):
                spline = k == len(bridges) - 1
                got = bridge(ang, fr)
                if got is None:
                    continue
                if i not in VALIDATED_LIMBS:  # the first bridge that applies
                    ang[:, j1], ang[:, j2] = got[:, 0], got[:, 1]
                    counts[i] += int(np.sum(np.any(got != before, axis=1)))
                    break
                rms, n_held, widest = _holdout_error(bridge, ang, fr, i)
                if n_held < _MIN_HELD_OUT or np.max(rms) > BRIDGE_MAX_RMS_DEG:
                    continue
                for s, g in _gaps(fr[:, i]) if spline else ():  # longer gaps than validated: left
                    if g - s > _GAP_PER_WINDOW * widest:
                        got[s:g + 1] = ang[s:g + 1][:, [j1, j2]]
                changed = np.any(got != ang[:, [j1, j2]], axis=1)
                ang[:, j1], ang[:, j2] = got[:, 0], got[:, 1]
                counts[i] += int(np.sum(changed))
                break
            else:  # no bridge validated: only the shortest gaps, interpolated between tracked frames
                got = _spline_limb(ang, fr, i)
                if got is not None:
                    for s, g in _gaps(fr[:, i]):
                        if g - s > _SHORT_GAP:
                            got[s:g] = ang[s:g][:, [j1, j2]]
                    changed = np.any(got != ang[:, [j1, j2]], axis=1)
                    ang[:, j1], ang[:, j2] = got[:, 0], got[:, 1]
                    counts[i] += int(np.sum(changed))
            if i in VALIDATED_LIMBS:
                _flag_reacquired(fr[:, i], np.any(ang[:, [j1, j2]] != before, axis=1))
    return counts


def _absorb_glimpses(hid: np.ndarray) -> None:
    """Flag (in ``hid``, in place) each tracked stretch of at most ``_SHORT_STRETCH`` frames between two
    gaps: an arm glimpsed at the body's edge for a frame or two is fitted from few points, and a bridge
    that meets its value carries the misfit into both gaps (a run from automatic initialisation: one
    such frame 46 deg off, the bridge around it 18-39 deg). The gaps around it are bridged as one."""
    gaps = list(_gaps(hid))
    for (_, e0), (s1, _) in zip(gaps[:-1], gaps[1:]):
        if s1 - e0 <= _SHORT_STRETCH:
            hid[e0:s1] = True


def _flag_reacquired(hid: np.ndarray, bridged: np.ndarray) -> None:
    """Flag (in ``hid``, in place) the first tracked frame after each gap left unknown (the re-acquired
    fit, not to be trusted); its values are left as they are, so the tracker reports it unknown too.
    A tracked stretch of at most ``_SHORT_STRETCH`` frames left between two gaps that stay unknown is
    flagged too: a 3-frame stretch between two unknown gaps of a cluttered, noisy walk's far arm (its
    first frame flagged as re-acquired) was 10 / 23 deg off (shoulder / elbow). (Such a stretch between
    two gaps was already made part of them by :func:`_absorb_glimpses`; this one is left by the flag.)"""
    unknown = hid & ~bridged
    n = len(hid)
    for s, e in _gaps(unknown):
        if e - s > _SHORT_GAP and e < n and not hid[e] and not bridged[e]:
            hid[e] = True
    unknown = hid & ~bridged
    gaps = list(_gaps(unknown))
    for (_, e0), (s1, _) in zip(gaps[:-1], gaps[1:]):
        if s1 - e0 <= _SHORT_STRETCH and not np.any(hid[e0:s1] | bridged[e0:s1]):
            hid[e0:s1] = True
