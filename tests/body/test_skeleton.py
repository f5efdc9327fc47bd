from __future__ import annotations

import json

import numpy as np
import pytest

from vid2gait import Keypoints
from vid2gait.body import Skeleton, render_support
from vid2gait.conventions import JOINT_NAMES, KEYPOINT_NAMES
from vid2gait.errors import InputShapeError, NonFiniteError

K = {n: i for i, n in enumerate(KEYPOINT_NAMES)}


@pytest.mark.parametrize("facing", ["right", "left"])
@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, -20.0])
def test_from_keypoints_inverts_pose_keypoints(facing, yaw_deg):
    rng = np.random.default_rng(7)
    sk = Skeleton()
    ang = rng.uniform(-0.6, 0.9, size=(1, 8))
    root = np.array([[160.0, 110.0, 0.08, 45.6]])
    kp = sk.pose_keypoints(ang, root, facing=facing, yaw=np.radians(yaw_deg))[0]
    fit, pose = Skeleton.from_keypoints(Keypoints(kp, facing=facing))
    # exact keypoints: the closed form plus refinement recover the pose to numerical precision
    np.testing.assert_allclose(pose.angles, ang[0], atol=1e-5)
    assert np.degrees(pose.yaw) == pytest.approx(yaw_deg, abs=1e-3)
    np.testing.assert_allclose(pose.root_row(), root[0], atol=1e-4)
    for key in ("thigh", "shank", "trunk", "upper_arm", "forearm"):
        assert fit.geometry[key] == pytest.approx(sk.geometry[key], rel=1e-5)


def test_from_keypoints_noisy_within_a_degree_or_two():
    rng = np.random.default_rng(8)
    sk = Skeleton()
    ang = np.radians([[20, 15, 25, 10, -20, 30, -15, 45]])
    kp = sk.pose_keypoints(ang, np.array([[160.0, 110.0, 0.0, 45.0]]), facing="right")[0]
    kp = kp + rng.normal(scale=0.5, size=kp.shape)
    _, pose = Skeleton.from_keypoints(Keypoints(kp, facing="right"))
    # 0.5 px noise on a 45 px thigh gives ~0.9 deg per joint (two endpoints), allow 3 deg
    assert np.max(np.abs(np.degrees(pose.angles - ang[0]))) < 3.0


def test_pose_keypoints_shapes_and_nan_rows():
    sk = Skeleton()
    ang = np.zeros((3, 8))
    ang[1, 0] = np.nan
    out = sk.pose_keypoints(ang, np.tile([100.0, 100.0, 0.0, 40.0], (3, 1)), facing="left")
    assert out.shape == (3, 15, 2)
    # a NaN left shoulder blanks the left elbow and wrist of that frame only
    arm = [K["left_elbow"], K["left_wrist"]]
    assert np.isnan(out[1, arm]).all() and np.isfinite(np.delete(out[1], arm, axis=0)).all()
    assert np.isfinite(out[[0, 2]]).all()
    # standing straight: ankle 2 units (80 px) below the hip
    assert out[0, K["left_ankle"], 1] - out[0, K["left_hip"], 1] == pytest.approx(80.0)
    with pytest.raises(InputShapeError, match=r"root must have shape \(3, 4\)"):
        sk.pose_keypoints(ang, np.zeros((3, 3)), facing="left")
    with pytest.raises(ValueError, match="facing must be one of"):
        sk.pose_keypoints(ang, np.zeros((3, 4)), facing="up")


def test_to_dict_round_trip():
    sk = Skeleton({"thigh": 1.1})
    doc = json.loads(json.dumps(sk.to_dict()))
    back = Skeleton.from_dict(doc)
    assert back.geometry == sk.geometry
    with pytest.raises(ValueError, match="unknown skeleton geometry keys"):
        Skeleton({"tail": 1.0})
    with pytest.raises(ValueError, match="not a skeleton description"):
        Skeleton.from_dict({"kind": "other"})


def test_from_keypoints_errors():
    sk = Skeleton()
    kp = sk.pose_keypoints(np.zeros((1, 8)), np.array([[100.0, 100.0, 0.0, 40.0]]), facing="right")[0]
    bad = kp.copy()
    bad[K["left_knee"]] = np.nan
    with pytest.raises(NonFiniteError, match="left_knee"):
        Skeleton.from_keypoints(Keypoints(bad))
    bad = kp.copy()
    bad[K["neck"]] = bad[K["pelvis"]]
    with pytest.raises(InputShapeError, match="zero-length trunk"):
        Skeleton.from_keypoints(Keypoints(bad))
    with pytest.raises(TypeError, match="vid2gait.Keypoints"):
        Skeleton.from_keypoints(kp)


@pytest.mark.parametrize("facing, near", [("right", "right"), ("left", "left")])
def test_support_map_depth_order(facing, near):
    sk = Skeleton()
    # both thighs straight down: they overlap in a side view, the near one must win
    kp = sk.pose_keypoints(np.zeros((1, 8)), np.array([[160.0, 100.0, 0.0, 40.0]]), facing=facing)[0]
    _, pose = Skeleton.from_keypoints(Keypoints(kp, facing=facing), fit_lengths=False)
    sm = render_support(sk, pose, (240, 320))
    x, y = int(round(pose.position[0])), int(round(pose.position[1] + 60))  # mid-shank... mid-thigh region
    seg = sk.segment_names[sm.labels[y - 20, x]]
    assert seg == f"{near}_thigh"
    # the 3-D point of a pixel re-projects onto it (orthographic, pelvis at the camera origin)
    p = sm.points[y - 20, x]
    assert p[0] * pose.scale + pose.position[0] == pytest.approx(x, abs=1e-3)
    # the half-resolution map covers a quarter of the pixels, within rounding at the borders (10 %)
    half = render_support(sk, pose, (120, 160), level_scale=0.5, with_points=False)
    n_full, n_half = np.sum(sm.labels >= 0), np.sum(half.labels >= 0)
    assert n_half == pytest.approx(n_full / 4, rel=0.1)


def test_unknown_joint_blanks_only_the_keypoints_below_it():
    sk = Skeleton()
    ang = np.radians([[10.0, 20.0, 15.0, 30.0, -10.0, 25.0, -5.0, 10.0]])
    root = np.array([[160.0, 110.0, 0.0, 45.0]])
    full = sk.pose_keypoints(ang, root, facing="right")[0]
    ang_nan = ang.copy()
    ang_nan[0, JOINT_NAMES.index("left_shoulder")] = np.nan
    part = sk.pose_keypoints(ang_nan, root, facing="right")[0]
    blank = [KEYPOINT_NAMES.index(n) for n in ("left_elbow", "left_wrist")]
    assert np.isnan(part[blank]).all()
    keep = [i for i in range(len(KEYPOINT_NAMES)) if i not in blank]
    np.testing.assert_allclose(part[keep], full[keep], atol=1e-9)  # the rest of the body is unchanged
    root_nan = root.copy()
    root_nan[0, 0] = np.nan
    assert np.isnan(sk.pose_keypoints(ang, root_nan, facing="right")).all()


def test_thickened_scales_every_radius_but_the_head():
    from vid2gait.body import Skeleton

    sk = Skeleton()
    thick = sk.thickened(1.6)
    head = list(sk.segment_names).index("head")
    ratio = thick.capsule_radii / sk.capsule_radii
    np.testing.assert_allclose(np.delete(ratio, head), 1.6)
    assert ratio[head] == 1.0
    np.testing.assert_array_equal(thick.capsule_ends, sk.capsule_ends)  # lengths unchanged
    again = Skeleton.from_dict(thick.to_dict())  # the thickness travels with the description
    np.testing.assert_allclose(again.capsule_radii, thick.capsule_radii)
    with pytest.raises(ValueError, match="positive"):
        sk.thickened(-1.0)
