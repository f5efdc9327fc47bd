"""Joint-name mapping: sides and body words across CMU, cgspeed, Bandai Namco, Mixamo and Biped rigs."""

from __future__ import annotations

import pytest

from vid2gait.mocap._names import match_segments, split_side


@pytest.mark.parametrize(
    ("name", "side", "body"),
    [
        ("lfemur", "left", "femur"),
        ("rhumerus", "right", "humerus"),
        ("LeftUpLeg", "left", "upleg"),
        ("RightForeArm", "right", "forearm"),
        ("UpperLeg_L", "left", "upperleg"),
        ("LowerArm_R", "right", "lowerarm"),
        ("mixamorig:LeftLeg", "left", "leg"),
        ("Bip01 L Thigh", "left", "thigh"),
        ("l_knee", "left", "knee"),
        ("Hips", None, "hips"),
        ("LHipJoint", None, "lhipjoint"),
        ("lowerneck", None, "lowerneck"),
    ],
)
def test_split_side(name, side, body):
    assert split_side(name) == (side, body)


@pytest.mark.parametrize(
    ("names", "expect"),
    [
        (  # cgspeed CMU BVH: LeftShoulder is the clavicle, LeftArm the humerus
            [
                "Hips",
                "LHipJoint",
                "LeftUpLeg",
                "LeftLeg",
                "LeftFoot",
                "RHipJoint",
                "RightUpLeg",
                "RightLeg",
                "RightFoot",
                "LeftShoulder",
                "LeftArm",
                "LeftForeArm",
                "LeftHand",
                "RightShoulder",
                "RightArm",
                "RightForeArm",
                "RightHand",
            ],
            {
                "left_thigh": "LeftUpLeg",
                "left_shank": "LeftLeg",
                "left_upperarm": "LeftArm",
                "left_forearm": "LeftForeArm",
                "right_upperarm": "RightArm",
            },
        ),
        (  # Bandai Namco
            [
                "joint_Root",
                "Hips",
                "Spine",
                "Chest",
                "Neck",
                "Head",
                "Shoulder_L",
                "UpperArm_L",
                "LowerArm_L",
                "Hand_L",
                "Shoulder_R",
                "UpperArm_R",
                "LowerArm_R",
                "Hand_R",
                "UpperLeg_L",
                "LowerLeg_L",
                "Foot_L",
                "UpperLeg_R",
                "LowerLeg_R",
                "Foot_R",
            ],
            {
                "left_thigh": "UpperLeg_L",
                "right_shank": "LowerLeg_R",
                "left_upperarm": "UpperArm_L",
                "right_forearm": "LowerArm_R",
            },
        ),
        (  # joint-named rig: each joint starts the segment below it
            [
                "pelvis",
                "LeftHip",
                "LeftKnee",
                "LeftAnkle",
                "RightHip",
                "RightKnee",
                "RightAnkle",
                "LeftShoulder",
                "LeftElbow",
                "LeftWrist",
                "RightShoulder",
                "RightElbow",
                "RightWrist",
            ],
            {
                "left_thigh": "LeftHip",
                "left_shank": "LeftKnee",
                "left_upperarm": "LeftShoulder",
                "right_forearm": "RightElbow",
            },
        ),
    ],
)
def test_match_segments(names, expect):
    found, missing = match_segments(names)
    assert missing == []
    for k, v in expect.items():
        assert found[k] == v


def test_match_segments_reports_missing():
    found, missing = match_segments(["lfemur", "ltibia", "rfemur", "lhumerus", "lradius"])
    assert missing == ["right_shank", "right_upperarm", "right_forearm"]
