"""Bad input to person finding and choosing: clear errors naming what was expected and found."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.errors import (
    InputShapeError,
    NoPersonError,
    NoWalkerError,
    PersonNotInViewError,
    PersonSpecError,
    TrackingError,
)
from vid2gait.people import PeopleOptions, choose_person, find_people, parse_person_spec, render_people_scene
from vid2gait.people._evidence import periodicity


def test_empty_scene_has_no_person():
    rng = np.random.default_rng(0)
    frames = np.clip(120 + rng.normal(0, 2, (40, 120, 160, 3)), 0, 255).astype(np.uint8)
    people = find_people(frames, fps=30.0)
    assert len(people) == 0
    with pytest.raises(NoPersonError, match="no person found in the clip"):
        choose_person(people)
    assert issubclass(NoPersonError, TrackingError)


def test_person_who_stands_and_sways_is_no_walker():
    scene = render_people_scene("swaying_alone", rng=0)
    people = find_people(scene.frames, fps=scene.fps)
    assert len(people) >= 1  # the swaying arms and trunk are found as a person
    assert not any(t.is_walker for t in people.tracks)
    with pytest.raises(NoWalkerError, match=r"no walker found among \d+ person track"):
        choose_person(people)
    # Chosen by index, the person is returned: the error is about walking, not about finding.
    assert choose_person(people, 0).index == 0


def test_person_never_fully_in_view():
    scene = render_people_scene("alone", n_frames=60, rng=0)
    cut = np.ascontiguousarray(scene.frames[:, : int(0.7 * scene.frames.shape[1])])  # feet cut off
    people = find_people(cut, fps=scene.fps)
    assert len(people) >= 1
    assert all(not t.in_view.any() for t in people.tracks)
    with pytest.raises(PersonNotInViewError, match="never fully in view"):
        choose_person(people)
    with pytest.raises(PersonNotInViewError, match=r"person 0 \(frames \d+-\d+\) is never fully in view"):
        choose_person(people, 0)


@pytest.fixture(scope="module")
def walker_people():
    scene = render_people_scene("alone", n_frames=45, rng=1)
    return find_people(scene.frames, fps=scene.fps)


def test_spec_naming_no_person(walker_people):
    n = len(walker_people)
    with pytest.raises(PersonSpecError, match=rf"person index 7 names no person: the clip has {n}"):
        choose_person(walker_people, 7)
    with pytest.raises(PersonSpecError, match=r"no person's box contains the point \(2, 3\) at frame 5"):
        choose_person(walker_people, "2,3@5")
    with pytest.raises(PersonSpecError, match="person spec must be 'walker', 'largest'"):
        choose_person(walker_people, "tallest")
    with pytest.raises(ValueError):  # PersonSpecError is a ValueError too
        parse_person_spec("1,2")


def test_parse_person_spec():
    assert parse_person_spec("walker").kind == "walker"
    assert parse_person_spec(" Largest ").kind == "largest"
    assert parse_person_spec(3).index == 3 and parse_person_spec("12").index == 12
    spec = parse_person_spec("10.5,20@7")
    assert (spec.kind, spec.x, spec.y, spec.frame) == ("point", 10.5, 20.0, 7)


def test_frames_input_checks():
    with pytest.raises(ValueError, match="needs fps="):
        find_people(np.zeros((3, 20, 20, 3), np.uint8))
    with pytest.raises(InputShapeError, match=r"shape \(n_frames, height, width\[, 3\]\)"):
        find_people(np.zeros((0, 20, 20, 3), np.uint8), fps=10)
    frames = [np.zeros((20, 20, 3), np.uint8), np.zeros((22, 20, 3), np.uint8)]
    with pytest.raises(InputShapeError, match="frame 1 is 20x22; expected 20x20"):
        find_people(frames, fps=10)
    with pytest.raises(ValueError, match="PeopleOptions.work_width must be >= 32"):
        PeopleOptions(work_width=8)


@pytest.mark.parametrize(("fps", "stride_hz"), [(10.0, 0.9), (30.0, 0.9), (30.0, 1.8), (25.0, 0.6)])
def test_periodicity_of_a_known_leg_signal(fps, stride_hz):
    """A leg spread that opens twice a stride, with noise and a slow trend: the stride rate within
    4 % and a high periodicity; the same noise alone stays under the walker threshold."""
    rng = np.random.default_rng(int(fps * 10 + stride_hz * 100))
    t = np.arange(int(8 * fps)) / fps
    legs = 0.1 + 0.05 * np.abs(np.sin(2 * np.pi * stride_hz * t)) + 0.002 * t + rng.normal(0, 0.005, t.size)
    legs[5:8] = np.nan  # unmeasured frames are interpolated
    opt = PeopleOptions()
    r, hz = periodicity(legs, fps, opt)
    assert hz == pytest.approx(stride_hz, rel=0.04)
    assert r > 0.7
    r_noise, _ = periodicity(0.1 + rng.normal(0, 0.005, t.size), fps, opt)
    assert r_noise < opt.min_periodicity
