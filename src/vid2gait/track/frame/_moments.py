"""The fused photometric data terms of one Gauss-Newton step (compiled by Numba, :mod:`vid2gait._jit`)
and the per-segment lighting gain they apply (issue 14), beside :mod:`._rows`' batched NumPy terms."""

from __future__ import annotations

import numpy as np

from ._rows import MAD_TO_SIGMA, TUKEY_C

__all__ = ["photometric_moments_jit", "segment_gains"]


def segment_gains(values: np.ndarray, template: np.ndarray, segments: np.ndarray, n_segments: int,
                  max_gain: float) -> np.ndarray:
    """Per segment, the least-squares gain of the template onto the image, ``sum I T / sum T^2`` over its
    points, within ``1 / max_gain`` and ``max_gain`` (float32, n_segments): sun and shade multiply the
    person's brightness (issue 14's lighting); all 1 where ``max_gain <= 1`` or a segment has no points."""
    gain = np.ones(n_segments, dtype=np.float32)
    if max_gain <= 1.0 or len(values) == 0:
        return gain
    v, t = values.astype(np.float64), template.astype(np.float64)
    s_it = np.bincount(segments, weights=v * t, minlength=n_segments)
    s_tt = np.bincount(segments, weights=t * t, minlength=n_segments)
    on = s_tt > 0.0
    gain[on] = np.clip(s_it[on] / s_tt[on], 1.0 / max_gain, max_gain)
    return gain


def photometric_moments_jit(G, rest_h, segments, run_of, ref, refs, ref_ok, eroded, img, bg, bg_sigma,
                            max_gain, s, ox, oy, noise, key_weight, prev_weight, M,
                            v):  # pragma: no cover - compiled (vid2gait._jit)
    """One Gauss-Newton step's data terms, fused, point by point (compiled by Numba): what
    :func:`._gauss_newton.data_terms` computes in NumPy from :meth:`PointSet.camera_points_T`
    to :func:`normal_equations`, up to the moments that :func:`compose_normal_equations` takes.

    For the points ``ref`` (indices into the level's point set; ``rest_h`` (n, 4), ``segments`` and
    ``run_of`` per point): camera-frame points from segment poses ``G``, image position ``X s + ox``,
    ``Y s + oy``; kept where :func:`visible_xy` keeps them on ``eroded``; bilinear samples (I, I_x, I_y)
    of ``img`` (H, W, 3) with the border replicated; residuals against the keyframe and previous-frame
    references ``refs`` (2, m0), valid where ``ref_ok``; robust scale ``max(noise, 1.4826 median |e|)``
    and Tukey weights at 4.685 scales, times ``key_weight`` / ``prev_weight`` over the scale squared, times
    the point's ownership by the person against the background image ``bg`` (H, W) where
    ``bg_sigma > 0`` (:func:`vid2gait.track.foreground.ownership`); the keyframe references times
    each segment's gain (:func:`segment_gains`, within ``1 / max_gain`` and ``max_gain``); the run
    moments of the root rows are added into ``M`` (n_run, 6, 6) and ``v`` (n_run, 6) (zeroed here).
    Returns the number of points kept.
    """
    H, W = eroded.shape
    m0 = ref.shape[0]
    keep = np.empty(m0, dtype=np.int64)
    X_ = np.empty(m0)
    Y_ = np.empty(m0)
    Z_ = np.empty(m0)
    smp = np.empty((m0, 3), dtype=np.float32)
    ab = np.empty(2 * m0, dtype=np.float32)
    eb = np.zeros(m0, dtype=np.float32)
    layers = bg_sigma > 0.0
    n_seg = G.shape[0]
    s_it = np.zeros(n_seg)
    s_tt = np.zeros(n_seg)
    m = 0
    n_ab = 0
    for j in range(m0):
        i = ref[j]
        k = segments[i]
        r0, r1, r2 = rest_h[i, 0], rest_h[i, 1], rest_h[i, 2]
        X = G[k, 0, 0] * r0 + G[k, 0, 1] * r1 + G[k, 0, 2] * r2 + G[k, 0, 3]
        Y = G[k, 1, 0] * r0 + G[k, 1, 1] * r1 + G[k, 1, 2] * r2 + G[k, 1, 3]
        x = X * s + ox
        y = Y * s + oy
        if not (np.isfinite(x) and np.isfinite(y)):
            continue
        xr = min(max(np.rint(x), 0.0), W - 1.0)
        yr = min(max(np.rint(y), 0.0), H - 1.0)
        if eroded[int(yr), int(xr)] != k:
            continue
        Z = G[k, 2, 0] * r0 + G[k, 2, 1] * r1 + G[k, 2, 2] * r2 + G[k, 2, 3]
        xf = np.float32(x)
        yf = np.float32(y)
        fx0 = np.floor(xf)
        fy0 = np.floor(yf)
        ax = xf - fx0
        ay = yf - fy0
        bx = np.float32(1.0) - ax
        by = np.float32(1.0) - ay
        ix0 = int(fx0)
        iy0 = int(fy0)
        ix1 = min(max(ix0 + 1, 0), W - 1)
        iy1 = min(max(iy0 + 1, 0), H - 1)
        ix0 = min(max(ix0, 0), W - 1)
        iy0 = min(max(iy0, 0), H - 1)
        for c in range(3):
            smp[m, c] = (by * (bx * img[iy0, ix0, c] + ax * img[iy0, ix1, c])
                         + ay * (bx * img[iy1, ix0, c] + ax * img[iy1, ix1, c]))
        if layers:
            eb[m] = smp[m, 0] - (by * (bx * bg[iy0, ix0] + ax * bg[iy0, ix1])
                                 + ay * (bx * bg[iy1, ix0] + ax * bg[iy1, ix1]))
        if ref_ok[0, j]:
            s_it[k] += smp[m, 0] * refs[0, j]
            s_tt[k] += refs[0, j] * refs[0, j]
        keep[m] = j
        X_[m] = X
        Y_[m] = Y
        Z_[m] = Z
        m += 1
    M[:] = 0.0
    v[:] = 0.0
    if m == 0:
        return 0
    gain = np.ones(n_seg, dtype=np.float32)
    if max_gain > 1.0:
        for k in range(n_seg):
            if s_tt[k] > 0.0:
                gain[k] = np.float32(min(max(s_it[k] / s_tt[k], 1.0 / max_gain), max_gain))
    for q in range(m):
        j = keep[q]
        if ref_ok[0, j]:
            ab[n_ab] = abs(smp[q, 0] - gain[segments[ref[j]]] * refs[0, j])
            n_ab += 1
        if ref_ok[1, j]:
            ab[n_ab] = abs(smp[q, 0] - refs[1, j])
            n_ab += 1
    med = np.median(ab[:n_ab]) if n_ab else np.float32(np.nan)
    scale = noise
    if med * MAD_TO_SIGMA > scale:  # (a NaN median leaves the noise)
        scale = MAD_TO_SIGMA * med
    c = np.float32(TUKEY_C * scale)
    fac0 = np.float32(key_weight / scale ** 2)
    fac1 = np.float32(prev_weight / scale ** 2)
    one = np.float32(1.0)
    inv2s2 = 0.5 / (bg_sigma * bg_sigma) if layers else 0.0
    for q in range(m):
        j = keep[q]
        i = ref[j]
        e0 = smp[q, 0] - gain[segments[i]] * refs[0, j]
        e1 = smp[q, 0] - refs[1, j]
        u0 = min(abs(e0) / c, one)
        u1 = min(abs(e1) / c, one)
        w0 = (one - u0 * u0) ** 2 * fac0 if ref_ok[0, j] else np.float32(0.0)
        w1 = (one - u1 * u1) ** 2 * fac1 if ref_ok[1, j] else np.float32(0.0)
        if layers:  # the person's ownership against the background (foreground.ownership)
            own = np.float32(1.0 - np.exp(-float(eb[q]) * float(eb[q]) * inv2s2))
            w0 *= own
            w1 *= own
        w = w0 + w1
        we = w0 * e0 + w1 * e1
        if w == 0.0 and we == 0.0:
            continue
        X, Y, Z = X_[q], Y_[q], Z_[q]
        a0 = smp[q, 1] * s
        a1 = smp[q, 2] * s
        rr = (a0, a1, a0 * X + a1 * Y, -Z * a1, Z * a0, X * a1 - Y * a0)
        k = run_of[i]
        for p in range(6):
            wp = w * rr[p]
            v[k, p] += we * rr[p]
            for r in range(p, 6):
                M[k, p, r] += wp * rr[r]
    for k in range(M.shape[0]):
        for p in range(6):
            for r in range(p):
                M[k, p, r] = M[k, r, p]
    return m
