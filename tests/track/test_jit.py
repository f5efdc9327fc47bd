"""The compiled (Numba) loops against their NumPy references: the same support maps bit for bit, the same
Gauss-Newton terms to round-off, the same tracked angles."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from vid2gait import _jit
from vid2gait.body import Skeleton
from vid2gait.body._skeleton import Pose
from vid2gait.body._support import _rasterise_jit, rasterise
from vid2gait.synthetic import render_gait
from vid2gait.track import TrackOptions
from vid2gait.track.foreground import background_levels
from vid2gait.track.frame._gauss_newton import data_terms
from vid2gait.track.frame._moments import photometric_moments_jit
from vid2gait.track.frame._points import Pyramid
from vid2gait.track.frame._rows import axes_terms, compose_normal_equations
from vid2gait.track.frame._sampling import _erode_jit, eroded_labels
from vid2gait.track.frame._state import TrackState

pytest.importorskip("numba")


def _numpy(monkeypatch, fn, loop, *args):
    """``fn(*args)`` with the compiled ``loop`` turned off (the NumPy path)."""
    monkeypatch.setitem(_jit._COMPILED, loop, None)
    try:
        return fn(*args)
    finally:
        monkeypatch.undo()


@pytest.mark.parametrize("gait, yaw", [("walk", 0.0), ("run", 0.0), ("walk", 30.0)])
def test_compiled_rasteriser_draws_the_numpy_maps_bit_for_bit(monkeypatch, gait, yaw):
    assert _jit.compiled(_rasterise_jit) is not None
    video = render_gait(gait, 40, rng=3, size=(320, 240), yaw_deg=yaw)
    n_pix = 0
    for t in range(0, 40, 3):
        sk, pose = Skeleton.from_keypoints(video.keypoints_at(t))
        for shift in (0.0, 140.0):  # in the frame, and half out of it (clipped boxes)
            p = Pose(position=pose.position + [shift, 0.0], scale=pose.scale, rotation=pose.rotation,
                     angles=pose.angles, facing=pose.facing, yaw=pose.yaw)
            a = rasterise(sk, p, (240, 320))
            b = _numpy(monkeypatch, rasterise, _rasterise_jit, sk, p, (240, 320))
            assert a[2] == b[2]
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
            n_pix += int(np.sum(a[0] >= 0))
            # the eroded map, on the box, on a box that reaches the frame's edge, on the whole map
            for box in (a[2], (0, a[2][1], a[2][2], 240), None):
                np.testing.assert_array_equal(
                    eroded_labels(a[0], box), _numpy(monkeypatch, eroded_labels, _erode_jit, a[0], box))
    assert n_pix > 20000  # the maps compared hold the figure (about 3000 px each)


def _state_at(gait: str, t: int, offset: float):
    """A tracker state initialised at frame 0 and a pose ``offset`` px / rad off the truth at frame t."""
    video = render_gait(gait, t + 1, rng=2, size=(320, 240))
    sk, pose0 = Skeleton.from_keypoints(video.keypoints_at(0))
    tr = TrackState(sk, pose0, (240, 320), TrackOptions())
    pyr0 = Pyramid(_grey(video.frames[0]), 2)
    vis = tr.visibility(pose0)
    tr.fill_key(pyr0, pose0, vis)
    tr.set_prev(pyr0, pose0, vis)
    _, pose_t = Skeleton.from_keypoints(video.keypoints_at(t))
    off = Pose(position=pose_t.position + offset, scale=pose_t.scale, rotation=pose_t.rotation,
               angles=pose_t.angles + 0.05 * offset, facing=pose_t.facing, yaw=pose_t.yaw)
    return tr, Pyramid(_grey(video.frames[t]), 2), off


def _grey(frame):
    import cv2

    return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame


@pytest.mark.parametrize("gait, t, offset, level, layers", [
    ("walk", 4, 0.5, 0, False), ("walk", 4, 2.0, 1, True), ("run", 6, 1.0, 0, True),
    ("run", 6, -1.5, 1, False)])
def test_compiled_gauss_newton_terms_match_numpy(gait, t, offset, level, layers):
    tr, pyr, pose = _state_at(gait, t, offset)
    if layers:  # the background layer (a median of the first frames) and the segments' gains
        video = render_gait(gait, t + 1, rng=2, size=(320, 240))
        tr.background = background_levels([_grey(f) for f in video.frames], 2)
        tr.fit_opts = replace(tr.fit_opts, layer_noise=2.0, max_segment_gain=2.0)
    bg, prior = tr.background_at(level)
    assert (prior > 0.0) == layers
    kernel = _jit.compiled(photometric_moments_jit)
    assert kernel is not None
    f = 0.5 ** level
    kin, sel = tr.kin_level[level], tr.level_idx[level]
    ref = np.flatnonzero(tr.key_valid[sel] | tr.prev_valid[sel])
    refs = np.stack([tr.key[level][sel][ref], tr.prev[level][sel][ref]])
    ref_ok = np.stack([tr.key_valid[sel][ref], tr.prev_valid[sel][ref]])
    eroded = tr.eroded(pose, level)
    img = pyr.levels[level]
    G = tr.sk.chain.segment_poses(pose.root, pose.angles)
    s = float(pose.scale) * f
    active = tr.active
    terms = data_terms(tr, kin, G, s, pose, f, ref, refs, ref_ok, kin.segments[ref], eroded, img, active)
    assert terms is not None
    H0, g0 = terms
    M, v = tr.moments[level]
    n_on = kernel(G, kin.rest_h, kin.segments, kin.run_of, ref, refs, ref_ok, eroded, img, bg, prior,
                  tr.fit_opts.max_segment_gain, s,
                  float(pose.position[0]) * f, float(pose.position[1]) * f, float(tr.noise),
                  tr.fit_opts.key_weight, tr.fit_opts.prev_weight, M, v)
    axes, wq = axes_terms(tr.sk.chain, G)
    H1, g1 = compose_normal_equations(kin, M, v, axes, wq, active)
    assert n_on > 200  # a frame's worth of visible points
    # float32 residuals and weights, summed in another order: agreement to 1e-4 relative
    assert np.linalg.norm(H1 - H0) <= 1e-4 * np.linalg.norm(H0)
    assert np.linalg.norm(g1 - g0) <= 1e-4 * np.linalg.norm(g0)
    reg = 1e-6 * np.trace(H0) / len(H0) * np.eye(len(H0))  # (a far limb's columns can be empty)
    d0, d1 = np.linalg.solve(H0 + reg, -g0), np.linalg.solve(H1 + reg, -g1)
    assert np.max(np.abs(d1 - d0)) <= 1e-3 * np.max(np.abs(d0)) + 1e-9


def test_tracked_angles_do_not_depend_on_compilation(monkeypatch):
    from vid2gait.track import track_video
    from vid2gait.track.frame import _search

    video = render_gait("run", 40, rng=1, size=(320, 240))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
        monkeypatch.setitem(_jit._COMPILED, photometric_moments_jit, None)
        monkeypatch.setitem(_jit._COMPILED, _rasterise_jit, None)
        monkeypatch.setitem(_jit._COMPILED, _erode_jit, None)
        monkeypatch.setitem(_jit._COMPILED, _search._block_terms_jit, None)
        b = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    diff = np.nanmax(np.abs(a.angles.values - b.angles.values))
    assert np.array_equal(np.isnan(a.angles.values), np.isnan(b.angles.values))
    assert diff < math.radians(0.01)  # (measured 5e-5 deg over 150 frames of a run)


def test_compiled_limb_search_scores_match_numpy(monkeypatch):
    from vid2gait.track.frame import _search

    rng = np.random.default_rng(0)
    img = rng.uniform(0, 255, (120, 160)).astype(np.float32)
    free = (rng.uniform(size=(120, 160)) > 0.2).astype(np.uint8)
    K = np.array([[38.0, 3.0], [-2.5, 37.0]])
    n, rows = 150, 60
    dx, dy = rng.normal(0, 0.4, n), rng.normal(0, 0.1, n)
    kz = [rng.normal(80, 1, n + 20), rng.normal(60, 1, n + 20)]
    a = rng.uniform(-1, 1, rows)
    T = rng.uniform(0, 255, n).astype(np.float32)
    args = (img, free, 30.0, K, kz, n, 20, np.cos(a), np.sin(a), rng.normal(0, 0.05, rows),
            rng.normal(0.5, 0.05, rows), dx, dy, T)
    got = _search._block_terms(*args)
    want = _numpy(monkeypatch, _search._block_terms, _search._block_terms_jit, *args)
    assert np.sum(want[1]) > 0.5 * n * rows  # most points seen (in the frame, on free pixels)
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_array_equal(got[2], want[2])
    np.testing.assert_allclose(got[0], want[0], rtol=1e-4)


def test_compiled_forward_kinematics_and_composition_match_numpy(monkeypatch):
    from vid2gait.body._chain import _revolute_poses_jit
    from vid2gait.track.frame._rows import axes_cache, normal_from_moments_jit

    rng = np.random.default_rng(4)
    tr, _, pose = _state_at("run", 2, 0.5)
    chain = tr.sk.chain
    for trial in range(5):
        angles = pose.angles + rng.normal(0, 0.3, size=pose.angles.shape)
        chain._cache.clear()
        G = chain.segment_poses(pose.root, angles)
        chain._cache.clear()
        G0 = _numpy(monkeypatch, chain.segment_poses, _revolute_poses_jit, pose.root, angles)
        chain._cache.clear()
        np.testing.assert_allclose(G, G0, rtol=0, atol=1e-12)
        kin = tr.kin_level[trial % 2]
        n_run = len(kin.run_starts) - 1
        A = rng.normal(size=(n_run, 6, 8))
        M = A @ A.transpose(0, 2, 1)  # symmetric, positive moments
        v = rng.normal(size=(n_run, 6))
        active = tr.active if trial < 3 else tr.active[tr.active != 9]  # a frozen joint too
        axes, wq = axes_terms(chain, G)
        H0, g0 = compose_normal_equations(kin, M, v, axes, wq, active)
        H1, g1 = np.empty_like(H0), np.empty_like(g0)
        _jit.compiled(normal_from_moments_jit)(G, *axes_cache(chain), kin.run_mask, active, M, v, H1, g1)
        np.testing.assert_allclose(H1, H0, rtol=1e-10, atol=1e-10 * np.abs(H0).max())
        np.testing.assert_allclose(g1, g0, rtol=1e-10, atol=1e-10 * np.abs(g0).max())


def test_compiled_visibility_lookup_matches_numpy(monkeypatch):
    from vid2gait.track.frame._sampling import _visible_jit, visible_xy

    rng = np.random.default_rng(5)
    eroded = rng.integers(-3, 4, size=(60, 80)).astype(np.int16)
    x, y = rng.uniform(-10, 90, 3000), rng.uniform(-10, 70, 3000)
    x[:5] = [np.nan, np.inf, -np.inf, 79.5, -0.5]
    y[5:10] = [np.nan, np.inf, -np.inf, 59.5, 0.5]
    seg = rng.integers(-3, 4, size=3000)
    want = _numpy(monkeypatch, visible_xy, _visible_jit, eroded, x, y, seg)
    got = visible_xy(eroded, x, y, seg)
    assert 300 < want.sum() < 2700
    np.testing.assert_array_equal(got, want)


def test_no_jit_environment_variable_takes_the_numpy_path(monkeypatch):
    def loop(x):  # pragma: no cover - a loop to compile
        return x + 1

    monkeypatch.setenv("VID2GAIT_NO_JIT", "1")
    assert not _jit.enabled() and _jit.compiled(loop) is None
    monkeypatch.delenv("VID2GAIT_NO_JIT")
    _jit._COMPILED.pop(loop)
    assert _jit.enabled()
    fast = _jit.compiled(loop)
    assert fast is not None and fast(41) == 42 and _jit.compiled(loop) is fast  # compiled once
    _jit._COMPILED.pop(loop)
