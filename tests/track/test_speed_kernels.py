"""The compiled kernels of the initialisation's fits against their NumPy references (bit for bit: they
only make the fits cheaper), and the parts clock behind ``TrackResult.timing["parts_seconds"]``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vid2gait import _jit
from vid2gait.body import Skeleton
from vid2gait.track._info import PartClock
from vid2gait.track._shared import draw_capsules
from vid2gait.track.foreground import Silhouettes
from vid2gait.track.init import _capsules as cap
from vid2gait.track.init._calibrate import calibrate_init
from vid2gait.track.init._capsule_fit import _cover_jacobian_jit, _cover_residuals_jit, refine
from vid2gait.track.init._corrected import frame_terms_jit

synthetic = pytest.importorskip("vid2gait.synthetic")
pytest.importorskip("numba")


def _without(monkeypatch, kernels, fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` with the compiled ``kernels`` turned off (the NumPy path)."""
    for k in kernels:
        monkeypatch.setitem(_jit._COMPILED, k, None)
    try:
        return fn(*args, **kwargs)
    finally:
        monkeypatch.undo()


def test_compiled_calibration_fits_the_numpy_correction_bit_for_bit(monkeypatch):
    assert _jit.compiled(frame_terms_jit) is not None
    video = synthetic.render_gait("walk", 40, rng=7)
    sil = Silhouettes(video.frames, video.frame_size)
    tr = video.truth
    offsets = np.radians(np.random.default_rng(3).uniform(-2.0, 2.0, 8))
    root = tr.root + [0.6, -0.5, math.radians(0.5), 0.0]
    known = np.ones(tr.values.shape, bool)
    known[::4, 4:6] = False  # some guessed arm frames: their segments' points weigh nothing
    args = (sil, Skeleton(), tr.values + offsets, root)
    kwargs = {"facing": tr.facing, "yaw": math.radians(5.0), "init_frame": 3, "known": known}
    a = calibrate_init(*args, **kwargs)
    b = _without(monkeypatch, [frame_terms_jit], calibrate_init, *args, **kwargs)
    # the correction moved the pose (so the Jacobian mattered), and both paths found the same to the bit
    assert np.abs(a.correction[4:12]).max() > math.radians(0.5)
    np.testing.assert_array_equal(a.correction, b.correction)
    assert (a.rms_before, a.rms_after, a.frames) == (b.rms_before, b.rms_after, b.frames)
    assert a.n_points == b.n_points > 5000  # the boundary samples (their distances: the kernel's too)


def test_compiled_capsule_fit_refines_to_the_numpy_parameters_bit_for_bit(monkeypatch):
    assert _jit.compiled(_cover_jacobian_jit) is not None
    truth = np.array([160.0, 120.0, 0.05, math.log(40.0), 0.4, 0.2, -0.3, 0.6, 0.3, 0.4, -0.4, 0.3])
    ends, radii = cap.segments(truth, 1)
    sil = draw_capsules(ends, radii, (240, 320))
    start = truth + np.r_[3.0, -2.0, 0.04, 0.03, [0.15, -0.1] * 4]
    every = list(range(len(cap.SEGMENTS)))
    box = (60, 10, 260, 235)
    kwargs = {"cover": [(sil, every)], "inside": [(every, sil)], "max_nfev": 30}
    p, cost = refine(start, 1, box, **kwargs)
    q, cost_q = _without(monkeypatch, [_cover_jacobian_jit, _cover_residuals_jit], refine, start, 1, box,
                         **kwargs)
    # the fit went most of the way back to the drawn pose: the limb angles from 0.125 rad off on average
    # to 0.044 (measured; the pelvis stays 2.4 px high, where the thighs meet the trunk the outline is
    # ambiguous: fit_trunk_colour's reason)
    assert np.abs(p[4:] - truth[4:]).mean() < 0.06
    np.testing.assert_array_equal(p, q)
    assert cost == cost_q


def test_parts_clock_counts_each_part_its_own_time(monkeypatch):
    ticks = iter(float(t) for t in range(100))
    monkeypatch.setattr("vid2gait.track._info.time.perf_counter", lambda: next(ticks))
    monkeypatch.setattr("vid2gait.track._info.time.process_time", lambda: 0.0)
    clock = PartClock()
    with clock.part("outer"):  # enters at 0
        with clock.part("inner"):  # 1 .. 2
            pass
        clock.timed("inner", lambda: None)()  # 3 .. 4
    # leaves at 5: outer holds 0..1, 2..3 and 4..5
    assert clock.seconds == {"outer": 3.0, "inner": 2.0}
    assert clock.timing(10)["loop_fps"] == pytest.approx(10 / 1e-9)  # (no frame loop part: no division by 0)


def test_compiled_capsule_geometry_matches_numpy_bit_for_bit(monkeypatch):
    # segments: the model's capsule ends from 2000 random parameter vectors (both facings);
    # axis_samples: inside points of random capsules, batched as the Jacobian asks, and a zero-length one
    rng = np.random.default_rng(1)
    spread, centre = np.r_[50.0, 50.0, 0.5, 1.0, [1.0] * 8], np.r_[160.0, 120.0, 0.0, 3.0, [0.0] * 8]
    params = rng.normal(size=(2000, 12)) * spread + centre
    kernels = [cap._segments_jit, cap._axis_samples_jit]
    assert all(_jit.compiled(k) is not None for k in kernels)
    capsules = [(rng.normal(size=(12, 2, 2)) * 30, rng.random(12) * 5) for _ in range(200)]
    capsules += [(rng.normal(size=(12, 6, 2, 2)) * 30, rng.random((12, 6)) * 5),
                 (np.zeros((3, 2, 2)), np.ones(3))]

    def geometry():
        segs = [cap.segments(p, (-1, 1)[i % 2]) for i, p in enumerate(params)]
        return segs, [cap.axis_samples(e, r) for e, r in capsules]

    (segs_a, samples_a), (segs_b, samples_b) = geometry(), _without(monkeypatch, kernels, geometry)
    for (ea, ra), (eb, rb) in zip(segs_a, segs_b, strict=True):
        np.testing.assert_array_equal(ea, eb)
        np.testing.assert_array_equal(ra, rb)
    for a, b in zip(samples_a, samples_b, strict=True):
        assert a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def _scene_with_walker(n_channels: int) -> tuple[np.ndarray, np.ndarray]:
    """25 frames (float32) of a textured background under sensor noise (sigma 2) with a block of
    varied colours crossing it, covering columns 30-48 in 60 % of the frames, and the background."""
    rng = np.random.default_rng(5)
    bg = rng.uniform(20.0, 235.0, (60, 80, n_channels)).astype(np.float32)
    frames = np.repeat(bg[None], 25, axis=0) + rng.normal(0.0, 2.0, (25, 60, 80, n_channels))
    for k in range(25):  # 30 px wide, moving 2 px a frame: columns 30-48 are covered in 15 frames
        frames[k, 10:50, 2 * k:2 * k + 30] = rng.uniform(0.0, 255.0, (40, 30, n_channels))
    frames[:, 55:, :10] = rng.uniform(0.0, 255.0, (25, 5, 10, n_channels))  # no colour comes back here
    return frames.astype(np.float32), bg


@pytest.mark.parametrize("n_channels", [3, 1])
def test_compiled_background_model_matches_numpy_bit_for_bit(monkeypatch, n_channels):
    from vid2gait.track.foreground import _background

    assert _jit.compiled(_background._background_jit) is not None
    frames, bg = _scene_with_walker(n_channels)
    a = _background.background(frames)
    b = _without(monkeypatch, [_background._background_jit], _background.background, frames)
    np.testing.assert_array_equal(a, b)
    # the mode is the background where the walker covers a pixel in most frames (a median keeps him):
    # 90th percentile of the error there, mode 2.6 (colour) and 7.1 (grey), median 46.6 and 29.3 measured
    covered = (slice(10, 50), slice(30, 49))
    assert np.percentile(np.abs(a - bg).max(axis=-1)[covered], 90) < 10.0
    assert np.percentile(np.abs(np.median(frames, axis=0) - bg).max(axis=-1)[covered], 90) > 25.0
    # (colour: some pixels have no sample near all three modes, and take the median's path there too)
    assert _background._background_numpy(frames, 16.0, 16)[1][55:, :10].any() == (n_channels == 3)


def test_compiled_blobs_and_capsule_cover_match_numpy_bit_for_bit(monkeypatch):
    from vid2gait.track.foreground import _background

    kernels = [_background._blob_stats_jit, cap._covered_jit]
    assert all(_jit.compiled(k) is not None for k in kernels)
    # blobs: a drawn figure (its area known) among speckle, a view of it, many small components
    truth = np.array([160.0, 120.0, 0.05, math.log(40.0), 0.4, 0.2, -0.3, 0.6, 0.3, 0.4, -0.4, 0.3])
    ends, radii = cap.segments(truth, 1)
    figure = draw_capsules(ends, radii, (240, 320))
    rng = np.random.default_rng(4)
    masks = [figure | (rng.random((240, 320)) < 0.02), figure[20:200, 40:300], rng.random((240, 320)) < 0.3]
    yy, xx = np.mgrid[0:240, 0:320]
    pts = [np.stack([xx.ravel(), yy.ravel()], 1).astype(float), rng.uniform(0.0, 320.0, (20000, 2))]

    def run():
        found = [_background.blobs(m, min_area=a) for m in masks for a in (1, 20)]
        return found, [cap.covered(ends, radii, p) for p in pts]

    (blobs_a, cover_a), (blobs_b, cover_b) = run(), _without(monkeypatch, kernels, run)
    for fa, fb in zip(blobs_a, blobs_b, strict=True):
        assert [(b.area, b.bbox) for b in fa] == [(b.area, b.bbox) for b in fb]
        for a, b in zip(fa, fb, strict=True):
            np.testing.assert_array_equal(a.mask, b.mask)
            np.testing.assert_array_equal(a.centroid, b.centroid)
    # the figure is the largest blob of the first mask, with the speckle that touches it (measured 1.035)
    assert 1.0 <= blobs_a[1][0].area / figure.sum() < 1.05
    np.testing.assert_array_equal(cover_a[0], cover_b[0])
    np.testing.assert_array_equal(cover_a[1], cover_b[1])
    # the cover is the drawn figure up to the rasteriser's rounding at the outline (measured 0.44 % of the
    # frame: 341 outline pixels of the figure's 3619)
    assert np.mean(cover_a[0].reshape(240, 320) != figure) < 0.01


def test_grid_search_masks_are_the_capsules_drawn_one_by_one():
    from vid2gait.track.init import _posefit

    # the batched masks of the grid search against draw_capsules per grid entry, on a sub-sampled grid
    p = np.array([150.0, 110.0, 0.05, math.log(45.0)] + [0.1] * 8)
    step, origin = 3.0, np.array([20.0, 10.0])
    shape = np.mgrid[10:230:step, 20:290:step][0].shape
    chains = (("leg_a", _posefit._LEG_GRID, cap.LEG_A), ("arm_a", _posefit._ARM_GRID, cap.ARM_A))
    for chain, grid, i0 in chains:
        masks = _posefit._masks(p, -1, chain, grid, shape, origin, step)
        seg = cap.CHAIN_SEGMENTS[chain]
        for g in range(0, len(grid), 7):
            q = p.copy()
            q[list(i0)] = grid[g]
            ends, radii = cap.segments(q, -1)
            one = draw_capsules(ends[seg], radii[seg], shape, origin=origin, step=step).ravel()
            np.testing.assert_array_equal(masks[g], one)
        # the limb moves over the grid: its masks differ (a limb of ~2 x 40 px by 6 px cells: 30-60 cells)
        assert 20 < masks.sum(axis=1).mean() < 200 and len({m.tobytes() for m in masks}) > 0.9 * len(grid)
