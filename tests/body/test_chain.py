from __future__ import annotations

import numpy as np
import pytest

from vid2gait.body import Camera, Skeleton, exp, hat, root_rotation
from vid2gait.body._skeleton import Pose
from vid2gait.errors import InputShapeError


def _random_setup(rng):
    sk = Skeleton()
    g = exp(rng.normal(size=6) * [1, 1, 1, 0.6, 0.6, 0.6])
    angles = rng.uniform(-1.2, 1.2, size=8)
    cam = Camera(scale=float(rng.uniform(20, 80)), offset=(160.0, 120.0))
    seg = rng.integers(0, sk.chain.n_segments, size=40)
    p0 = sk.capsule_ends[seg, 1] + rng.normal(scale=0.1, size=(40, 3))
    return sk, g, angles, cam, seg, p0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_image_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    sk, g, angles, cam, seg, p0 = _random_setup(rng)
    uv, J = sk.chain.image_jacobian(g, angles, cam, seg, p0)
    eps = 1e-6
    num = np.empty_like(J)
    for c in range(14):
        def f(e, c=c):
            gg, aa, cc = g, angles.copy(), cam
            if c < 6:
                d = np.zeros(6)
                if c == 2:
                    cc = Camera(scale=cam.scale * np.exp(e), offset=cam.offset)
                else:
                    d[c] = e
                    gg = exp(d) @ g
            else:
                aa[c - 6] += e
            return cc.project(sk.chain.points(gg, aa, seg, p0))

        num[:, :, c] = (f(eps) - f(-eps)) / (2 * eps)
    # central differences carry ~eps^2 * |d3| + round-off/eps ~ 1e-10 relative; demand 1e-6 (issue 2)
    rel = np.linalg.norm(J - num) / np.linalg.norm(num)
    assert rel <= 1e-6
    np.testing.assert_allclose(uv, cam.project(sk.chain.points(g, angles, seg, p0)))


def test_zero_update_is_zero_motion():
    rng = np.random.default_rng(5)
    sk, g, angles, cam, seg, p0 = _random_setup(rng)
    a = sk.chain.points(g, angles, seg, p0)
    b = sk.chain.points(exp(np.zeros(6)) @ g, angles + 0.0, seg, p0)
    np.testing.assert_array_equal(a, b)


def test_joint_centres_are_fixed_by_own_joint():
    sk = Skeleton()
    g = np.eye(4)
    a0 = np.zeros(8)
    a1 = a0.copy()
    a1[2] = 0.7  # left hip: the hip centre stays, the knee moves
    c0, c1 = sk.chain.joint_centres(g, a0), sk.chain.joint_centres(g, a1)
    np.testing.assert_allclose(c0[2], c1[2], atol=1e-14)
    assert np.linalg.norm(c0[3] - c1[3]) > 0.5


def test_left_perturbation_is_camera_frame_twist():
    rng = np.random.default_rng(6)
    g = exp(rng.normal(size=6))
    d = np.zeros(6)
    d[5] = 1e-7
    p = np.array([0.2, 0.3, 0.4])
    # d/de exp(e d^) g p = d^ (g p): rotation about the camera z axis
    q = g[:3, :3] @ p + g[:3, 3]
    moved = (exp(d) @ g)[:3, :3] @ p + (exp(d) @ g)[:3, 3]
    np.testing.assert_allclose((moved - q) / 1e-7, (hat(d / 1e-7) @ np.r_[q, 1])[:3], atol=1e-6)


def test_bad_angles_shape():
    sk = Skeleton()
    with pytest.raises(InputShapeError, match=r"angles must have shape \(8,\); got \(3,\)"):
        sk.chain.segment_poses(np.eye(4), np.zeros(3))


def test_facing_and_sign_conventions():
    sk = Skeleton()
    for facing, fwd in (("right", 1.0), ("left", -1.0)):
        for name, joint in (("left_hip", 2), ("right_shoulder", 4)):
            a = np.zeros(8)
            a[joint] = 0.5
            pose = Pose(position=np.array([100.0, 100.0]), scale=40.0,
                        rotation=root_rotation(0.0, facing=facing), angles=a, facing=facing)
            kp = sk.keypoints_at(pose)
            from vid2gait.conventions import KEYPOINT_NAMES as K
            dist = {"left_hip": "left_knee", "right_shoulder": "right_elbow"}[name]
            base = name
            # positive flexion moves the distal point toward the facing direction (image x)
            assert fwd * (kp[K.index(dist), 0] - kp[K.index(base), 0]) > 10
        # knee flexion: the ankle goes behind the thigh's line
        a = np.zeros(8)
        a[3] = 0.6
        pose = Pose(position=np.array([100.0, 100.0]), scale=40.0, rotation=root_rotation(0.0, facing=facing),
                    angles=a, facing=facing)
        kp = sk.keypoints_at(pose)
        assert fwd * (kp[K.index("left_ankle"), 0] - kp[K.index("left_knee"), 0]) < -10
        # the head is up (smaller image y) and the trunk leans toward the facing side for positive lean
        pose = Pose(position=np.array([100.0, 100.0]), scale=40.0, rotation=root_rotation(0.2, facing=facing),
                    angles=np.zeros(8), facing=facing)
        kp = sk.keypoints_at(pose)
        assert kp[K.index("head"), 1] < 100 - 50
        assert fwd * (kp[K.index("neck"), 0] - 100) > 5
        assert pose.trunk_lean == pytest.approx(0.2, abs=1e-12)
