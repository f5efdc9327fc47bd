"""Issue 14's fit terms on known quantities: the per-segment lighting gain recovers a known shade, the
background layer drops pixels that the background explains and keeps the person's."""

from __future__ import annotations

import numpy as np

from vid2gait.track.foreground import background_levels, ownership
from vid2gait.track.frame._moments import segment_gains


def test_segment_gains_recover_a_known_shade_within_half_a_percent():
    rng = np.random.default_rng(0)
    template = rng.uniform(40, 220, 600).astype(np.float32)
    seg = np.repeat([0, 1, 2], 200)
    true = np.array([0.55, 1.0, 1.3])  # shade, unchanged, sun (render-person: shade 0.45-0.7 of the sun)
    image = (template * true[seg] + rng.normal(0, 2.0, 600)).astype(np.float32)  # sensor noise 2 grey
    gain = segment_gains(image, template, seg, 4, 2.2)
    assert np.max(np.abs(gain[:3] / true - 1)) < 0.005, gain
    assert gain[3] == 1.0  # a segment without points keeps its template
    assert np.all(segment_gains(image, template, seg, 4, 1.0) == 1.0)  # off
    assert abs(segment_gains(image * 3, template, seg, 4, 2.2)[1] - 2.2) < 1e-6  # clamped


def test_ownership_drops_background_pixels_and_keeps_the_person():
    rng = np.random.default_rng(1)
    sigma = 4.0
    on_background = rng.normal(0, sigma / 2, 2000)  # the background within its noise
    on_person = rng.choice([-1, 1], 2000) * rng.uniform(4 * sigma, 100, 2000)  # clothing vs background
    assert float(np.mean(ownership(on_background, sigma))) < 0.15
    assert float(np.min(ownership(on_person, sigma))) > 0.99


def test_background_levels_is_the_static_scene_under_a_moving_person():
    rng = np.random.default_rng(2)
    scene = rng.uniform(0, 255, (60, 80)).astype(np.float32)
    frames = []
    for t in range(25):  # a bright block 10 px wide crossing the frame
        f = scene.copy()
        f[20:40, 3 * t:3 * t + 10] = 255.0
        frames.append(f)
    levels = background_levels(frames, 2)
    assert levels is not None and levels[1].shape == (30, 40)
    clean = background_levels([scene] * 25, 2)
    assert clean is not None
    # the crossing block covers each pixel in at most 4 of 25 frames: the median is the scene's
    assert float(np.max(np.abs(levels[0] - clean[0]))) < 1e-3
    assert background_levels(frames[:2], 2) is None
