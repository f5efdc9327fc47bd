"""The tracker and the chosen person (issue 13): it starts on the walker of a two-person clip and stays
on them, tracks back from an initialisation in the middle, reports frames off the person unknown, and
judges whether its output is a gait at all."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vid2gait import synthetic
from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.people import render_people_scene
from vid2gait.track import LossOptions, track_video
from vid2gait.track.post._person import blank_off_person
from vid2gait.track.run._buffers import TrackBuffers
from vid2gait.track.run._loss import OffPerson, off_person

_PELVIS = KEYPOINT_NAMES.index("pelvis")


def _track(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return track_video(*args, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["treading", "far_walker"])
def test_automatic_init_stays_on_the_walker_of_two(kind):
    scene = render_people_scene(kind, rng=0)
    res = _track(scene.frames, fps=scene.fps)
    assert res.info["person"]["chosen"] is not None and res.info["person"]["people"] >= 2
    box = scene.boxes[scene.walker]
    pel = res.keypoints[:, _PELVIS]
    seen = np.isfinite(box).all(axis=1)
    reported = np.isfinite(pel).all(axis=1) & (np.asarray(res.angles.confidence) > 0)
    grow = 0.2 * (box[:, 3] - box[:, 1])
    on = (reported & (pel[:, 0] >= box[:, 0] - grow) & (pel[:, 0] <= box[:, 2] + grow)
          & (pel[:, 1] >= box[:, 1] - grow) & (pel[:, 1] <= box[:, 3] + grow))
    # measured (seed 0): treading on the walker in 0.90 of the frames (the 9 before the initialisation
    # frame are too few to track back), far walker 1.00; never reported off the walker
    assert on[seen].mean() >= 0.85
    assert (reported & ~on)[seen].mean() <= 0.02


@pytest.mark.parametrize(("gait", "seed"), [("walk", 2), ("run", 3)])
def test_frames_before_a_middle_initialisation_are_tracked_back(gait, seed):
    video = synthetic.render_gait(gait, 90, rng=seed)
    res = _track(video.frames, fps=video.fps, init=video.keypoints_at(45))
    assert res.info["backward_frames"] == 45
    near = [j for j in range(8) if j not in ((0, 1) if video.truth.facing == "right" else (4, 5))]
    err = np.degrees(res.angles.values[:45, near] - video.truth.values[:45, near])
    assert np.isfinite(err).all()
    # measured: legs and near arm 0.02-0.47 deg RMSE before the initialisation frame (0.03-0.34 after)
    assert np.sqrt(np.mean(err ** 2, axis=0)).max() < 1.5
    assert res.info["verdict"]["status"] == "ok"


def test_no_backward_run_when_asked():
    from vid2gait.track import InitOptions, TrackOptions

    video = synthetic.render_gait("walk", 60, rng=2, size=(160, 120))
    res = _track(video.frames, fps=video.fps, init=video.keypoints_at(40),
                 options=TrackOptions(init=InitOptions(backward=False)))
    assert "backward_frames" not in res.info and res.lost[:40].all()


class _Person:
    """A person track stand-in: a box 100 px tall at x 100-140 from frame 0 to 9."""

    def box_at(self, frame):
        return np.array([100.0, 50.0, 140.0, 150.0]) if 0 <= frame < 10 else None


def test_off_person_pelvis():
    box = np.array([100.0, 50.0, 140.0, 150.0])
    assert not off_person(np.array([120.0, 100.0]), box, 0.2)
    assert not off_person(np.array([155.0, 100.0]), box, 0.2)  # within 0.2 of the 100-px height
    assert off_person(np.array([165.0, 100.0]), box, 0.2)
    assert off_person(np.array([120.0, 100.0]), None, 0.2)  # the person is not seen there


def test_loss_rule_counts_frames_off_the_person():
    rule = OffPerson(LossOptions(threshold=0.35, frames=3), _Person().box_at)
    on, off = np.array([120.0, 100.0]), np.array([300.0, 100.0])
    assert [rule.lost_from(t, 0.9, on) for t in range(3)] == [None] * 3
    assert [rule.lost_from(t, 0.9, off) for t in (3, 4)] == [None, None]
    assert rule.lost_from(5, 0.9, off) == 3  # confident, but off the person for three frames


def test_frames_off_the_person_are_reported_unknown():
    buf = TrackBuffers.empty(12)
    buf.lost[:] = False
    buf.angles[:] = 0.1
    buf.confidence[:] = 0.9
    buf.keypoints[:, _PELVIS] = [120.0, 100.0]
    buf.keypoints[4, _PELVIS] = [400.0, 100.0]  # jumped to someone else
    assert blank_off_person(buf, _Person(), 0.2) == 3  # frame 4, and 10-11 where the person is unseen
    assert buf.lost[[4, 10, 11]].all() and not buf.lost[[0, 5, 9]].any()
    assert np.isnan(buf.angles[4]).all() and buf.confidence[4] == 0.0
