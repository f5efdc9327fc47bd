"""Reliability from likelihoods (issue 14) and loss from evidence (issue 13), on known quantities: the
per-segment lighting (gain and bias) recovers a known change of light, the person posterior separates a
model on the person from one slipped onto the background, and a walker crossing sun and shade in a
footage-like render is not lost for the change of light."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vid2gait.track.frame._evidence import lighting, person_posterior, segment_evidence

_PELVIS = 2  # KEYPOINT_NAMES index
_CMU_WALK = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"


def test_lighting_recovers_a_known_gain_and_bias_within_half_a_grey_level():
    rng = np.random.default_rng(0)
    template = rng.uniform(40, 200, 900).astype(np.float32)
    seg = np.repeat([0, 1, 2], 300)
    gain, bias = np.array([0.55, 1.0, 1.2]), np.array([0.0, 30.0, -10.0])  # shade; +30 grey; brighter
    image = template * gain[seg] + bias[seg] + rng.normal(0, 2.0, 900)  # sensor noise 2 grey levels
    g, b = lighting(image, template, seg, 4, 2.2, 60.0, 100.0)
    fitted = g[seg] * template + b[seg]
    assert float(np.sqrt(np.mean((fitted - (template * gain[seg] + bias[seg])) ** 2))) < 0.5
    assert g[3] == 1.0 and b[3] == 0.0  # a segment without points keeps its template
    # uniform cloth (no contrast to fit a gain on): the ridge keeps the gain 1 and takes a bias
    flat = np.full(200, 120.0, dtype=np.float32)
    g1, b1 = lighting(flat + 30.0, flat, np.zeros(200, dtype=int), 1, 2.2, 60.0, 100.0)
    assert abs(g1[0] - 1.0) < 1e-9 and abs(b1[0] - 30.0) < 1e-6
    # the bias is bounded: a segment cannot turn into any background
    assert lighting(flat + 200.0, flat, np.zeros(200, dtype=int), 1, 1.0, 60.0, 100.0)[1][0] == 60.0


def test_person_posterior_separates_on_person_slipped_and_uninformative_pixels():
    rng = np.random.default_rng(1)
    sigma, n = 4.0, 2000
    small = rng.normal(0, sigma, n)  # within the noise
    large = rng.choice([-1, 1], n) * rng.uniform(6 * sigma, 120, n)  # clothing against grass
    on_person = person_posterior(small, large, sigma, 3.0)
    slipped = person_posterior(large, small, sigma, 3.0)  # a template slipped onto the background
    stale = person_posterior(large, large[::-1], sigma, 3.0)  # neither explains: no evidence
    assert float(np.mean(on_person)) > 0.9
    assert float(np.mean(slipped)) < 0.1
    assert float(np.max(np.abs(stale - 0.5))) < 1e-9
    mean, count = segment_evidence(np.concatenate([on_person, slipped]), np.repeat([0, 2], n), 3)
    assert mean[0] > 0.9 and mean[2] < 0.1 and mean[1] == 0.5 and count.tolist() == [n, 0, n]


def _pelvis_on_person(res, video) -> np.ndarray:
    """Per frame, whether the tracked pelvis is within 0.2 of the person's height of the true one."""
    kp = video.keypoints
    height = np.ptp(kp[:, :, 1], axis=1)
    return np.linalg.norm(res.keypoints[:, _PELVIS] - kp[:, _PELVIS], axis=1) <= 0.2 * height


def _sun_and_shade_walk(**fit_fields):
    """The tracked result of CMU 16_15 walking across the frame through sun and shade (shade 0.45-0.7
    of the sun), facing left, from its true keypoints, under the likelihood rule and ``fit_fields``, and
    per frame whether its pelvis is on the person. The true keypoints are given as they are, without the
    calibration passes that keypoints fitted as noisy get (init/_keypoint_fit.py: render-person's mocap
    joints are 2.3 px off the skeleton here): with them, this clip loses 12 frames under
    likelihood_reliability (0 without) while the grey-level rule loses 1 frame with them and 12 without;
    the interaction is open (docs/tracker.md)."""
    from vid2gait.synthetic.person import render_person
    from vid2gait.track import TrackOptions, track_video

    video = render_person(_CMU_WALK, size=(320, 240), facing="left", n_frames=90, gait="walk", rng=1)
    opts = TrackOptions()
    opts = replace(opts, fit=replace(opts.fit, likelihood_reliability=True, **fit_fields),
                   init=replace(opts.init, calibrate_keypoints=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps, options=opts)
    return res, _pelvis_on_person(res, video)


@pytest.mark.slow
def test_a_walker_crossing_sun_and_shade_is_not_lost_for_the_light():
    from vid2gait.conventions import KEYPOINT_NAMES

    assert KEYPOINT_NAMES[_PELVIS] == "pelvis"
    res, on = _sun_and_shade_walk()  # the walker is found by the people finder
    # measured: 0 frames lost, the pelvis on the person in 100 % of the frames; the grey-level rule
    # (likelihood_reliability False): 12 frames lost, on the person in 78.9 %, 7.8 % confidently wrong
    assert int(res.lost.sum()) == 0, int(res.lost.sum())
    assert float(np.mean(on)) >= 0.95, float(np.mean(on))
    assert float(np.mean(~res.lost & ~on)) <= 0.02  # confidently wrong (issue 13's goal)


@pytest.mark.slow
def test_the_walk_through_sun_and_shade_keeps_the_person_with_the_box_as_a_root_measurement():
    """The same walk with the chosen person's box measuring the root (FitOptions.root_box_sigma, off by
    default): the box without the cast shadow (track/run/_shadow.py) follows the person through sun and
    shade, so the measurement does not move with the light."""
    res, on = _sun_and_shade_walk(root_box_sigma=0.04)
    # measured: 0 frames lost, on the person in 100 % of the frames; with the finder's box as it is
    # (root_box_shadow False, the shadow in it): 4 frames lost, on the person in 86.7 %, 8.9 % wrong
    assert int(res.lost.sum()) == 0, int(res.lost.sum())
    assert float(np.mean(on)) >= 0.95, float(np.mean(on))
    assert float(np.mean(~res.lost & ~on)) <= 0.02
