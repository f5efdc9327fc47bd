"""The fit's ankle hinges (issue 14, ``FitOptions.ankles``): on images of the body model with a texture
fixed to its segments, the Gauss-Newton step recovers a turned foot from a neutral start, compiled and in
NumPy alike; the limb search poses a turned foot as the chain does; the output keeps the eight joints."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from vid2gait import _jit
from vid2gait.body import Pose, Skeleton, root_rotation
from vid2gait.body._support import rasterise
from vid2gait.track import TrackOptions
from vid2gait.track.frame._gauss_newton import refine
from vid2gait.track.frame._moments import photometric_moments_jit
from vid2gait.track.frame._points import Pyramid
from vid2gait.track.frame._search import _statics, _turned_foot
from vid2gait.track.frame._solver import Prior
from vid2gait.track.frame._state import TrackState, with_ankles
from vid2gait.track.frame._step import FrameStep

_SHAPE = (240, 320)
_ANGLES = np.radians([25.0, 30.0, 20.0, 15.0, -20.0, 25.0, -15.0, 40.0])  # a stride's mid-swing


def _pose(ankles_deg=(0.0, 0.0)) -> Pose:
    return Pose(position=np.array([150.0, 95.0]), scale=55.0, rotation=root_rotation(0.05, facing="right"),
                angles=np.r_[_ANGLES, np.radians(ankles_deg)], facing="right")


def _textured(sk: Skeleton, pose: Pose) -> np.ndarray:
    """A grey image (uint8) of the model at ``pose``: each pixel of a segment takes a texture of its
    rest-frame position (the segment's own pattern moves with it; side view, so the image plane is
    the body's x-y plane), a flat background elsewhere."""
    labels = rasterise(sk, pose, _SHAPE)[0]
    G = sk.segment_poses(pose)
    img = np.full(_SHAPE, 90.0)
    v, u = np.mgrid[0:_SHAPE[0], 0:_SHAPE[1]]
    cam = np.stack([(u - pose.position[0]) / pose.scale, (v - pose.position[1]) / pose.scale], axis=-1)
    for k in range(sk.chain.n_segments):
        m = labels == k
        if not np.any(m):
            continue
        A, t = G[k, :2, :2], G[k, :2, 3]  # rest x-y -> camera x-y (no z term in a side view)
        x, y = np.linalg.solve(A, (cam[m] - t).T)
        img[m] = 140.0 + 45.0 * np.sin(23.0 * x + 1.3 * k) + 35.0 * np.cos(19.0 * y + 0.7 * k)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _fit_ankles(path_deg, monkeypatch=None) -> np.ndarray:
    """Degrees: the ankles fitted frame after frame on images of the model with its feet turned by each
    of ``path_deg`` in turn, each fit starting at the previous one (the first neutral), against the
    keyframe of the neutral feet, everything else at the truth."""
    sk = Skeleton(ankles=True)
    pose = _pose()
    tr = TrackState(sk, pose, _SHAPE, TrackOptions())
    pyr0 = Pyramid(_textured(sk, pose), 2)
    tr.fill_key(pyr0, pose, tr.visibility(pose))
    step = FrameStep(tr, TrackOptions())
    if monkeypatch is not None:
        monkeypatch.setitem(_jit._COMPILED, photometric_moments_jit, None)
    for ankles in path_deg:
        pyr = Pyramid(_textured(sk, _pose(ankles)), 2)
        prior = step.prior_at(pose)
        pose = refine(tr, pyr, pose, prior, tr.active)
    return np.degrees(pose.angles[8:])


#: toe-off over four frames at 30 Hz: the far (left) foot dorsiflexes to 16 degrees, the near (right)
#: foot plantarflexes to -20 (render-person's mocap: up to 5-6 degrees per frame)
_TOE_OFF = [(4.0 * k, -5.0 * k) for k in range(1, 5)]


def test_the_fit_follows_a_turning_foot_to_within_two_degrees():
    # the pull to neutral (ankle_neutral_sigma) against some 150 foot points costs a fraction of a degree
    got = _fit_ankles(_TOE_OFF)
    assert np.max(np.abs(got - [16.0, -20.0])) < 2.0, got
    one = _fit_ankles([(10.0, -10.0)])  # a 10-degree turn in one frame
    assert np.max(np.abs(one - [10.0, -10.0])) < 1.0, one
    still = _fit_ankles([(0.0, 0.0)] * 2)  # images of neutral feet leave them neutral
    assert np.max(np.abs(still)) < 0.2, still


def test_the_ankle_fit_does_not_depend_on_compilation(monkeypatch):
    if _jit.compiled(photometric_moments_jit) is None:
        pytest.skip("numba not available: the compiled path is the NumPy one")
    a = _fit_ankles(_TOE_OFF[:2])
    b = _fit_ankles(_TOE_OFF[:2], monkeypatch)
    assert np.max(np.abs(a - b)) < 0.01, (a, b)


def test_the_limb_search_turns_the_foot_as_the_chain_does():
    sk = Skeleton(ankles=True)
    for i in (1, 3):  # the legs (LIMBS order)
        ks, *_, ankle = _statics(sk)[i]
        assert ankle is not None and ankle[1] == ks[-1]
        joint, foot, centre = ankle
        rest = sk.capsule_ends[foot]
        angles = np.zeros(10)
        angles[joint] = math.radians(-25.0)
        want = sk.chain.points(np.eye(4), angles, np.array([foot, foot]), rest)
        got = _turned_foot(rest, np.ones(2, dtype=bool), float(angles[joint]), centre)
        np.testing.assert_allclose(got, want, atol=1e-12)
    assert all(s[-1] is None for s in _statics(Skeleton())) and _statics(sk)[0][-1] is None


def test_tracking_with_ankles_reports_the_eight_joints_on_a_stick_walk():
    from vid2gait.synthetic import render_gait
    from vid2gait.track import track_video

    video = render_gait("walk", 30, rng=1, size=(320, 240))
    o = TrackOptions()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps,
                          options=replace(o, fit=replace(o.fit, ankles=True)))
    assert res.angles.values.shape == (30, 8)
    assert res.info["skeleton"].get("ankles") is None  # the reported skeleton: the output's eight joints
    err = np.degrees(np.abs(res.angles.values - video.truth.values))
    near = [2, 3, 6, 7, 4, 5]  # legs and the near (right) arm of a walk facing right
    # issue 3's 1 degree; measured 0.26 (the left knee; the rigid foot: 0.22)
    assert np.nanmax(np.sqrt(np.nanmean(err[:, near] ** 2, axis=0))) < 1.0


def test_with_ankles_pads_the_initial_pose_with_neutral_ankles():
    sk, pose = with_ankles(Skeleton(), Pose(position=np.zeros(2), scale=1.0, rotation=np.eye(3),
                                            angles=_ANGLES, facing="right"))
    assert sk.chain.n_joints == 10 and pose.angles.tolist() == [*_ANGLES.tolist(), 0.0, 0.0]


def test_the_prior_walls_the_ankles_at_30_degrees_and_pulls_them_to_neutral():
    sigma = np.r_[[0.3, 0.3, 0.05, 0.1, 0.1, 0.3], [math.radians(20.0)] * 10]
    neutral = math.radians(5.0)
    pred = Pose(position=np.zeros(2), scale=1.0, rotation=np.eye(3), angles=np.zeros(10), facing="right")
    at = Pose(position=np.zeros(2), scale=1.0, rotation=np.eye(3),
              angles=np.r_[np.zeros(8), math.radians(35.0), math.radians(-10.0)], facing="right")
    h, g = Prior(pred, sigma, neutral_sigma=neutral).diagonal_terms(at)
    lam, wall, pull = 1 / math.radians(20.0) ** 2, 1 / math.radians(1.0) ** 2, 1 / neutral ** 2
    # left ankle 5 deg past its +30 limit: the prediction's, the wall's and the neutral pull's gradients
    assert g[14] == pytest.approx((lam + pull) * math.radians(35.0) + wall * math.radians(5.0))
    assert h[14] == pytest.approx(lam + pull + wall)
    assert g[15] == pytest.approx((lam + pull) * math.radians(-10.0)) and h[15] == pytest.approx(lam + pull)
    # the eight joints and a rigid skeleton's prior are as before
    h8, g8 = Prior(pred, sigma).diagonal_terms(at)
    np.testing.assert_array_equal(h8[:14], h[:14])
    rigid = Pose(position=np.zeros(2), scale=1.0, rotation=np.eye(3), angles=np.zeros(8), facing="right")
    assert len(Prior(rigid, sigma[:14], neutral_sigma=neutral).diagonal_terms(rigid)[0]) == 14
