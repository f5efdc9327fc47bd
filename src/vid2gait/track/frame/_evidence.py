"""Reliability from likelihoods (issue 14): how much better the person explains a pixel than the clip's
static background does, instead of a fixed grey-level match threshold.

Per template point, two hypotheses for its pixel: the person (the keyframe intensity under its segment's
lighting, a gain and a bias fitted here) and the background (the clip's median image). Each residual is
a Gaussian of the run's noise, truncated at ``k`` noise levels (beyond that a pixel is simply not
explained: clothing folds, another person, a shadow). The posterior of the person with equal priors,
``q = 1 / (1 + exp((min(e_p^2, t^2) - min(e_b^2, t^2)) / 2 s^2))``, is ~1 where only the person explains
the pixel, ~0 where only the background does, and 0.5 where both or neither do: a stale template on the
person's own pixels is no evidence that the model left them, a template slipped onto the grass is.

Where the model's own parts overlap (a forearm across the trunk, the near shank over the far one), a
point's pixel has a third explanation: the part the model puts *behind* it shows through, so the point's
segment is not where the model has it (:func:`behind_residual`). Judged against the better of the
background and that part, such a segment reads ~0 instead of 0.5 ("neither").
"""

from __future__ import annotations

import numpy as np

__all__ = ["behind_residual", "light_changed", "lighting", "person_posterior", "segment_evidence"]


def lighting(values: np.ndarray, template: np.ndarray, segments: np.ndarray, n_segments: int,
             max_gain: float, max_bias: float, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the gain and bias of the template onto the image (least squares of
    ``values ~ gain * template + bias`` over its points; sun to shade, a brighter patch): the gain pulled
    towards 1 by ``ridge`` (grey levels squared, so a segment of uniform colour keeps gain 1 and takes
    the change as a bias), within ``1 / max_gain .. max_gain``, the bias within ``+-max_bias``.
    Segments without points keep gain 1 and bias 0. Returns float64 arrays of ``n_segments``."""
    gain, bias = np.ones(n_segments), np.zeros(n_segments)
    if len(values) == 0:
        return gain, bias
    v, t = values.astype(np.float64), template.astype(np.float64)
    n = np.bincount(segments, minlength=n_segments).astype(float)
    on = n > 0
    m_v = np.bincount(segments, weights=v, minlength=n_segments)[on] / n[on]
    m_t = np.bincount(segments, weights=t, minlength=n_segments)[on] / n[on]
    c_vt = np.bincount(segments, weights=v * t, minlength=n_segments)[on] / n[on] - m_v * m_t
    c_tt = np.bincount(segments, weights=t * t, minlength=n_segments)[on] / n[on] - m_t * m_t
    g = np.clip((c_vt + ridge) / (np.maximum(c_tt, 0.0) + ridge), 1.0 / max_gain, max_gain)
    gain[on] = g
    bias[on] = np.clip(m_v - g * m_t, -max_bias, max_bias)
    return gain, bias


def person_posterior(e_person: np.ndarray, e_background: np.ndarray, sigma: float, k: float) -> np.ndarray:
    """Per point, the posterior that its pixel is the person's (module docstring): residuals against the
    person and the background, noise ``sigma`` (grey levels), truncation at ``k`` noise levels."""
    t2 = (k * sigma) ** 2
    lp = np.minimum(np.asarray(e_person, dtype=np.float64) ** 2, t2)
    lb = np.minimum(np.asarray(e_background, dtype=np.float64) ** 2, t2)
    z = np.clip((lp - lb) / (2.0 * sigma * sigma), -50.0, 50.0)
    return 1.0 / (1.0 + np.exp(z))


def segment_evidence(q: np.ndarray, segments: np.ndarray, n_segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the mean person posterior of its points (0.5 where it has none: no evidence either
    way) and the number of points."""
    n = np.bincount(segments, minlength=n_segments).astype(float)
    s = np.bincount(segments, weights=q, minlength=n_segments)
    mean = np.full(n_segments, 0.5)
    mean[n > 0] = s[n > 0] / n[n > 0]
    return mean, n.astype(int)


def behind_residual(values: np.ndarray, own: np.ndarray, uv: np.ndarray, segments: np.ndarray,
                    uv_behind: np.ndarray, seg_behind: np.ndarray, lit_behind: np.ndarray,
                    shape: tuple[int, int], radius: int, contrast: float) -> np.ndarray:
    """Per seen point (intensity ``values`` at ``uv``, of ``segments``, its own lit keyframe ``own``), the
    smallest absolute difference from the (lit) keyframe intensity ``lit_behind`` of a point of *another*
    segment that the model hides (``uv_behind``, ``seg_behind``: occluded by nearer parts) within
    ``radius`` pixels: how well the part behind explains the pixel. Only a hidden point that differs from
    ``own`` by more than ``contrast`` counts (two legs in the same trousers cannot tell which one a
    pixel shows: no evidence). ``inf`` where no such point is that near."""
    out = np.full(len(values), np.inf)
    if len(values) == 0 or len(uv_behind) == 0:
        return out
    h, w = shape
    xy = np.rint(uv_behind).astype(np.int64)
    inside = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
    xy = xy[inside]
    seg_img = np.full((h, w), -1, dtype=np.int32)
    val_img = np.zeros((h, w), dtype=np.float64)
    seg_img[xy[:, 1], xy[:, 0]] = seg_behind[inside]
    val_img[xy[:, 1], xy[:, 0]] = lit_behind[inside]
    p = np.rint(uv).astype(np.int64)
    v = np.asarray(values, dtype=np.float64)
    for dy in range(-radius, radius + 1):
        y = np.clip(p[:, 1] + dy, 0, h - 1)
        for dx in range(-radius, radius + 1):
            x = np.clip(p[:, 0] + dx, 0, w - 1)
            s = seg_img[y, x]
            b = val_img[y, x]
            ok = (s >= 0) & (s != segments) & (np.abs(b - own) > contrast)
            out[ok] = np.minimum(out[ok], np.abs(v[ok] - b[ok]))
    return out


def light_changed(values: np.ndarray, template: np.ndarray, segments: np.ndarray, n_segments: int,
                  min_points: int, shift: float, min_segments: int) -> bool:
    """Whether the light on the person has changed since the keyframe: at least ``min_segments``
    segments with ``min_points`` points or more are on average more than ``shift`` grey levels brighter
    or darker than their templates (sun to shade moves whole segments; noise, texture and a model slid
    along its limb's texture average out, and one segment slid onto another colour is one)."""
    if len(values) == 0:
        return False
    n = np.bincount(segments, minlength=n_segments)
    d = np.bincount(segments, weights=values.astype(np.float64) - template, minlength=n_segments)
    big = n >= min_points
    return int(np.sum(np.abs(d[big]) > shift * n[big])) >= min_segments
