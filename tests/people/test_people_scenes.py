"""Person finding on rendered clips with two people: the walker is chosen, and its boxes sit on it.

Truth boxes are each figure's full extent from the renderer's label masks; the walker is 183 px tall
at 320x240 and crosses about one body height in 3 s; the second person is half as tall.
"""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.people import choose_person, find_people, render_people_scene

#: Box IoU with the truth that the walker's box reaches in most frames (measured: median 0.91-0.92,
#: 88-100 % of frames over 0.7, none under 0.5, over seeds 0-3 of each scene).
IOU_GOOD, SHARE_GOOD, IOU_ALL = 0.7, 0.85, 0.5


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise IoU of two (n, 4) arrays of (x0, y0, x1, y1) boxes; 0 where either is NaN."""
    ix = np.clip(np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0, None)
    iy = np.clip(np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0, None)
    inter = ix * iy
    union = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]) + (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) - inter
    with np.errstate(invalid="ignore"):
        return np.nan_to_num(inter / union)


def on_clip_axis(track, n_frames: int) -> np.ndarray:
    """A track's boxes on the clip's frame axis, NaN outside the track."""
    out = np.full((n_frames, 4), np.nan)
    out[track.frames] = track.boxes
    return out


@pytest.mark.parametrize(("kind", "seed"), [("treading", 0), ("swaying", 1), ("far_walker", 2),
                                            ("alone", 3)])
def test_walker_is_chosen_and_boxed(kind, seed):
    scene = render_people_scene(kind, rng=seed)
    people = find_people(scene.frames, fps=scene.fps)
    chosen = choose_person(people)
    iou = box_iou(on_clip_axis(chosen, len(scene.frames)), scene.boxes[0])
    good = np.mean(iou >= IOU_GOOD)
    assert good >= SHARE_GOOD, f"{kind}: IoU >= {IOU_GOOD} in {good:.2f} of the frames"
    assert iou.min() >= IOU_ALL, f"{kind}: worst IoU {iou.min():.2f}"
    assert chosen.facing == "right"
    # Stride frequency from the leg signal within 10 % of the rendered one (measured 0.86-0.93 Hz
    # against 0.9 nominal).
    assert chosen.stride_hz == pytest.approx(scene.stride_hz[0], rel=0.10)
    assert np.all(chosen.in_view[chosen.cues > 0][5:-5]) or chosen.in_view_share >= 0.9


def test_treading_person_is_found_and_not_travelling():
    scene = render_people_scene("treading", rng=0)
    people = find_people(scene.frames, fps=scene.fps)
    chosen = choose_person(people)
    others = [t for t in people.tracks if t.index != chosen.index]
    # The treader is found in most of the clip (its torso, static, fades into the median background,
    # its legs do not) with its leg rate (0.8 Hz rendered) and no travel.
    n = len(scene.frames)
    best = max(others, key=lambda t: np.mean(box_iou(on_clip_axis(t, n), scene.boxes[1]) > 0.3))
    overlap = box_iou(on_clip_axis(best, len(scene.frames)), scene.boxes[1])
    assert np.mean(overlap > 0.3) >= 0.5
    assert best.facing == "none" and best.travel_heights < 0.3
    assert best.stride_hz == pytest.approx(scene.stride_hz[1], rel=0.15)
    assert chosen.walker_score > best.walker_score


def test_specs_choose_by_size_index_and_point():
    scene = render_people_scene("treading", rng=0)
    people = find_people(scene.frames, fps=scene.fps)
    walker = choose_person(people, "walker")
    assert choose_person(people, "largest").index == walker.index  # the walker is twice as tall
    assert choose_person(people, walker.index) is walker
    assert choose_person(people, str(walker.index)) is walker
    frame = int(walker.in_view_frames[len(walker.in_view_frames) // 2])
    x0, y0, x1, y1 = walker.box_at(frame)
    assert choose_person(people, f"{(x0 + x1) / 2:.0f},{(y0 + y1) / 2:.0f}@{frame}") is walker
    truth_other = scene.boxes[1, frame]
    point = f"{(truth_other[0] + truth_other[2]) / 2:.0f},{truth_other[3] - 5:.0f}@{frame}"
    assert choose_person(people, point).index != walker.index  # the treader's feet


def test_json_and_overlay(tmp_path):
    import json

    import cv2

    from vid2gait.people import draw_people

    scene = render_people_scene("alone", n_frames=45, rng=0)
    people = find_people(scene.frames, fps=scene.fps)
    chosen = choose_person(people)
    data = json.loads(people.save_json(tmp_path / "people.json", chosen).read_text())
    assert data["chosen"] == chosen.index and len(data["people"]) == len(people)
    rows = data["people"][chosen.index]["frames"]
    assert len(rows) == chosen.n_frames and rows[0]["cue"] in ("blob", "detector", "both", "bridged")
    np.testing.assert_allclose(rows[10]["box"], chosen.boxes[10], atol=0.05)
    sheet = cv2.imread(str(draw_people(scene.frames, people, tmp_path / "o.png", chosen=chosen, n_panels=4)))
    assert sheet.shape == (2 * 360, 3 * 480, 3)  # 4 panels of 480x360 in rows of 3
    # The chosen box is drawn red (BGR 0, 0, 255) along its top edge in the first panel.
    x0, y0, x1, _ = (chosen.boxes[0] * 1.5).round().astype(int)
    edge = sheet[y0, x0 + 2:x1 - 2]
    assert np.mean((edge[:, 2] > 200) & (edge[:, 1] < 60)) > 0.8
