"""The box's root measurement from automatic initialisation (issue 13, branch ``rootauto``): the body's x
offset instead of the start pose's (``FitOptions.root_box_body_x``) and the pelvis off the measured one
counted towards a loss (``FitOptions.root_box_loss``, track/run/_rootloss.py). Both off by default: the
figures behind that are in docs/benchmarks_real.md ("The root box from automatic initialisation")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vid2gait.body import Pose
from vid2gait.track import FitOptions, LossOptions, TrackOptions
from vid2gait.track.run._loss import OffPerson
from vid2gait.track.run._person import loss_rule
from vid2gait.track.run._rootbox import BODY_OFFSET_X, BoxRoot
from vid2gait.track.run._rootloss import ROOT_LOSS_SD, OffRoot

_BOX = np.array([100.0, 50.0, 140.0, 150.0])  # input px: centre (120, 100), 100 px tall


def _pose(x: float, y: float) -> Pose:
    return Pose(position=np.array([x, y]), scale=10.0, rotation=np.eye(3), angles=np.zeros(8))


def _root(body_x: bool) -> BoxRoot:
    return BoxRoot(lambda u: (_BOX, 1.0) if 0 <= u < 20 else None, factor=1.0, sigma=0.04,
                   scale_sigma=0.05, body_x=body_x)


def test_the_body_x_offset_ignores_a_start_pose_off_in_x_and_keeps_its_y():
    """An automatic start 8 px (0.08 heights) right of the box's pelvis and 3 px low: with the start
    pose's offset the measurement keeps both errors; with the body's x the x is the box centre's."""
    learnt, body = _root(False), _root(True)
    for root in (learnt, body):
        root.start(0, _pose(128.0, 103.0))
    m_learnt, m_body = learnt.at(5), body.at(5)
    assert m_learnt is not None and m_body is not None
    assert m_learnt.position == pytest.approx([128.0, 103.0])
    assert m_body.position == pytest.approx([120.0 + BODY_OFFSET_X * 100.0, 103.0])


def test_the_last_measurement_is_read_back_for_its_frame_only():
    root = _root(False)
    root.start(0, _pose(120.0, 100.0))
    m = root.at(4)
    assert root.measured(4) is m and root.measured(5) is None
    assert root.at(30) is None and root.measured(30) is None  # no box there: no measurement


def test_a_pelvis_off_the_measured_one_counts_towards_a_loss():
    """The measurement's sd is 0.04 x 100 = 4 px per axis: a pelvis 3.72 sd off (14.9 px) is still on
    it; 16 px off, three frames running, is a loss from the first of them. The person's box grown by
    0.2 heights (OffPerson alone) holds all of these."""
    root = _root(False)
    root.start(0, _pose(120.0, 100.0))
    opts = LossOptions()
    rule, plain = OffRoot(opts, lambda u: _BOX, root, factor=1.0), OffPerson(opts, lambda u: _BOX)
    near = 0.99 * ROOT_LOSS_SD * 4.0
    far = 16.0
    assert far / 4.0 > ROOT_LOSS_SD
    lost = []
    for u, dx in enumerate([0.0, near, far, far, far], start=1):
        root.at(u)
        pelvis = np.array([[120.0 + dx / math.sqrt(2), 100.0 + dx / math.sqrt(2)], [120.0, 60.0]])
        lost.append(rule.lost_from(u, 0.9, pelvis))
        assert plain.lost_from(u, 0.9, pelvis) is None
    assert lost == [None, None, None, None, 3]


def test_the_loss_rule_watches_the_measurement_only_when_asked():
    class Person:
        def box_at(self, frame):
            return _BOX

    root = _root(False)
    off = TrackOptions()
    on = TrackOptions(fit=FitOptions(root_box_sigma=0.04, root_box_loss=True))
    assert type(loss_rule(off, Person(), root=root)) is OffPerson
    assert type(loss_rule(on, Person(), root=None)) is OffPerson
    assert isinstance(loss_rule(on, Person(), root=root), OffRoot)


def test_the_box_sides_move_in_to_the_person_past_a_shadow_cast_sideways():
    """A 100-px person 20 columns wide in a box 60 wide: the body above the band, the legs in it, and
    the shadow cast sideways on the ground beside the feet (columns 30-59). The sides move in to the
    person's columns; a hand's reach beside them (not shadow) keeps the box."""
    from vid2gait.track.run._shadow import joined_legs, side_columns

    height, rows, cols = 100.0, 100, 60
    fg = np.zeros((rows, cols), bool)
    cast = np.zeros_like(fg)
    fg[0:70, 10:30] = True  # head, trunk and arms
    fg[70:100, 12:16] = fg[70:100, 22:28] = True  # the legs
    fg[85:100, 30:60] = cast[85:100, 30:60] = True  # the shadow beside the feet
    band = slice(70, 100)
    legs = joined_legs(fg[band], cast[band])
    assert legs is not None
    person = np.vstack([fg[:70], legs])
    assert side_columns(fg, person, cast, height) == (10, 29)
    # an arm reaching out over the shadow's columns (6 px tall, over the 5-px share) is the person's:
    # the box keeps its width
    reach = fg.copy()
    reach[30:36, 30:60] = True
    assert side_columns(reach, np.vstack([reach[:70], legs]), cast, height) is None
    # foreground beside the person that is not shadow (a passer-by's), more of it than shadow: kept
    other = fg.copy()
    other[20:70, 35:60] = True
    assert side_columns(other, person, cast, height) is None
    # no shadow at all: the box stands
    assert side_columns(fg, person, np.zeros_like(cast), height) is None


def test_a_learnt_offset_is_held_to_a_body_s_range():
    """An automatic start 12 px (0.12 heights) high and 9 px right: the offset learnt there is held to
    BODY_OFFSET_RANGE (x 0.05, y -0.05), so the measurement is 0.07 and 0.04 heights nearer the box's
    pelvis; a start within the range keeps its own offset."""
    from vid2gait.track.run._rootbox import BODY_OFFSET_RANGE

    root = BoxRoot(lambda u: (_BOX, 1.0), factor=1.0, sigma=0.04, scale_sigma=0.05, body_bounds=True)
    root.start(0, _pose(129.0, 88.0))
    m = root.at(3)
    assert m is not None
    low, high = BODY_OFFSET_RANGE
    assert m.position == pytest.approx([120.0 + 100.0 * high[0], 100.0 + 100.0 * low[1]])
    inside = BoxRoot(lambda u: (_BOX, 1.0), factor=1.0, sigma=0.04, scale_sigma=0.05, body_bounds=True)
    inside.start(0, _pose(122.0, 103.0))
    m_in = inside.at(3)
    assert m_in is not None and m_in.position == pytest.approx([122.0, 103.0])
