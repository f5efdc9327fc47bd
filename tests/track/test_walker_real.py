"""The tracker on the real walker (issue 13): the vtest.avi crop (fixtures/people/vtest_walker.mp4, frames
480-565) against the walker's hand marks (fixtures/people/vtest_walker_marks.json, ~1.5 px repeat spread,
~4 px pelvis convention), automatic initialisation; and the demo's real clip (``vid2gait demo --real``)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from vid2gait.cli._demo import REAL_CLIP, REAL_NAME, add_real_clip
from vid2gait.conventions import KEYPOINT_NAMES
from vid2gait.track import track_video

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "people"
CROP_FRAME, CROP_X, CROP_Y = 480, 60, 150  # the crop's origin in vtest.avi (fixtures/people/README.md)
ON_PERSON = 0.2  # issue 13: the pelvis within 0.2 of the person's height


@pytest.mark.slow
def test_automatic_init_stays_on_the_real_walker_and_says_the_gait_is_not_trusted():
    marks = json.loads((FIXTURES / "vtest_walker_marks.json").read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(FIXTURES / "vtest_walker.mp4")
    pelvis = res.keypoints[:, KEYPOINT_NAMES.index("pelvis")]
    conf = np.asarray(res.angles.confidence)
    on, wrong = [], []
    for f, mark in marks["frames"].items():
        u = int(f) - CROP_FRAME
        if mark["pelvis"] is None or not 0 <= u < len(pelvis):
            continue
        err = np.hypot(*(pelvis[u] - (np.asarray(mark["pelvis"]) - [CROP_X, CROP_Y])))
        reported = bool(np.isfinite(err) and conf[u] > 0)
        near = reported and err <= ON_PERSON * (mark["box"][3] - mark["box"][1])
        on.append(near)
        wrong.append(reported and not near)
    assert len(on) >= 12
    # measured: on her in 13 of 14 marked frames (the first, frame 482, is before the initialisation at the
    # crop's frame 5), never reported off her
    assert np.mean(on) >= 0.85
    assert np.mean(wrong) <= 0.02
    assert res.info["person"]["is_walker"] and res.info["person"]["facing"] == "left"
    # the legs at 73 px and 10 fps are not a trustworthy gait: the verdict says so (measured on the walker
    # branch: suspect, stride 0.25 Hz where she walks at 1.05; pelvis within 0.01-0.06 heights of the marks)
    assert res.info["verdict"]["status"] != "ok"


def test_the_demo_adds_the_real_clip_beside_the_rendered_ones(tmp_path):
    target = add_real_clip(str(tmp_path / "demo"))
    assert target == tmp_path / "demo" / "videos" / f"{REAL_NAME}.mp4"
    assert target.read_bytes() == REAL_CLIP.read_bytes()
    assert REAL_CLIP.stat().st_size < 2 * 2 ** 20
    assert add_real_clip(str(tmp_path / "demo")) == target  # kept on a rerun
    with pytest.raises(FileNotFoundError, match="source checkout"):
        add_real_clip(str(tmp_path / "other"), clip=tmp_path / "absent.mp4")
