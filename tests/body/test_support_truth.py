"""Support maps against the renderer's own per-pixel segment labels (an independent implementation)."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.body import Skeleton, render_support

synthetic = pytest.importorskip("vid2gait.synthetic")


@pytest.mark.parametrize("yaw", [0.0, 30.0])
@pytest.mark.parametrize("facing", ["right", "left"])
def test_support_map_matches_rendered_labels(yaw, facing):
    video = synthetic.render_gait("walk", 8, rng=1, yaw_deg=yaw, facing=facing, with_labels=True)
    for f in (0, 7):
        sk, pose = Skeleton.from_keypoints(video.keypoints_at(f), fit_lengths=False)
        lab = render_support(sk, pose, video.labels.shape[1:], with_points=False).labels
        fg = (lab >= 0) | (video.labels[f] >= 0)
        # same capsules, same depth test: at most 0.5 % of the figure's pixels may differ (ties on rims)
        assert np.mean(lab[fg] == video.labels[f][fg]) >= 0.995
