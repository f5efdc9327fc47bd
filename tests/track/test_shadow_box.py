"""The person's box without their cast shadow (track/run/_shadow.py), where the tracker measures the root
by it: the shadow test on known pixels, the feet's row on known masks, the box's height through sun and
shade on a footage-like render (truth: the renderer's labels), and the box's bottom on real footage
(vtest.avi's walker, marked by hand: fixtures/people/vtest_walker_marks.json)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vid2gait.people import choose_person, find_people
from vid2gait.track.foreground import Silhouettes
from vid2gait.track.run._shadow import MAX_TRIM, ShadowFreeBoxes, feet_row, shadow_pixels

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
_CMU_WALK = FIXTURES / "mocap" / "cmu" / "subject16" / "16_15.amc"


def test_a_shadow_is_the_ground_darkened_with_its_chroma_kept():
    rng = np.random.default_rng(0)
    ground = rng.uniform(40, 200, (30, 40, 3)).astype(np.float32)  # textured, coloured ground
    noise = 2.5
    image = ground + rng.normal(0, noise, ground.shape).astype(np.float32)
    image[:10] = ground[:10] * 0.55 + rng.normal(0, noise, (10, 40, 3))  # shadow in full sun
    image[10:20] = np.array([20.0, 30.0, 110.0])  # blue jeans: darker, another chroma
    image[20:25] = ground[20:25] * 0.15  # too dark to be told from the noise: not a shadow
    found = shadow_pixels(image, ground, noise)
    assert found[:10].mean() >= 0.95, found[:10].mean()
    assert found[10:25].mean() <= 0.02, found[10:25].mean()
    assert found[25:].mean() <= 0.02  # the ground itself (gain 1): not darkened


def test_the_feet_row_ends_the_legs_joined_to_the_box_above():
    rows, cols, height = 30, 40, 100.0
    fg = np.zeros((rows, cols), bool)
    shadow = np.zeros_like(fg)
    fg[:12, 10:14] = fg[:12, 24:28] = True  # two legs from the band's top down to row 11
    fg[12:26, 0:36] = shadow[12:26, 0:36] = True  # the shadow under them, spreading sideways
    fg[18:21, 5:10] = True  # a speck of the ground's texture inside the shadow, not joined to the legs
    shadow[18:21, 5:10] = False
    assert feet_row(fg, shadow, height) == 11
    # the legs over nothing (the finder's closing reaches below them): the box ends at the feet too
    legs = np.zeros_like(fg)
    legs[:12, 10:14] = legs[:12, 24:28] = True
    assert feet_row(legs, np.zeros_like(shadow), height) == 11
    # a forward foot joined to the legs: the feet's row is its sole
    foot = legs.copy()
    foot[12:20, 27:34] = True
    assert feet_row(foot, np.zeros_like(shadow), height) == 19
    # more foreground than shadow under the legs, not joined to them (something the person carries, a
    # second person's head): not a shadow, the box stands
    foot[20:, 27:34] = False
    foot[24:30, 2:9] = True
    assert feet_row(foot, np.zeros_like(shadow), height) is None
    # legs down to the band's bottom: the box stands
    legs[:, 10:14] = True
    assert feet_row(legs, np.zeros_like(shadow), height) is None


def _label_extent(labels: np.ndarray) -> tuple[int, int]:
    rows = np.flatnonzero((labels >= 0).any(axis=1))
    return int(rows[0]), int(rows[-1])


@pytest.mark.slow
def test_the_box_height_follows_the_walker_through_sun_and_shade():
    """The sun-and-shade walk of tests/track/test_reliability.py: the people finder's box takes in the
    cast shadow (up to 20 px beyond the 119-123-px person); the box the root is measured by ends at the
    feet in every frame."""
    from vid2gait.synthetic.person import render_person

    video = render_person(_CMU_WALK, size=(320, 240), facing="left", n_frames=90, gait="walk", rng=1,
                          with_labels=True)
    assert video.labels is not None
    pelvis = video.keypoints_at(0).points[2]
    walker = choose_person(find_people(video.frames, fps=video.fps), f"{pelvis[0]:.1f},{pelvis[1]:.1f}@0")
    sil = Silhouettes(video.frames, (320, 240))
    boxes = ShadowFreeBoxes(lambda: sil, 1.0)
    before, after, bottom = [], [], []
    for i, f in enumerate(walker.frames):
        top, foot = _label_extent(video.labels[f])
        truth = foot - top + 1
        box = walker.boxes[i]
        refined = boxes(int(f), box)
        assert refined[3] <= box[3] and np.array_equal(refined[:3], box[:3])  # only the bottom moves up
        before.append(box[3] - box[1] - truth)
        after.append(refined[3] - refined[1] - truth)
        bottom.append(refined[3] - foot)
    before_err, after_err = np.abs(before), np.abs(after)
    assert len(after) == 90
    # measured: the finder's box up to 20.5 px taller than the person (the shadow, in the sun), 6.7 px
    # mean error; the refined box within 5.0 px in every frame, 2.0 mean (the box's top: 0-4 px below
    # the hair's); its bottom within 2.1 px of the feet's lowest row
    assert before_err.max() >= 15.0 and before_err.mean() >= 5.0  # the clip's shadow is there
    assert after_err.max() <= 6.5, after_err.max()
    assert float(np.max(np.abs(bottom))) <= 4.0, np.max(np.abs(bottom))
    assert float(after_err.mean()) <= 3.0, after_err.mean()


def test_the_box_bottom_of_a_real_walker_is_at_her_feet():
    """vtest.avi's walker (the 85-frame crop, fixtures/people/vtest_walker.mp4) in sunlight: her box's
    bottom against her feet as marked by hand (marking error: 1.5 px repeat spread)."""
    from vid2gait.video import read_video

    marks = json.loads((FIXTURES / "people" / "vtest_walker_marks.json").read_text())
    crop_frame, crop_y = 480, 150  # the crop's origin (fixtures/people/README.md)
    clip = FIXTURES / "people" / "vtest_walker.mp4"
    frames = np.asarray(read_video(clip).frames)
    walker = choose_person(find_people(clip))
    sil = Silhouettes(frames, (frames.shape[2], frames.shape[1]))
    boxes = ShadowFreeBoxes(lambda: sil, 1.0)
    before, after = [], []
    for f, mark in marks["frames"].items():
        u = int(f) - crop_frame
        box = walker.box_at(u)
        if box is None or mark.get("box") is None or mark.get("occluded") or not 0 <= u < len(frames):
            continue
        feet = mark["box"][3] - crop_y
        refined = boxes(u, box)
        assert box[3] - refined[3] <= MAX_TRIM * (box[3] - box[1]) + 1e-9
        before.append(box[3] - feet)
        after.append(refined[3] - feet)
    b, a = np.abs(before), np.abs(after)
    # measured (13 frames): the finder's bottom 1.9-6.4 px below her feet (mean 3.6: her shadow); the
    # refined one within 3.0 px (mean 1.2)
    assert len(a) >= 10
    assert float(b.mean()) >= 2.5  # the shadow is there
    assert float(a.max()) <= 4.0, a.max()
    assert float(a.mean()) <= 2.0, a.mean()
