"""The chosen person's box as a measurement of the root (track/run/_rootbox.py), limbs off the person's box
reported unknown (track/post/_person.py), and the error model checked on real footage: vtest.avi's walker
marked by hand (fixtures/people/vtest_walker_marks.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vid2gait.body import Pose
from vid2gait.conventions import JOINT_NAMES, KEYPOINT_NAMES
from vid2gait.people import choose_person, find_people
from vid2gait.track import FitOptions
from vid2gait.track.post._person import blank_limbs_off_person, blank_off_person
from vid2gait.track.run._buffers import TrackBuffers
from vid2gait.track.run._rootbox import BoxRoot, RootMeasure, box_root

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "people"
_K = {k: i for i, k in enumerate(KEYPOINT_NAMES)}


def _pose(x: float, y: float, scale: float) -> Pose:
    return Pose(position=np.array([x, y]), scale=scale, rotation=np.eye(3), angles=np.zeros(8))


def test_the_measurement_corrects_the_prediction_as_a_kalman_update():
    sigma = np.array(FitOptions().prior_sigma)
    pred = _pose(100.0, 50.0, 20.0)  # prior sd 0.3 units = 6 px at 20 px per unit
    m = RootMeasure(np.array([106.0, 50.0]), sigma_px=np.array([6.0, 6.0]), scale=22.0, sigma_log=0.05)
    start, prior = m.prior(pred, sigma)
    fused = prior.predicted
    # equal precisions: half-way in position, and in log scale (prior sd 0.05 = the measurement's)
    assert fused.position == pytest.approx([103.0, 50.0])
    assert fused.scale == pytest.approx(20.0 * math.sqrt(22.0 / 20.0))
    assert prior.lam[:3] == pytest.approx(2.0 / np.array([0.3, 0.3, 0.05]) ** 2)
    assert prior.lam[3:] == pytest.approx(1.0 / sigma[3:] ** 2)  # rotation and joints untouched
    # 6 px apart with 6 px sd each: 0.7 sd of the innovation, within the gate: the fit starts at pred
    assert start is pred
    # 30 px apart: 3.5 sd, beyond the gate (3.03): the fit starts at the fused pose
    far = RootMeasure(np.array([130.0, 50.0]), sigma_px=np.array([6.0, 6.0]), scale=22.0, sigma_log=0.05)
    start, prior = far.prior(pred, sigma)
    assert start is prior.predicted and start.position[0] == pytest.approx(115.0)
    # a measurement far more precise than the prediction wins
    sharp = RootMeasure(np.array([106.0, 50.0]), sigma_px=np.array([0.06, 0.06]), scale=22.0, sigma_log=0.05)
    assert sharp.prior(pred, sigma)[1].predicted.position[0] == pytest.approx(106.0, abs=0.01)


def test_box_root_follows_the_box_from_the_offset_at_the_start():
    boxes = {0: (np.array([100.0, 50.0, 140.0, 150.0]), 0.6), 5: (np.array([80.0, 60.0, 112.0, 140.0]), 0.6),
             6: (np.array([80.0, 60.0, 112.0, 140.0]), 0.2), 7: (np.array([70.0, 60.0, 122.0, 140.0]), 0.6)}
    root = BoxRoot(boxes.get, factor=2.0, sigma=0.04, scale_sigma=0.05, aspect=0.4)
    assert root.at(5) is None  # no start yet
    root.start(0, _pose(240.0, 200.0, 30.0))  # working px: box centre (240, 200), 200 px tall
    m = root.at(5)
    assert m is not None
    assert m.position == pytest.approx([192.0, 200.0])  # centre (192, 200), same offset in heights
    assert m.scale == pytest.approx(30.0 * 160.0 / 200.0)
    assert m.sigma_px == pytest.approx([0.04 * 160.0 / math.sqrt(0.6)] * 2)
    weak = root.at(6)
    assert weak is not None and weak.sigma_px == pytest.approx(m.sigma_px * math.sqrt(3.0))
    wide = root.at(7)  # 104 working px wide where the person is 64 (0.4 x 160): 20 px more sd in x
    assert wide is not None
    assert wide.sigma_px == pytest.approx([math.hypot(m.sigma_px[0], 20.0), m.sigma_px[1]])
    assert root.at(8) is None  # no box there


class _Person:
    """A person track stand-in: a box 100 px tall at x 100-140 from frame 0 to 9."""

    def box_at(self, frame):
        return np.array([100.0, 50.0, 140.0, 150.0]) if 0 <= frame < 10 else None


def _buffers(n: int = 10) -> TrackBuffers:
    buf = TrackBuffers.empty(n)
    buf.lost[:] = False
    buf.angles[:] = 0.1
    buf.confidence[:] = 0.8
    inside = {"head": (120, 55), "neck": (120, 70), "pelvis": (120, 100), "left_knee": (118, 125),
              "left_ankle": (118, 148), "right_knee": (124, 125), "right_ankle": (124, 148),
              "left_elbow": (112, 90), "left_wrist": (112, 105), "right_elbow": (128, 90),
              "right_wrist": (128, 105)}
    for k, p in inside.items():
        buf.keypoints[:, _K[k]] = p
    return buf


def test_a_leg_off_the_box_is_reported_unknown_and_costs_confidence():
    buf = _buffers()
    buf.keypoints[3, _K["right_ankle"]] = [175.0, 150.0]  # 35 px right of the box: over 0.2 of its height
    buf.keypoints[4, _K["left_knee"]] = [150.0, 125.0]  # 10 px out: within 0.2 of the 100-px height
    counts = blank_limbs_off_person(buf, _Person(), 0.2, 0.25)
    assert counts == {"left_shoulder+elbow": 0, "left_hip+knee": 0, "right_shoulder+elbow": 0,
                      "right_hip+knee": 1}
    knee = JOINT_NAMES.index("right_hip")
    assert np.isnan(buf.angles[3, [knee, knee + 1]]).all() and np.isfinite(buf.angles[3, :knee]).all()
    assert np.isnan(buf.keypoints[3, _K["right_ankle"]]).all()
    assert buf.confidence[3] == pytest.approx(0.6) and buf.confidence[4] == pytest.approx(0.8)
    assert np.isfinite(buf.angles[[0, 4, 9]]).all()


def test_a_frame_whose_head_leaves_the_box_is_forgotten():
    buf = _buffers()
    buf.keypoints[2, _K["head"]] = [120.0, 20.0]  # 30 px above the box: the trunk is not on the person
    assert blank_off_person(buf, _Person(), 0.2) == 1
    assert buf.lost[2] and not buf.lost[[1, 3]].any()


def test_the_box_measures_the_hand_marked_pelvis_of_a_real_walker():
    """The error model on real footage: on the vtest.avi crop (frames 480-565), the chosen walker's box,
    with the pelvis's offset measured at the crop's first marked frame, puts the pelvis within 3 sd of
    the hand-marked pelvis in every marked frame of the crop (sd: BoxRoot's, the widened boxes' x
    included), and within 1 sd in most."""
    marks = json.loads((FIXTURES / "vtest_walker_marks.json").read_text())
    crop_frame, crop_x, crop_y = 480, 60, 150  # the crop's origin (fixtures/people/README.md)
    walker = choose_person(find_people(FIXTURES / "vtest_walker.mp4"))
    opts = FitOptions(root_box_sigma=0.04)  # the error model as measured (off by default: _options.py)
    sigma = opts.root_box_sigma
    root = box_root(opts, walker, 1.0)
    assert root is not None
    rows, sds = [], []
    for f, mark in sorted(marks["frames"].items(), key=lambda kv: int(kv[0])):
        u = int(f) - crop_frame
        box = walker.box_at(u)
        if mark["pelvis"] is None or mark.get("occluded") or box is None or not 0 <= u < 85:
            continue
        h = float(box[3] - box[1])
        centre = np.array([(box[0] + box[2]) / 2, (box[1] + box[3]) / 2])
        rows.append(((np.asarray(mark["pelvis"]) - [crop_x, crop_y]) - centre) / h)
        root.start(u, _pose(*(centre + rows[0] * h), 1.0))  # (the first frame's offset, the sd of frame u)
        m = root.at(u)
        assert m is not None
        sds.append(m.sigma_px / h)
    offsets, sd = np.array(rows), np.array(sds)
    assert len(offsets) >= 10 and sigma > 0
    z = np.abs(offsets - offsets[0]) / sd
    # measured (13 frames): z at most 1.8 in x (frame 560, at the crop's border), 0.95 in y; within 1 sd:
    # 85 % (without the widened boxes' term, frames 494-506 are 2.5-4 sd off in x)
    assert z.max() <= 3.0
    assert np.mean(z <= 1.0) >= 0.6


def test_the_hand_marks_state_their_own_error():
    marks = json.loads((FIXTURES / "vtest_walker_marks.json").read_text())
    spread = []
    for f, again in marks["repeat"]["frames"].items():
        first = marks["frames"][f]
        spread.append(max(np.max(np.abs(np.subtract(first["box"], again["box"]))),
                          np.hypot(*np.subtract(first["pelvis"], again["pelvis"]))))
    assert len(spread) == 5 and max(spread) <= marks["marking_error_px"]["repeat_spread"] + 1e-9
    assert sum(m["pelvis"] is not None for m in marks["frames"].values()) >= 20


def test_an_initialisation_half_a_second_into_a_10_fps_clip_is_tracked_back():
    """vtest.avi 440-620 at 10 fps is initialised at frame 5 (445): under the second that the run back
    asked for, so frames 440-444 were left unknown; 4 frames or more are tracked back, 1-3 are not (the
    guessed hidden limbs of a short back run: InitOptions.min_backward_seconds)."""
    from vid2gait.track import InitOptions, TrackOptions
    from vid2gait.track.run._person import MIN_BACKWARD_FRAMES, tracks_backward

    opts = TrackOptions()
    assert MIN_BACKWARD_FRAMES == 4 and opts.init.min_backward_seconds == 1.0
    assert tracks_backward(opts, 5, 10.0) and tracks_backward(opts, 4, 30.0)
    assert not tracks_backward(opts, 3, 30.0) and not tracks_backward(opts, 3, 10.0)
    assert not tracks_backward(opts, 0, 30.0)  # nothing before the first frame
    # a slower clip: a second is fewer frames than the minimum
    assert tracks_backward(opts, 2, 2.0) and not tracks_backward(opts, 1, 2.0)
    assert not tracks_backward(TrackOptions(init=InitOptions(backward=False)), 50, 10.0)
