"""The skeleton's ankle hinges (issue 14): two joints after the eight output joints, about +z through the
ankles, moving the feet only; neutral (0) is the rigid skeleton's pose, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vid2gait.body import ANKLE_NAMES, Pose, Skeleton, root_rotation
from vid2gait.conventions import JOINT_NAMES
from vid2gait.errors import InputShapeError


def _pose(angles, facing="right"):
    return Pose(position=np.array([160.0, 120.0]), scale=50.0, rotation=root_rotation(0.1, facing=facing),
                angles=np.asarray(angles, dtype=float), facing=facing)


def _walk_angles():
    return np.radians([20.0, 30.0, 25.0, 10.0, -15.0, 20.0, -10.0, 45.0])


def test_ankle_chain_has_ten_joints_and_neutral_is_the_rigid_skeleton_bit_for_bit():
    rigid, hinged = Skeleton(), Skeleton(ankles=True)
    assert hinged.chain.n_joints == 10 and rigid.chain.n_joints == 8
    assert hinged.chain.joint_names == JOINT_NAMES + ANKLE_NAMES
    assert hinged.joint_names == JOINT_NAMES  # the output joints stay the eight
    a = _walk_angles()
    G0 = rigid.segment_poses(_pose(a))
    np.testing.assert_array_equal(hinged.segment_poses(_pose(a)), G0)  # the 8 angles: ankles neutral
    np.testing.assert_array_equal(hinged.segment_poses(_pose(np.r_[a, 0.0, 0.0])), G0)
    turned = _pose(np.r_[a, 0.3, -0.2])  # no keypoint lies on a foot
    np.testing.assert_array_equal(hinged.keypoints_at(turned), rigid.keypoints_at(_pose(a)))
    with pytest.raises(InputShapeError, match=r"\(10,\) or \(8,\)"):
        hinged.segment_poses(_pose(np.zeros(9)))
    with pytest.raises(InputShapeError, match=r"\(8,\)"):
        rigid.segment_poses(_pose(np.zeros(10)))


@pytest.mark.parametrize("deg", [-30.0, -12.0, 25.0])
def test_ankle_turns_only_the_foot_about_the_ankle_toe_up_positive(deg):
    sk = Skeleton(ankles=True)
    a = _walk_angles()
    left, right = sk.segment_names.index("left_foot"), sk.segment_names.index("right_foot")
    G0 = sk.segment_poses(_pose(np.r_[a, 0.0, 0.0]))
    G = sk.segment_poses(_pose(np.r_[a, math.radians(deg), 0.0]))
    others = [k for k in range(sk.chain.n_segments) if k != left]
    np.testing.assert_array_equal(G[others], G0[others])
    # the toe turns by deg about the ankle, in the body frame: toe up for a positive angle
    ankle, toe = sk.capsule_ends[left]
    foot = float(sk.geometry["foot"])
    t = math.radians(deg)
    want = ankle + foot * np.array([math.cos(t), math.sin(t), 0.0])
    got = sk.chain.points(np.eye(4), np.r_[np.zeros(8), t, 0.0], np.array([left]), toe[None])[0]
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert (got[1] > ankle[1]) == (deg > 0)
    assert right in others


def test_ankle_jacobian_columns_match_finite_differences_and_move_only_the_feet():
    sk = Skeleton(ankles=True)
    pose = _pose(np.r_[_walk_angles(), 0.2, -0.1], facing="left")
    segs = np.arange(sk.chain.n_segments)
    pts = sk.capsule_ends[:, 1]
    uv, J = sk.chain.image_jacobian(pose.root, pose.angles, pose.camera, segs, pts)
    assert J.shape == (len(segs), 2, 16)
    h = 1e-6
    for j in (8, 9):
        d = np.zeros(10)
        d[j] = h
        up = sk.chain.image_jacobian(pose.root, pose.angles + d, pose.camera, segs, pts)[0]
        dn = sk.chain.image_jacobian(pose.root, pose.angles - d, pose.camera, segs, pts)[0]
        np.testing.assert_allclose(J[:, :, 6 + j], (up - dn) / (2 * h), atol=1e-5)
        foot = sk.segment_names.index(ANKLE_NAMES[j - 8].replace("ankle", "foot"))
        moved = np.flatnonzero(np.any(J[:, :, 6 + j] != 0, axis=1))
        assert moved.tolist() == [foot]
        # a foot 0.35 units long at 50 px per unit: its toe moves 17.5 px per radian
        assert np.linalg.norm(J[foot, :, 6 + j]) == pytest.approx(50.0 * sk.geometry["foot"], rel=1e-9)


def test_ankles_survive_thickening_and_the_json_round_trip():
    sk = Skeleton({"thigh": 1.1}, ankles=True)
    assert sk.thickened(1.3).ankles and sk.with_ankles() is sk
    doc = sk.to_dict()
    assert doc["ankles"] is True and Skeleton.from_dict(doc).chain.n_joints == 10
    assert "ankles" not in Skeleton().to_dict()  # the rigid skeleton's description is unchanged
    assert Skeleton.from_dict(Skeleton().to_dict()).chain.n_joints == 8
    hinged = Skeleton().with_ankles()
    assert hinged.ankles and hinged.geometry == Skeleton().geometry


def test_compiled_chain_poses_the_ankles_as_numpy_does(monkeypatch):
    from vid2gait import _jit
    from vid2gait.body._chain import _revolute_poses_jit

    if _jit.compiled(_revolute_poses_jit) is None:
        pytest.skip("numba not available: the compiled path is the NumPy one")
    pose = _pose(np.r_[_walk_angles(), 0.25, -0.35], facing="left")
    a = Skeleton(ankles=True).segment_poses(pose)
    monkeypatch.setitem(_jit._COMPILED, _revolute_poses_jit, None)
    b = Skeleton(ankles=True).segment_poses(pose)  # (a new chain: its pose cache is empty)
    np.testing.assert_allclose(a, b, atol=1e-13)
