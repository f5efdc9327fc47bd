"""The person's trunk column in their box (track/run/_trunk.py), where the root box measures the
pelvis's x: on known masks, and through a footage-like walk against the renderer's true pelvis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.people import choose_person, find_people
from vid2gait.track.foreground import Silhouettes
from vid2gait.track.run._shadow import ShadowFreeBoxes
from vid2gait.track.run._trunk import MIN_TRUNK_SHARE, TrunkColumns, trunk_column

_CMU_WALK = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"


def test_the_trunk_column_is_the_median_of_the_band_and_ignores_a_swinging_arm():
    band = np.zeros((20, 40), bool)
    band[:, 10:18] = True  # the trunk, columns 10-17: median 13.5
    band[12:16, 18:34] = True  # an arm swung forward: a minority of the band's pixels
    assert trunk_column(band) == pytest.approx(14.0, abs=1.0)
    empty = np.zeros((20, 40), bool)
    empty[0, 0] = True  # less than MIN_TRUNK_SHARE of the band: no measurement
    assert 1 / empty.size < MIN_TRUNK_SHARE and trunk_column(empty) is None


@pytest.mark.slow
def test_the_trunk_column_follows_the_pelvis_where_the_box_centre_swings():
    """CMU 16_15 walking across the frame (render-person, seed 0, sun and shade): the pelvis's x offset
    from the box's centre swings with the stride; from the trunk column it stays put."""
    from vid2gait.synthetic.person import render_person

    video = render_person(_CMU_WALK, size=(320, 240), facing="right", n_frames=90, gait="walk", rng=0)
    pelvis0 = video.keypoints_at(0).points[2]
    walker = choose_person(find_people(video.frames, fps=video.fps), f"{pelvis0[0]:.1f},{pelvis0[1]:.1f}@0")
    sil = Silhouettes(video.frames, (320, 240))
    boxes, columns = ShadowFreeBoxes(lambda: sil, 1.0), TrunkColumns(lambda: sil, 1.0)
    from_centre, from_trunk = [], []
    for i, f in enumerate(walker.frames):
        box = boxes(int(f), walker.boxes[i])
        h, x = box[3] - box[1], video.keypoints_at(int(f)).points[2][0]
        column = columns(int(f), box)
        assert column is not None
        from_centre.append((x - 0.5 * (box[0] + box[2])) / h)
        from_trunk.append((x - column) / h)
    # measured: sd 0.088 box heights from the centre (range 0.32), 0.004 from the trunk (range 0.018)
    assert len(from_trunk) >= 80
    assert float(np.std(from_centre)) >= 0.05, np.std(from_centre)
    assert float(np.std(from_trunk)) <= 0.012, np.std(from_trunk)
