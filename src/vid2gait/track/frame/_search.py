"""Discrete search over each limb's two joint angles: large inter-frame motion and re-acquisition.

A knee swings up to ~25 degrees per frame in a run at 30 Hz (20 px at the working resolution), more than
the Gauss-Newton basin. Before the continuous fit, each limb (hip-knee, shoulder-elbow) tries a grid of
angle offsets around the prediction and keeps the one whose points best match the template (truncated
squared residuals, so occluded points cost a constant), if it beats the prediction clearly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..._jit import compiled
from ...body import render_support
from .._shared import LIMBS
from ._points import sample
from ._sampling import sample_xy

if TYPE_CHECKING:
    from .._options import SearchOptions

__all__ = ["limb_search", "limb_support"]

#: a limb with fewer template points at the level is not searched
_MIN_LIMB_POINTS = 20
#: a candidate needs this many of its points seen (and the start this many to be kept unsearched)
_MIN_SEEN_POINTS = 15
#: a segment this much nearer (rest-frame units) than the limb's nearest occludes it
_NEARER = 0.05
#: a residual within half the truncation (a quarter of tau**2 squared) is a good match
_GOOD = 0.25
#: the cost of a candidate's points hidden by nearer segments, per share hidden, in units of tau**2
_HIDDEN_COST = 0.3
#: offsets (radians) of the search grid about the prediction: proximal joint, distal joint
_OFF1 = np.radians(np.arange(-16.0, 16.1, 4.0))
_OFF2 = np.radians(np.arange(-32.0, 32.1, 4.0))
#: absolute grids (degrees) for re-acquiring a limb that was hidden: (proximal, distal) per limb kind
_WIDE = {"arm": (np.arange(-60.0, 70.1, 5.0), np.arange(0.0, 130.1, 6.0)),
         "leg": (np.arange(-40.0, 60.1, 4.0), np.arange(0.0, 120.1, 6.0))}


def limb_search(track, pyr, pose, level: int, *, tau: float, options: SearchOptions,
                wide: np.ndarray | None = None, labels: np.ndarray | None = None
                ) -> tuple[np.ndarray, list[float]]:
    """Best angles per limb on a grid of offsets around ``pose.angles``.

    Parameters
    ----------
    track : TrackState
        Holds the skeleton, template points (with each limb's point masks, ``limb_points``) and
        keyframe intensities.
    pyr : Pyramid
        The current frame.
    pose : Pose
        Start pose (the prediction).
    level : int
        Pyramid level to score at.
    tau : float
        Truncation of the residuals, grey levels.
    options : SearchOptions
        ``margin`` (a candidate replaces the start only if its cost is below ``margin`` times the
        start's), ``penalty`` (cost per radian squared of offset, units of ``tau**2``), ``min_seen`` and
        ``max_fit`` (the winner's share of points clear of nearer segments, and its mean truncated
        squared residual over ``tau**2``), ``keep_inliers`` (a limb whose start points are this share
        within ``tau / 2`` is not searched).
    wide : ndarray of bool, shape (4,), optional
        Limbs to search over the wide absolute grid (re-acquisition after being hidden).
    labels : ndarray (h, w), optional
        Support map at ``pose`` and ``level`` (rendered when not given).

    Returns
    -------
    angles : ndarray of shape (8,)
    gains : list of float
        Per limb, the cost ratio best/start (1 when unchanged).
    """
    start = _start_scores(track, pyr, pose, level, tau, labels)
    angles = pose.angles.copy()
    gains = [_search_limb(track, start, i, statics, angles, tau, options, wide is not None and bool(wide[i]))
             for i, statics in enumerate(_statics(track.sk))]
    return angles, gains


@dataclass(frozen=True, eq=False)
class _Start:
    """What every limb's search shares at the start pose: the level's image and support map, the
    segments' depths, and the keyframe points' squared residuals, pixels and labels there."""

    level: int
    img: np.ndarray
    labels: np.ndarray
    depth: np.ndarray
    R: np.ndarray
    s: float
    off: np.ndarray
    e20: np.ndarray
    inside0: np.ndarray
    lab0: np.ndarray
    seg0: np.ndarray


def _start_scores(track, pyr, pose, level: int, tau: float, labels: np.ndarray | None) -> _Start:
    sk = track.sk
    f = 0.5 ** level
    img = pyr.grey[level]
    H, W = img.shape
    if labels is None:
        labels = render_support(sk, pose, (H, W), level_scale=f, with_points=False).labels
    G = sk.segment_poses(pose)
    mid = np.einsum("kij,kj->ki", G[:, :3, :3], sk.capsule_ends.mean(axis=1)) + G[:, :3, 3]
    # every limb's points at the start pose in one pass (forward kinematics = the search's offset 0)
    cand = np.flatnonzero(track.level_sel[level] & track.key_valid)
    uv0 = track.project(pose, level)[cand]
    e20 = np.minimum((sample(img, uv0) - track.key[level][cand]) ** 2, tau * tau)
    inside0 = (uv0[:, 0] >= 0) & (uv0[:, 0] < W - 1) & (uv0[:, 1] >= 0) & (uv0[:, 1] < H - 1)
    lab0 = labels[np.minimum(np.maximum(np.rint(uv0[:, 1]).astype(np.int64), 0), H - 1),
                  np.minimum(np.maximum(np.rint(uv0[:, 0]).astype(np.int64), 0), W - 1)]
    return _Start(level, img, labels, mid[:, 2], pose.rotation, float(pose.scale) * f,
                  np.asarray(pose.position, dtype=float) * f, e20, inside0, lab0, track.pts.segments[cand])


def _search_limb(track, st: _Start, i: int, statics: tuple, angles: np.ndarray, tau: float,
                 options: SearchOptions, wide: bool) -> float:
    """Search limb ``i``: its best grid candidate replaces its angles (in place) where it clearly beats
    the start; returns the cost ratio best/start (1 when not searched)."""
    j1, j2, names = LIMBS[i]
    ks, c1, c2, sgn2, in_limb, _ = statics
    lm = in_limb[st.seg0]
    n_limb = int(np.count_nonzero(lm))
    if n_limb < _MIN_LIMB_POINTS:
        return 1.0
    occ_lut = np.zeros(len(st.depth) + 1, dtype=bool)  # label -1 indexes the last (False) entry
    occ_lut[:-1] = st.depth < st.depth[ks].min() - _NEARER
    occ_lut[ks] = False
    seen0 = st.inside0[lm] & ~occ_lut[st.lab0[lm]]
    e2l = st.e20[lm]
    n0 = int(np.count_nonzero(seen0))
    good0 = int(np.count_nonzero(seen0 & (e2l < _GOOD * tau * tau)))
    fit0, frac0 = float(np.sum(e2l[seen0])) / max(n0, 1), n0 / n_limb
    if n0 >= _MIN_SEEN_POINTS and good0 >= options.keep_inliers * n0:
        return 1.0  # the prediction already fits: no search
    score = _limb_scorer(track, st, i, statics, occ_lut, tau, angles)
    if wide:
        A1, A2 = _WIDE_GRID["leg" if len(names) == 3 else "arm"]
        T1, T2 = A1 - angles[j1], A2 - angles[j2]
        pen = 0.0
    else:
        T1, T2 = _GRID
        pen = options.penalty
    a1, a2 = angles[j1] + T1, angles[j2] + T2
    fit, frac, n_seen, _ = score(a1, a2)
    cost = fit + tau * tau * (_HIDDEN_COST * (1.0 - frac) + pen * (T1 ** 2 + T2 ** 2))
    cost0 = fit0 + tau * tau * _HIDDEN_COST * (1.0 - frac0)
    ib = int(np.argmin(cost))
    ratio = float(cost[ib] / max(cost0, 1e-12))
    if (ratio < options.margin and frac[ib] >= options.min_seen and n_seen[ib] >= _MIN_SEEN_POINTS
            and fit[ib] < options.max_fit * tau * tau):
        angles[j1], angles[j2] = a1[ib], a2[ib]
    return ratio


def _limb_scorer(track, st: _Start, i: int, statics: tuple, occ_lut: np.ndarray, tau: float,
                 angles: np.ndarray):
    """``score(a1, a2) -> (fit, seen share, n seen, n good)`` per candidate of limb ``i``'s two angles.

    Distal points turn about the knee/elbow (z in the rest frame), then all about the proximal joint:
    rotations about z commute, so a distal point is P -> rot(a1 + a2')(P - c2) + rot(a1)(c2 - c1) + c1;
    with the root rotation and the camera that is per candidate row an affine map of the fixed offsets
    (dx, dy): u = p dx + q dy + r (+ the z term). The proximal points depend on a1 only: they are scored
    once per distinct a1 (the grids repeat each a1 over all the a2 offsets). A foot on an ankle hinge keeps
    its ``angles``' ankle angle (the Gauss-Newton fit turns it): its points are turned about the ankle first.
    """
    _, c1, c2, sgn2, _, ankle = statics
    level, img, R, s, off = st.level, st.img, st.R, st.s, st.off
    sel = sel_level_key(track, level)
    _, on_prox, on_dist = track.limb_points[i]
    prox, dist = sel & on_prox, sel & on_dist
    Pp, Pd = track.pts.rest[prox], track.pts.rest[dist]
    if ankle is not None and angles[ankle[0]] != 0.0:
        Pd = _turned_foot(Pd, track.pts.segments[dist] == ankle[1], float(angles[ankle[0]]), ankle[2])
    T = np.concatenate([track.key[level][prox], track.key[level][dist]])
    Px = np.concatenate([Pp[:, 0], Pd[:, 0]])
    Py = np.concatenate([Pp[:, 1], Pd[:, 1]])
    Pz = np.concatenate([Pp[:, 2], Pd[:, 2]])
    n1 = len(Pp)
    dxp, dyp = Px[:n1] - c1[0], Py[:n1] - c1[1]
    dxd, dyd = Px[n1:] - c2[0], Py[n1:] - c2[1]
    K = R[:2, :2] * s
    kz = [(R[0, 2] * s) * Pz + off[0], (R[1, 2] * s) * Pz + off[1]]
    dc = c2[:2] - c1[:2]
    # per pixel, 1 where no nearer segment of another limb or the trunk covers it (an image: the
    # candidates' nearest-pixel lookups are one OpenCV remap)
    free = (~occ_lut).view(np.uint8)[st.labels]
    Tp, Td = T[:n1], T[n1:]

    def score(a1: np.ndarray, a2: np.ndarray):
        ua1, inv = np.unique(a1, return_inverse=True)
        cu, su = np.cos(ua1), np.sin(ua1)
        sp, np_, gp = _block_terms(img, free, tau, K, kz, n1, 0, cu, su, c1[0], c1[1], dxp, dyp, Tp)
        b = a1 + sgn2 * a2
        ca, sa, cb, sb = np.cos(a1), np.sin(a1), np.cos(b), np.sin(b)
        ox = ca * dc[0] - sa * dc[1] + c1[0]  # distal block's offset: rot(a1)(c2 - c1) + c1
        oy = sa * dc[0] + ca * dc[1] + c1[1]
        sd, nd, gd = _block_terms(img, free, tau, K, kz, len(Td), n1, cb, sb, ox, oy, dxd, dyd, Td)
        n_seen = np_[inv] + nd
        fit = (sp[inv] + sd) / np.maximum(n_seen, 1)
        return fit, n_seen / (n1 + len(Td)), n_seen, gp[inv] + gd

    return score


def _turned_foot(P: np.ndarray, foot: np.ndarray, angle: float, centre: np.ndarray) -> np.ndarray:
    """Rest points ``P`` (n, 3) with those of the ``foot`` turned by ``angle`` about the ankle hinge
    (``+z`` through ``centre``), as the chain poses them before the knee and hip."""
    out = P.copy()
    c, s = np.cos(angle), np.sin(angle)
    dx, dy = P[foot, 0] - centre[0], P[foot, 1] - centre[1]
    out[foot, 0] = c * dx - s * dy + centre[0]
    out[foot, 1] = s * dx + c * dy + centre[1]
    return out


def _block_terms(img: np.ndarray, free: np.ndarray, tau: float, K: np.ndarray, kz: list, n: int,
                 first: int, c_: np.ndarray, s_: np.ndarray, o_x, o_y, dx: np.ndarray, dy: np.ndarray,
                 T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One block of a limb's points (``n`` points from ``first`` in the limb's order) on ``len(c_)``
    candidate rows: per row the sum of the truncated squared residuals over the points that are seen
    (inside the image, not behind a nearer segment of another part: ``free`` (H, W) uint8 is 0 where
    one covers the pixel), their number and the number within ``tau / 2``."""
    import cv2

    H, W = img.shape
    rows = len(c_)
    if n == 0:
        return np.zeros(rows), np.zeros(rows, dtype=np.intp), np.zeros(rows, dtype=np.intp)
    kernel = compiled(_block_terms_jit)
    if kernel is not None:
        ox = np.broadcast_to(np.asarray(o_x, dtype=float), (rows,))
        oy = np.broadcast_to(np.asarray(o_y, dtype=float), (rows,))
        return kernel(img, free, float(tau), float(K[0, 0]), float(K[0, 1]), float(K[1, 0]), float(K[1, 1]),
                      kz[0][first:first + n], kz[1][first:first + n], np.asarray(c_, dtype=float),
                      np.asarray(s_, dtype=float), ox, oy, dx, dy, T)
    uv = []
    for k, z in ((K[0], kz[0]), (K[1], kz[1])):
        blk = np.multiply((k[0] * c_ + k[1] * s_)[:, None], dx)
        blk += (k[1] * c_ - k[0] * s_)[:, None] * dy
        blk += np.asarray(k[0] * o_x + k[1] * o_y).reshape(-1, 1)
        blk += z[first:first + n]
        uv.append(blk)
    u, v = uv
    inside = (u >= 0) & (u < W - 1) & (v >= 0) & (v < H - 1)
    if n < _REMAP_COLS:
        # the (rows, n) positions as the remap maps: bilinear intensities (as sample_xy) and the
        # nearest pixel of ``free``, clamped to the frame (rounding half to even, as np.rint)
        mx, my = u.astype(np.float32), v.astype(np.float32)
        vals = cv2.remap(img, mx, my, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        near = cv2.remap(free, mx, my, interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        seen = inside
        seen &= near.view(bool)
    else:
        vals = sample_xy(img, u.ravel(), v.ravel()).reshape(u.shape)
        xi = np.clip(np.rint(u), 0, W - 1).astype(np.intp)
        yi = np.clip(np.rint(v), 0, H - 1).astype(np.intp)
        seen = inside & free[yi, xi].view(bool)
    e2 = np.minimum((vals - T[None, :]) ** 2, tau * tau)
    e2 *= seen
    # per-row counts as a float32 product with ones (exact below 2**24; several times faster for rows
    # this short than a boolean sum along them)
    ones = np.ones(n, dtype=np.float32)
    good = (seen & (e2 < _GOOD * tau * tau)).astype(np.float32) @ ones
    return np.sum(e2, axis=1), (seen.astype(np.float32) @ ones).astype(np.intp), good.astype(np.intp)


_REMAP_COLS = 4096  # remap maps must stay under SHRT_MAX columns


def _block_terms_jit(img, free, tau, k00, k01, k10, k11, kz0, kz1, c_, s_, o_x, o_y, dx, dy,
                     T):  # pragma: no cover - compiled (vid2gait._jit)
    """:func:`_block_terms` point by point, compiled by Numba (``kz0``, ``kz1``: the block's z terms;
    ``o_x``, ``o_y`` one per row). Bilinear samples with the border replicated; the nearest pixel
    rounded half to even, as OpenCV's remap."""
    H, W = img.shape
    rows = c_.shape[0]
    n = dx.shape[0]
    sums = np.zeros(rows)
    n_seen = np.zeros(rows, dtype=np.intp)
    n_good = np.zeros(rows, dtype=np.intp)
    tau2 = np.float32(tau * tau)
    quarter = np.float32(_GOOD) * tau2
    one = np.float32(1.0)
    for r in range(rows):
        c, sn = c_[r], s_[r]
        pu, qu = k00 * c + k01 * sn, k01 * c - k00 * sn
        pv, qv = k10 * c + k11 * sn, k11 * c - k10 * sn
        ou, ov = k00 * o_x[r] + k01 * o_y[r], k10 * o_x[r] + k11 * o_y[r]
        acc = 0.0
        ns = 0
        ng = 0
        for i in range(n):
            u = pu * dx[i] + qu * dy[i] + ou + kz0[i]
            v = pv * dx[i] + qv * dy[i] + ov + kz1[i]
            if not (u >= 0.0 and u < W - 1 and v >= 0.0 and v < H - 1):
                continue
            uf = np.float32(u)
            vf = np.float32(v)
            if free[int(np.rint(vf)), int(np.rint(uf))] == 0:
                continue
            x0 = int(np.floor(uf))
            y0 = int(np.floor(vf))
            ax = uf - np.float32(x0)
            ay = vf - np.float32(y0)
            x1 = min(x0 + 1, W - 1)
            y1 = min(y0 + 1, H - 1)
            val = ((one - ay) * ((one - ax) * img[y0, x0] + ax * img[y0, x1])
                   + ay * ((one - ax) * img[y1, x0] + ax * img[y1, x1]))
            e = val - T[i]
            e2 = min(e * e, tau2)
            acc += e2
            ns += 1
            if e2 < quarter:
                ng += 1
        sums[r] = acc
        n_seen[r] = ns
        n_good[r] = ng
    return sums, n_seen, n_good


_GRID = tuple(a.ravel() for a in np.meshgrid(_OFF1, _OFF2, indexing="ij"))
_WIDE_GRID = {kind: tuple(np.radians(a).ravel() for a in np.meshgrid(g1, g2, indexing="ij"))
              for kind, (g1, g2) in _WIDE.items()}
_STATICS: dict[int, tuple] = {}


def _statics(sk) -> list[tuple]:
    """Per limb: segment indices, the two joints' axis points, the distal sign, a per-segment mask, and
    where its last segment turns on a joint of its own (a foot's ankle) that joint, segment and centre."""
    hit = _STATICS.get(id(sk))
    if hit is not None and hit[0] is sk:
        return hit[1]
    out = []
    for j1, j2, names in LIMBS:
        ks = [sk.segment_names.index(nm) for nm in names]
        c1 = np.cross(sk.chain.twists[j1, 3:], sk.chain.twists[j1, :3])
        c2 = np.cross(sk.chain.twists[j2, 3:], sk.chain.twists[j2, :3])
        sgn2 = float(sk.chain.twists[j2, 5])  # +1 elbow (about +z), -1 knee (about -z)
        in_limb = np.zeros(sk.chain.n_segments, dtype=bool)
        in_limb[ks] = True
        ja = sk.chain.joints[ks[-1]] if len(ks) > 2 else -1
        ankle = None if ja < 0 else (ja, ks[-1], np.cross(sk.chain.twists[ja, 3:], sk.chain.twists[ja, :3]))
        out.append((ks, c1, c2, sgn2, in_limb, ankle))
    if len(_STATICS) > 16:
        _STATICS.clear()
    _STATICS[id(sk)] = (sk, out)
    return out


def sel_level_key(track, level: int) -> np.ndarray:
    """Points used at ``level`` that have a keyframe intensity."""
    return track.level_sel[level] & track.key_valid


def limb_support(track, visible: np.ndarray) -> np.ndarray:
    """Fraction of each limb's template points visible, per limb (4,)."""
    n_seg = track.sk.chain.n_segments
    n_all = track.segment_points.tolist()
    n_vis = np.bincount(track.pts.segments[visible], minlength=n_seg).tolist()
    out = []
    for ks in track.limb_segments:
        tot = sum(n_all[k] for k in ks)
        out.append(sum(n_vis[k] for k in ks) / tot if tot else 0.0)
    return np.array(out)




