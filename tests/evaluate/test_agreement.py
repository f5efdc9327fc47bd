"""image_angles and keypoint_agreement against rendered ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.evaluate import image_angles, keypoint_agreement
from vid2gait.synthetic import render_gait


@pytest.fixture(scope="module", params=["right", "left"])
def walk(request):
    return render_gait("walk", n_frames=40, facing=request.param, rng=3, size=(160, 120))


def test_image_angles_are_the_sagittal_angles_in_a_side_view(walk):
    a = image_angles(walk.keypoints, walk.truth.facing)
    assert np.max(np.abs(np.degrees(a - walk.truth.values))) < 0.01


def test_image_angles_differ_in_an_oblique_view():
    v = render_gait("walk", n_frames=40, facing="right", rng=3, size=(160, 120), yaw_deg=45.0)
    err = np.degrees(image_angles(v.keypoints, "right") - v.truth.values)
    assert np.sqrt(np.mean(err ** 2)) > 1.0  # a foreshortened view: only side views compare angle for angle


def test_agreement_on_the_truth_and_off_it(walk):
    kp, n = walk.keypoints, len(walk.keypoints)
    good = keypoint_agreement(kp, np.ones(n), kp, walk.truth.facing)
    assert good.on_person == 1.0 and good.confidently_wrong == 0.0 and good.reported == 1.0
    assert max(good.angle_rmse_deg.values()) < 1e-9
    height = np.ptp(kp[:, :, 1], axis=1).mean()
    off = kp + np.array([0.3 * height, 0.0])  # the whole skeleton beside the person
    bad = keypoint_agreement(off, np.ones(n), kp, walk.truth.facing)
    assert bad.on_person == 0.0 and bad.confidently_wrong == 1.0
    honest = keypoint_agreement(off, np.zeros(n), kp, walk.truth.facing)  # reported unknown: not wrong
    assert honest.reported == 0.0 and honest.confidently_wrong == 0.0


def test_frames_without_reference_are_not_counted(walk):
    kp = walk.keypoints.copy()
    ref = kp.copy()
    ref[::2] = np.nan
    res = keypoint_agreement(kp, np.ones(len(kp)), ref, walk.truth.facing)
    assert res.frames == len(kp) // 2 and res.on_person == 1.0


def test_shapes_are_checked(walk):
    with pytest.raises(ValueError, match="same frames"):
        keypoint_agreement(walk.keypoints[:5], np.ones(4), walk.keypoints[:5], "right")
    with pytest.raises(ValueError, match="facing"):
        image_angles(walk.keypoints, "up")
