"""Person finding on real footage: a crop of OpenCV's vtest.avi (fixtures/people, provenance in its
README) against boxes marked by hand (about 3 px marking error)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vid2gait.people import choose_person, find_people

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "people"
#: The crop's origin in vtest.avi: first frame, x, y.
CROP_FRAME, CROP_X, CROP_Y = 480, 60, 150
#: A box is on the person when its centre and height are within this share of the marked height.
ON_PERSON = 0.2


@pytest.fixture(scope="module")
def people():
    return find_people(FIXTURES / "vtest_walker.mp4")


def test_walker_in_the_vtest_crop_is_chosen_and_on_her(people):
    marks = json.loads((FIXTURES / "vtest_boxes.json").read_text())["walker"]["boxes"]
    chosen = choose_person(people)
    assert chosen.facing == "left" and chosen.is_walker
    on = []
    for frame, ref in marks.items():
        ref = np.array(ref, float) - [CROP_X, CROP_Y, CROP_X, CROP_Y]
        est = chosen.box_at(int(frame) - CROP_FRAME)
        assert est is not None, f"the chosen track has no box at frame {frame}"
        h = ref[3] - ref[1]
        centre_err = np.hypot(*((est[:2] + est[2:]) / 2 - (ref[:2] + ref[2:]) / 2))
        on.append(centre_err <= ON_PERSON * h and abs((est[3] - est[1]) - h) <= ON_PERSON * h)
    # Measured: 6 of 6 marked frames (frame 500, where she passes a standing man, is the closest).
    assert sum(on) >= len(on) - 1, on
    # Stride: counted by eye on the crop's frames 13-33 (legs apart at 13.5, 17, 22.5, 27.5, 32.5: a step
    # every 4.75 frames at 10 fps, 1.05 Hz strides, +-5 %); measured 1.09 Hz.
    assert chosen.stride_hz == pytest.approx(1.05, rel=0.15)
    # Her whole body is in view over most of the crop, and the track is the longest one.
    assert chosen.in_view_share >= 0.8
    assert chosen.n_frames == max(t.n_frames for t in people.tracks)
