"""The silhouette rows of one Gauss-Newton step (issue 14, :mod:`._silhouette`), compiled (Numba,
:mod:`vid2gait._jit`) into the run moments that the photometric kernel fills, and the same rows in NumPy.

Both kinds of row read one field of the frame's level: the silhouette's signed distance ``d`` (level px,
positive outside the foreground, 0 on its boundary) and its gradient, bilinearly sampled.

* **Inside** rows: core points on each segment's axis, counted where the support map at the point is
  its own segment (not behind a nearer one) and the point is off the foreground (``d > 0``): residual
  ``d``, row ``grad d . d uv / d phi``.
* **Outline** rows: rim points on the model's outer outline (one probe outward background in the support
  map, one probe inward their own segment, as :mod:`._shape_rows`), above the ground band (the shadow
  lies there) and where the silhouette's nearest boundary lies along their normal (``grad d . n`` at
  least :data:`MIN_ALIGNMENT`): residual ``d`` (signed; positive only for :data:`RIM_IN`), row
  ``grad d . d uv / d phi`` (the chamfer linearisation; ``n . d uv / d phi`` with the distance's value,
  tried first, is the wrong linearisation where the nearest boundary is oblique: one step undid 45-65 %
  of a 3-px shift of a stick figure). Both rims of a limb in a wide trouser leg pull outward alike,
  which centres the limb in it.

Each row's weight is ``weight`` times the Tukey biweight of its residual at ``max_px``, a rim inside the
silhouette (negative residual) at ``out_px`` (none where that is 0: inward pulls only).
"""

from __future__ import annotations

import numpy as np

from ._rows import design_rows
from ._shape_rows import _bilinear

__all__ = ["CORE", "RIM_IN", "RIM", "MIN_ALIGNMENT", "silhouette_moments_jit", "silhouette_rows",
           "silhouette_normal_terms"]

#: the kinds of point: a core point (inside rows); a rim point that only pulls inward (the head's: hair;
#: the feet's: a shoe's top inside the trouser hem, its sole in the shadow); a rim point pulled both ways
#: (the sides of the limbs and the trunk: both rims of a limb in a wide sleeve pull outward alike; with
#: the head's and feet's rims signed, a model thinner than the person rose by 2-3 px on a render-person
#: frame, nothing pulling it down but the soles, which the ground band leaves out)
CORE, RIM_IN, RIM = 0, 1, 2
#: an outline point pulls along its normal only where the silhouette's nearest boundary lies within 60 deg
#: of it (at a limb's end or a crotch the nearest boundary is across the axis: no pull sideways)
MIN_ALIGNMENT = 0.5


def silhouette_moments_jit(G, rest_h, axis_h, segments, kind, seg_run, labels, field, ground_y, s, ox, oy,
                           weight, max_px, out_px, probe, M, v):  # pragma: no cover - compiled
    """The silhouette rows' root moments added into ``M`` (n_run, 6, 6) and ``v`` (n_run, 6) (not zeroed:
    the photometric kernel's are there), compiled by Numba; :func:`silhouette_rows` in NumPy. Points
    ``rest_h`` (n, 4) with ``axis_h`` beside them, ``kind`` each one's (:data:`CORE`, :data:`RIM_IN`,
    :data:`RIM`). Returns the number of rows added."""
    H, W, one, n_used = labels.shape[0], labels.shape[1], np.float32(1.0), 0
    for i in range(segments.shape[0]):
        k, r0, r1, r2 = segments[i], rest_h[i, 0], rest_h[i, 1], rest_h[i, 2]
        run = seg_run[k]
        X = G[k, 0, 0] * r0 + G[k, 0, 1] * r1 + G[k, 0, 2] * r2 + G[k, 0, 3]
        Y = G[k, 1, 0] * r0 + G[k, 1, 1] * r1 + G[k, 1, 2] * r2 + G[k, 1, 3]
        x, y = X * s + ox, Y * s + oy
        if run < 0 or not (np.isfinite(x) and np.isfinite(y)):
            continue
        nx, ny = 0.0, 0.0
        if kind[i] != CORE:
            a0, a1, a2 = axis_h[i, 0], axis_h[i, 1], axis_h[i, 2]
            nx = (X - (G[k, 0, 0] * a0 + G[k, 0, 1] * a1 + G[k, 0, 2] * a2 + G[k, 0, 3])) * s
            ny = (Y - (G[k, 1, 0] * a0 + G[k, 1, 1] * a1 + G[k, 1, 2] * a2 + G[k, 1, 3])) * s
            nn = np.sqrt(nx * nx + ny * ny)
            if not (nn > 1e-6 and y <= ground_y):
                continue
            nx, ny = nx / nn, ny / nn
            xo, yo = np.rint(x + probe * nx), np.rint(y + probe * ny)
            xi, yi = np.rint(x - probe * nx), np.rint(y - probe * ny)
            if not (0.0 <= xo <= W - 1.0 and 0.0 <= yo <= H - 1.0 and 0.0 <= xi <= W - 1.0
                    and 0.0 <= yi <= H - 1.0):
                continue
            if labels[int(yo), int(xo)] != -1 or labels[int(yi), int(xi)] != k:
                continue
        else:
            xr, yr = np.rint(x), np.rint(y)
            if not (0.0 <= xr <= W - 1.0 and 0.0 <= yr <= H - 1.0) or labels[int(yr), int(xr)] != k:
                continue
        xf, yf = np.float32(x), np.float32(y)
        fx0, fy0 = np.floor(xf), np.floor(yf)
        ax, ay = xf - fx0, yf - fy0
        bx, by = one - ax, one - ay
        ix0, iy0 = int(fx0), int(fy0)
        ix1 = min(max(ix0 + 1, 0), W - 1)
        iy1 = min(max(iy0 + 1, 0), H - 1)
        ix0 = min(max(ix0, 0), W - 1)
        iy0 = min(max(iy0, 0), H - 1)
        f0 = (by * (bx * field[iy0, ix0, 0] + ax * field[iy0, ix1, 0])
              + ay * (bx * field[iy1, ix0, 0] + ax * field[iy1, ix1, 0]))
        f1 = (by * (bx * field[iy0, ix0, 1] + ax * field[iy0, ix1, 1])
              + ay * (bx * field[iy1, ix0, 1] + ax * field[iy1, ix1, 1]))
        f2 = (by * (bx * field[iy0, ix0, 2] + ax * field[iy0, ix1, 2])
              + ay * (bx * field[iy1, ix0, 2] + ax * field[iy1, ix1, 2]))
        e = float(f0)
        if kind[i] != CORE:  # signed, where the nearest boundary lies along the normal
            if not (np.isfinite(e) and f1 * nx + f2 * ny >= MIN_ALIGNMENT):
                continue
            if kind[i] == RIM_IN and e <= 0.0:
                continue
        elif not (e > 0.0 and np.isfinite(f1) and np.isfinite(f2)):  # off the foreground only
            continue
        g0, g1 = float(f1) * s, float(f2) * s
        reach = out_px if e < 0.0 else max_px  # (only a signed rim has e < 0 here)
        if not reach > 0.0:
            continue
        u = min(abs(e) / reach, 1.0)
        wt = weight * (1.0 - u * u) ** 2
        if wt == 0.0:
            continue
        n_used += 1
        Z = G[k, 2, 0] * r0 + G[k, 2, 1] * r1 + G[k, 2, 2] * r2 + G[k, 2, 3]
        rr = (g0, g1, g0 * X + g1 * Y, -Z * g1, Z * g0, X * g1 - Y * g0)
        we = wt * e
        for p in range(6):
            wp = wt * rr[p]
            v[run, p] += we * rr[p]
            for q in range(6):
                M[run, p, q] += wp * rr[q]
    return n_used


def _visible_core(G, rest_h, segments, pick, seg_run, labels, s, ox, oy):
    """The core points ``pick`` seen at their own segment in ``labels``: indices, camera points (3, m),
    x, y."""
    P = np.einsum("nab,nb->an", G[segments[pick], :3, :], rest_h[pick])
    x, y = P[0] * s + ox, P[1] * s + oy
    H, W = labels.shape
    seg = segments[pick]
    with np.errstate(invalid="ignore"):
        xr, yr = np.rint(x), np.rint(y)
        ok = np.isfinite(x) & np.isfinite(y) & (seg_run[seg] >= 0)
        ok &= (xr >= 0) & (xr <= W - 1) & (yr >= 0) & (yr <= H - 1)
    idx = np.flatnonzero(ok)
    idx = idx[labels[yr[idx].astype(np.intp), xr[idx].astype(np.intp)] == seg[idx]]
    return pick[idx], P[:, idx], x[idx], y[idx]


def _outer_outline(G, rest_h, axis_h, segments, pick, seg_run, labels, s, ox, oy, ground_y, probe):
    """The rim points ``pick`` on the model's outer outline above ``ground_y``: indices, camera points
    (3, m), x, y and unit image normals (2, m)."""
    seg = segments[pick]
    P = np.einsum("nab,nb->an", G[seg, :3, :], rest_h[pick])
    Pa = np.einsum("nab,nb->an", G[seg, :2, :], axis_h[pick])
    x, y = P[0] * s + ox, P[1] * s + oy
    nx, ny = (P[0] - Pa[0]) * s, (P[1] - Pa[1]) * s
    nn = np.hypot(nx, ny)
    H, W = labels.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        nx, ny = nx / nn, ny / nn
        xo, yo = np.rint(x + probe * nx), np.rint(y + probe * ny)
        xi, yi = np.rint(x - probe * nx), np.rint(y - probe * ny)
        ok = (nn > 1e-6) & np.isfinite(x) & np.isfinite(y) & (y <= ground_y) & (seg_run[seg] >= 0)
        ok &= (xo >= 0) & (xo <= W - 1) & (yo >= 0) & (yo <= H - 1)
        ok &= (xi >= 0) & (xi <= W - 1) & (yi >= 0) & (yi <= H - 1)
    idx = np.flatnonzero(ok)
    ok[idx] = ((labels[yo[idx].astype(np.intp), xo[idx].astype(np.intp)] == -1)
               & (labels[yi[idx].astype(np.intp), xi[idx].astype(np.intp)] == seg[idx]))
    idx = np.flatnonzero(ok)
    return pick[idx], P[:, idx], x[idx], y[idx], np.stack([nx[idx], ny[idx]])


def silhouette_rows(G, rest_h, axis_h, segments, kind, seg_run, labels, field, ground_y, s, ox, oy, max_px,
                    out_px, probe) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`silhouette_moments_jit`'s rows in NumPy, inside rows first: the points that give a row
    (indices), their camera points (3, m), residuals (m,), Tukey factors (m,) and image directions (2, m)."""
    core = np.flatnonzero(kind == CORE)
    ic, Pc, xc, yc = _visible_core(G, rest_h, segments, core, seg_run, labels, s, ox, oy)
    fc = _bilinear(field, xc.astype(np.float32), yc.astype(np.float32), slice(0, 3))
    with np.errstate(invalid="ignore"):
        kc = (fc[:, 0] > 0.0) & np.isfinite(fc[:, 1]) & np.isfinite(fc[:, 2])
    rim = np.flatnonzero(kind != CORE)
    io, Po, xo, yo, nrm = _outer_outline(G, rest_h, axis_h, segments, rim, seg_run, labels, s, ox, oy,
                                         ground_y, probe)
    fo = _bilinear(field, xo.astype(np.float32), yo.astype(np.float32), slice(0, 3))
    with np.errstate(invalid="ignore"):
        ko = np.isfinite(fo[:, 0]) & (fo[:, 1] * nrm[0] + fo[:, 2] * nrm[1] >= MIN_ALIGNMENT)
        ko &= (kind[io] == RIM) | (fo[:, 0] > 0.0)
    e = np.concatenate([fc[kc, 0], fo[ko, 0]]).astype(float)
    reach = np.where(e < 0.0, out_px, max_px)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.minimum(np.abs(e) / reach, 1.0)
    tk = (1.0 - u * u) ** 2
    keep = (reach > 0.0) & (tk > 0.0)
    idx = np.concatenate([ic[kc], io[ko]])
    PT = np.concatenate([Pc[:, kc], Po[:, ko]], axis=1)
    d = np.concatenate([fc[kc, 1:], fo[ko, 1:]]).T.astype(float)
    return idx[keep], PT[:, keep], e[keep], tk[keep], d[:, keep]


def silhouette_normal_terms(G, sl, s, ox, oy, active, axes, wq) -> tuple[np.ndarray, np.ndarray, int]:
    """``(H, g)`` on the active parameters of the silhouette rows of :class:`._silhouette.SilhouetteLevel`
    ``sl`` at segment poses ``G`` and the number of rows (NumPy; :func:`silhouette_moments_jit` compiled)."""
    p = sl.points
    idx, PT, e, tk, d = silhouette_rows(G, p.rest_h, p.axis_h, p.segments, p.kind, sl.seg_run, sl.labels,
                                        sl.field, sl.ground_y, s, ox, oy, sl.max_px, sl.out_px,
                                        sl.probe_px)
    wt = sl.weight * tk
    A = design_rows(PT, np.ascontiguousarray(p.mask[idx].T), d[0], d[1], s, axes, wq)
    H = (A * wt) @ A.T
    g = A @ (wt * e)
    return H[np.ix_(active, active)], g[active], len(idx)
