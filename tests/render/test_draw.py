"""draw_skeleton: bones where the keypoints are, sides coloured, NaN skipped, bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.render import SIDE_COLORS, draw_confidence_bar, draw_skeleton

IDX = {n: i for i, n in enumerate(KEYPOINT_NAMES)}


def _standing(cx: float = 80.0) -> np.ndarray:
    """A figure facing right, left limbs 12 px left of the right ones, so the sides do not overlap."""
    kp = np.zeros((15, 2))
    rows = {"head": (cx, 10), "neck": (cx, 22), "pelvis": (cx, 60)}
    for side, dx in (("left", -12.0), ("right", 12.0)):
        for part, y in (("shoulder", 24), ("elbow", 40), ("wrist", 55), ("hip", 62), ("knee", 85),
                        ("ankle", 108)):
            rows[f"{side}_{part}"] = (cx + dx, y)
    for n, p in rows.items():
        kp[IDX[n]] = p
    return kp


def _color_at(img: np.ndarray, xy: tuple[float, float]) -> np.ndarray:
    x, y = int(round(xy[0])), int(round(xy[1]))
    return img[y, x].astype(int)


def test_bones_drawn_on_their_keypoints_with_side_colours():
    frame = np.zeros((120, 160, 3), np.uint8)
    kp = _standing()
    out = draw_skeleton(frame, kp, near_side="right")
    assert out.shape == (120, 160, 3) and out.dtype == np.uint8
    assert not frame.any()  # the input is not modified
    # the middle of the right shank is the near colour, the left shank the far colour (within 30 grey
    # levels: anti-aliasing only touches the bone edges, the centre line is the pure colour)
    right_mid = (kp[IDX["right_knee"]] + kp[IDX["right_ankle"]]) / 2
    left_mid = (kp[IDX["left_knee"]] + kp[IDX["left_ankle"]]) / 2
    assert np.abs(_color_at(out, right_mid) - SIDE_COLORS["near"]).max() <= 30
    assert np.abs(_color_at(out, left_mid) - SIDE_COLORS["far"]).max() <= 30
    # nothing is drawn far from the figure
    assert not out[:, :40].any() and not out[:, 125:].any()
    swapped = draw_skeleton(frame, kp, near_side="left")
    assert np.abs(_color_at(swapped, left_mid) - SIDE_COLORS["near"]).max() <= 30


def test_nan_keypoints_are_skipped():
    frame = np.zeros((120, 160, 3), np.uint8)
    kp = _standing()
    kp[IDX["right_knee"]] = np.nan
    out = draw_skeleton(frame, kp, near_side="right")
    mid_thigh = (kp[IDX["right_hip"]] + np.array([92.0, 85.0])) / 2
    assert not _color_at(out, mid_thigh).any()  # both bones at the knee are gone
    assert _color_at(out, (kp[IDX["left_knee"]] + kp[IDX["left_ankle"]]) / 2).any()
    all_nan = draw_skeleton(frame, np.full((15, 2), np.nan))
    assert not all_nan.any()


def test_grey_input_and_low_confidence_fade():
    grey = np.full((120, 160), 100, np.uint8)
    kp = _standing()
    full = draw_skeleton(grey, kp, near_side="right")
    faded = draw_skeleton(grey, kp, near_side="right", confidence=0.0)
    p = (kp[IDX["right_knee"]] + kp[IDX["right_ankle"]]) / 2
    # at confidence 0 the figure is drawn at 30 % opacity over the grey
    expect = 0.3 * _color_at(full, p) + 0.7 * 100
    assert np.abs(_color_at(faded, p) - expect).max() <= 2


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match=r"keypoints must have shape \(15, 2\); got \(14, 2\)"):
        draw_skeleton(np.zeros((10, 10, 3), np.uint8), np.zeros((14, 2)))
    with pytest.raises(ValueError, match=r"frame must have shape .* got \(2, 10, 10, 3\)"):
        draw_skeleton(np.zeros((2, 10, 10, 3), np.uint8), np.zeros((15, 2)))
    with pytest.raises(ValueError, match="near_side must be 'left', 'right' or None; got 'front'"):
        draw_skeleton(np.zeros((10, 10, 3), np.uint8), np.zeros((15, 2)), near_side="front")


def test_confidence_bar_length_and_lost_label():
    img = np.zeros((120, 160, 3), np.uint8)
    draw_confidence_bar(img, 0.5)
    bar_row = img[10]
    lit = np.flatnonzero(bar_row.any(axis=1))
    bw = max(40, 160 // 6)
    # the bar starts 8 + bw px from the right edge and is filled over half its width (2 px of frame)
    assert abs((lit.max() - lit.min()) - bw / 2) <= 2
    lost = np.zeros((120, 160, 3), np.uint8)
    draw_confidence_bar(lost, 0.9, lost=True)
    red = (lost[..., 2] > 150) & (lost[..., 1] < 80)
    assert red.sum() > 100 and np.flatnonzero(red.any(axis=0)).min() > 80  # a red box on the right
