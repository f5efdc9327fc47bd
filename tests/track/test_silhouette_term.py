"""The silhouette term of issue 14 (frame/_silhouette.py, frame/_silhouette_rows.py): the field against
the clip's background, the rows compiled and in NumPy, a fit on the rows alone pulling a displaced pose
back onto a rendered figure, and the gate of a walker in place. (No test that the term improves a
footage-like render: it does not robustly, docs/benchmarks_person.md "Silhouette term".)"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vid2gait import _jit
from vid2gait.body import Pose, Skeleton
from vid2gait.synthetic import render_gait
from vid2gait.track import TrackOptions
from vid2gait.track.foreground import background_levels
from vid2gait.track.frame._points import Pyramid
from vid2gait.track.frame._rows import axes_terms, compose_normal_equations
from vid2gait.track.frame._silhouette import keeps_silhouette, silhouette_field, silhouette_level
from vid2gait.track.frame._silhouette_rows import CORE, silhouette_moments_jit, silhouette_normal_terms
from vid2gait.track.frame._solver import apply_update
from vid2gait.track.frame._state import TrackState

_CMU_WALK = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"


def _grey(frame):
    import cv2

    return (cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame).astype(np.float32)


def _setup(t: int, *, gait: str = "walk", rng: int = 2, n: int = 30):
    """A state with the clip's background at frame ``t``'s true pose, the pyramid of frame ``t``."""
    video = render_gait(gait, n, rng=rng, size=(320, 240))
    grey = [_grey(f) for f in video.frames]
    sk, truth = Skeleton.from_keypoints(video.keypoints_at(t))
    o = TrackOptions()
    # (the rows' mechanism: a rim inside the silhouette pulled outward over the whole range)
    fit = replace(o.fit, silhouette_weight=1.0, silhouette_outward_px=o.fit.silhouette_max_px)
    tr = TrackState(sk, truth, (240, 320), replace(o, fit=fit))
    tr.silhouette = background_levels(grey, 2)
    return tr, Pyramid(grey[t], 2), truth


def _moved(pose: Pose, shift=(0.0, 0.0), joint: int | None = None, by: float = 0.0) -> Pose:
    angles = pose.angles.copy()
    if joint is not None:
        angles[joint] += by
    return Pose(position=pose.position + np.asarray(shift, dtype=float), scale=pose.scale,
                rotation=pose.rotation, angles=angles, facing=pose.facing, yaw=pose.yaw)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0])
def test_field_is_the_signed_distance_to_a_known_bar(angle_deg):
    """A bar 9 px wide (a limb), upright or tilted, on a flat background: the field is its signed
    distance (the boundary half a pixel beyond its pixel centres; median error under 0.25 px, at most
    0.75 px on the staircase of a tilted edge), its gradient pointing outward, NaN outside the box."""
    yy, xx = np.mgrid[0:80, 0:100].astype(np.float32)
    a = np.radians(angle_deg)
    across = (xx - 50) * np.cos(a) - (yy - 40) * np.sin(a)  # signed distance across the bar's axis
    bg = np.full((80, 100), 100.0, dtype=np.float32)
    img = np.where(np.abs(across) <= 4.5, 160.0, 100.0).astype(np.float32)
    field = silhouette_field(img, bg, (20, 10, 80, 70))
    assert field is not None
    near = (np.abs(across) < 10.0) & np.isfinite(field[..., 0])
    near[:, :25] = near[:, 75:] = near[:15] = near[65:] = False  # (clear of the box's border)
    err = np.abs(field[..., 0][near] - (np.abs(across[near]) - 4.5))
    assert np.median(err) < 0.25
    assert np.max(err) < 0.75
    grad = field[..., 1:][near & (np.abs(across) > 1.0)]
    side = np.sign(across[near & (np.abs(across) > 1.0)])
    outward = np.stack([np.cos(a) * side, -np.sin(a) * side], axis=1)
    assert np.median(np.sum(grad * outward, axis=1)) > 0.9
    assert np.all(np.isnan(field[:5, :5, 0]))
    assert silhouette_field(bg, bg, (20, 10, 80, 70)) is None  # no foreground: no field
    # a given foreground mask (the silhouette check's colour masks) gives the same field
    given = silhouette_field(bg, bg, (20, 10, 80, 70), mask=img > 130.0)
    assert given is not None and np.allclose(given, field, equal_nan=True)


@pytest.mark.parametrize("t, shift, level", [(6, (1.5, -1.0), 0), (12, (-2.0, 1.0), 1)])
def test_compiled_silhouette_rows_match_numpy(t, shift, level):
    kernel = _jit.compiled(silhouette_moments_jit)
    if kernel is None:
        pytest.skip("Numba is not installed (or VID2GAIT_NO_JIT is set)")
    tr, pyr, truth = _setup(t)
    pose = _moved(truth, shift, 3, 0.1)
    sl = silhouette_level(tr, pyr, pose, level)
    assert sl is not None
    f = 0.5 ** level
    s, ox, oy = float(pose.scale) * f, float(pose.position[0]) * f, float(pose.position[1]) * f
    G = tr.sk.chain.segment_poses(pose.root, pose.angles)
    axes, wq = axes_terms(tr.sk.chain, G)
    H0, g0, n0 = silhouette_normal_terms(G, sl, s, ox, oy, tr.active, axes, wq)
    M, v = (np.zeros_like(a) for a in tr.moments[level])
    p = sl.points
    n1 = kernel(G, p.rest_h, p.axis_h, p.segments, p.kind, sl.seg_run, sl.labels, sl.field, sl.ground_y, s,
                ox, oy, sl.weight, sl.max_px, sl.out_px, sl.probe_px, M, v)
    H1, g1 = compose_normal_equations(tr.kin_level[level], M, v, axes, wq, tr.active)
    assert n0 > 50 and np.sum(p.kind == CORE) > 50
    assert n1 == n0
    assert np.linalg.norm(H1 - H0) <= 1e-6 * np.linalg.norm(H0)
    assert np.linalg.norm(g1 - g0) <= 1e-6 * np.linalg.norm(g0)


def _fit_rows_alone(tr, pyr, pose, active, levels=(1, 0), steps=6) -> Pose:
    """Gauss-Newton on the silhouette rows alone, coarse to fine (NumPy path)."""
    for level in levels:
        f = 0.5 ** level
        for _ in range(steps):
            sl = silhouette_level(tr, pyr, pose, level)
            assert sl is not None
            G = tr.sk.chain.segment_poses(pose.root, pose.angles)
            axes, wq = axes_terms(tr.sk.chain, G)
            H, g, n = silhouette_normal_terms(G, sl, float(pose.scale) * f, float(pose.position[0]) * f,
                                              float(pose.position[1]) * f, active, axes, wq)
            assert n > 20
            d = np.zeros(14)
            d[active] = -np.linalg.solve(H, g)
            pose = apply_update(pose, d)
    return pose


def test_rows_alone_undo_a_shift_of_the_figure():
    """The root translation fitted on the rows alone from the true pose moved by 3 px (three directions)
    on a stick walk's frame 10: every start ends at the rows' own optimum (within 0.1 px of the one from
    the true pose), which is within 1 px of the truth (measured 0.86 px below the keypoints' pose: the
    render's feet and head against the skeleton's capsules)."""
    tr, pyr, truth = _setup(10)
    home = _fit_rows_alone(tr, pyr, truth, np.array([0, 1])).position
    assert float(np.linalg.norm(home - truth.position)) < 1.0
    for shift in [(3.0, 0.0), (0.0, -3.0), (-2.0, 2.0)]:
        fitted = _fit_rows_alone(tr, pyr, _moved(truth, shift), np.array([0, 1]))
        assert float(np.linalg.norm(fitted.position - home)) < 0.1, shift


@pytest.mark.parametrize("joint, by", [(2, 0.2), (3, -0.25), (6, 0.2), (7, 0.25)])
def test_rows_alone_undo_a_rotation_of_a_leg(joint, by):
    """A hip or knee turned by 11-14 deg and fitted on the rows alone (that joint only), coarse to fine:
    at least 70 % of the turn undone (measured: left hip and knee 0.1 and 1.1 deg left, right 1.4 and
    4.0 deg)."""
    tr, pyr, truth = _setup(10)
    fitted = _fit_rows_alone(tr, pyr, _moved(truth, joint=joint, by=by), np.array([6 + joint]))
    assert abs(fitted.angles[joint] - truth.angles[joint]) < 0.3 * abs(by)


@pytest.mark.parametrize("in_place", [False, True])
def test_gate_keeps_the_term_only_where_the_background_shows_the_person(in_place):
    """A footage-like walk across the frame passes the gate (70 % of its points off the median
    background, measured); the same walk in place is largely part of the median background (42 %) and
    fails it: the term stays off there."""
    from vid2gait.synthetic.person import render_person

    video = render_person(_CMU_WALK, size=(320, 240), n_frames=30, in_place=in_place, gait="walk", rng=0)
    grey = [_grey(f) for f in video.frames]
    sk, pose = Skeleton.from_keypoints(video.keypoints_at(0))
    tr = TrackState(sk, pose, (240, 320), TrackOptions())
    tr.silhouette = background_levels(grey, 2)
    assert keeps_silhouette(tr, Pyramid(grey[0], 2), pose, tr.visibility(pose, 0)) is not in_place


@pytest.mark.slow
def test_tracked_angles_with_silhouette_rows_do_not_depend_on_compilation(monkeypatch):
    """A 20-frame stick walk tracked with the silhouette rows, their compiled kernel against their NumPy
    path (the rest compiled): the same angles within 0.05 deg; and the rows act (the track differs from
    one without them by more than that)."""
    from vid2gait.track import track_video

    if _jit.compiled(silhouette_moments_jit) is None:
        pytest.skip("Numba is not installed (or VID2GAIT_NO_JIT is set)")
    video = render_gait("walk", 20, rng=1, size=(320, 240))
    o = TrackOptions()
    opts = replace(o, fit=replace(o.fit, silhouette_weight=0.3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps, options=opts)
        monkeypatch.setitem(_jit._COMPILED, silhouette_moments_jit, None)
        b = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps, options=opts)
        c = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps, options=o)
    assert np.array_equal(np.isnan(a.angles.values), np.isnan(b.angles.values))
    assert np.nanmax(np.abs(a.angles.values - b.angles.values)) < np.radians(0.05)
    assert np.nanmax(np.abs(a.angles.values - c.angles.values)) > np.radians(0.05)

