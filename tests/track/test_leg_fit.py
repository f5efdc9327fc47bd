"""The leg fit (post/_legfit.py) on a footage-like render of real motion capture with known angles: the
legs recovered from the foreground on the true root, the facing read from the legs' bend, and no leg
reported where the image shows none."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.body import Skeleton
from vid2gait.track.foreground import Silhouettes
from vid2gait.track.post._gaitprior import load_gait_prior
from vid2gait.track.post._legfit import LegFitParams, fit_legs
from vid2gait.track.post._leghyp import leg_frames, leg_points
from vid2gait.track.post._shadow import frame_shadows

_TAKE = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"
_PARAMS = LegFitParams(image_weight=50.0, prior_weight=1.0, noise_deg=5.0, min_margin=0.2)
_N = 30


@pytest.fixture(scope="module")
def walk():
    from vid2gait.synthetic.person import render_person

    return render_person(_TAKE, size=(320, 240), facing="left", n_frames=_N, gait="walk", rng=1, codec=None)


def _fit(video, facing: str, blank: bool = False):
    frames = np.asarray(video.frames)
    h, w = frames.shape[1:3]
    sil = Silhouettes(frames, (w, h))

    def foreground(t: int) -> np.ndarray:
        whole = sil.foreground(t) & (not blank)
        return whole & ~frame_shadows(frames[t], sil.background, whole, sil.gain)

    angles = np.asarray(video.truth.values, dtype=float)
    root = np.asarray(video.truth.root, dtype=float)
    return fit_legs(Skeleton().thickened(1.3), angles, root, np.ones(len(angles), bool), facing=facing,
                    yaw=0.0, factor=1.0, fps=video.fps, foreground=foreground, box=lambda t: None,
                    prior=load_gait_prior(), params=_PARAMS)


def _errors(fit, truth: np.ndarray) -> np.ndarray:
    """Per frame and leg, the larger of hip and knee error (degrees), under the labelling that fits."""
    tr = truth[:, [2, 3, 6, 7]]
    e_id, e_sw = np.abs(fit.legs - tr), np.abs(fit.legs - tr[:, [2, 3, 0, 1]])
    best = np.where((e_id.sum(1) <= e_sw.sum(1))[:, None], e_id, e_sw)
    return np.degrees(best).reshape(-1, 2, 2).max(axis=-1)


def test_leg_geometry_matches_the_skeleton() -> None:
    """The sagittal-plane map of leg_frames puts the hip, knee and ankle where the skeleton does
    (any facing, yaw, lean): exact to 1e-6 px."""
    skel = Skeleton().thickened(1.3)
    rng = np.random.default_rng(0)
    a = rng.normal(0.0, 0.4, (3, 8))
    r = np.array([[100.0, 100.0, 0.1, 40.0], [200.0, 120.0, -0.1, 30.0], [50.0, 60.0, 0.0, 20.0]])
    for facing in ("left", "right"):
        for yaw in (0.0, 0.4):
            frames = leg_frames(skel, a, r, facing=facing, yaw=yaw, factor=0.5, frames=np.arange(3))
            kp = skel.pose_keypoints(a, r, facing=facing, yaw=yaw) * 0.5
            for t in range(3):
                lf = frames[t]
                assert lf is not None
                for side, (jh, jk), pts in ((0, (2, 3), [6, 7, 8]), (1, (6, 7), [12, 13, 14])):
                    unit = leg_points(skel, a[t:t + 1, jh], a[t:t + 1, jk])[0, :3]
                    np.testing.assert_allclose(lf.hips[side] + unit @ lf.maps[side].T, kp[t, pts], atol=1e-6)


@pytest.mark.slow
def test_legs_from_the_foreground_on_a_render(walk) -> None:
    """On the true root and trunk, the legs reported (margin at least the default's) are within 15 deg
    RMS of the mocap (per leg the worse of hip and knee; measured 12.8 on 30 frames), in at least half of
    the leg-frames (0.62), at most 15 % more than 20 deg off (0.08), better than all the legs fitted
    (15.4: the margin picks the legs the image decides), and the facing as given is kept."""
    fit = _fit(walk, "left")
    err = _errors(fit, np.asarray(walk.truth.values))
    shown = fit.margin >= _PARAMS.min_margin
    rms = float(np.sqrt(np.mean(err[shown] ** 2)))
    assert not fit.mirrored
    assert shown.mean() >= 0.5
    assert rms <= 15.0
    assert rms < float(np.sqrt(np.nanmean(err ** 2)))
    assert np.mean(err[shown] > 20) <= 0.15


@pytest.mark.slow
def test_a_mirrored_facing_is_undone_by_the_legs_bend(walk) -> None:
    """Given the other facing (the knees would bend forward), the fit takes the mirror."""
    fit = _fit(walk, "right")
    assert fit.mirrored and fit.mirror_gain > 0


def test_no_legs_where_the_image_shows_none(walk) -> None:
    """An empty foreground: no frame fitted, no leg reported."""
    fit = _fit(walk, "left", blank=True)
    assert not fit.fitted.any()
    assert np.isnan(fit.legs).all()


@pytest.mark.slow
def test_the_stage_replaces_wrong_legs_and_blanks_the_undecided(walk) -> None:
    """The post stage on a track whose legs are wrong (both thighs forward, knees bent: 20-60 deg off)
    and whose root and trunk are true: the legs it reports are within 15 deg RMS of the mocap (worse of
    hip and knee), their knees and ankles within 6 px (median) of the render's, the rest unknown (NaN
    angles, knee and ankle), and the post stages list it last only when asked for."""
    from vid2gait.track._options import PostOptions
    from vid2gait.track.post import Tracked, post_stages
    from vid2gait.track.post._legstage import FitLegs
    from vid2gait.track.run._buffers import TrackBuffers

    frames = np.asarray(walk.frames)
    n, h, w = frames.shape[:3]
    skel = Skeleton().thickened(1.3)
    truth = np.asarray(walk.truth.values, dtype=float)
    wrong = truth.copy()
    wrong[:, [2, 6]], wrong[:, [3, 7]] = 0.6, 1.2
    root = np.asarray(walk.truth.root, dtype=float)
    b = TrackBuffers.empty(n)
    b.angles, b.root, b.keypoints = wrong, root, skel.pose_keypoints(wrong, root, facing="left", yaw=0.0)
    b.lost[:] = False
    sil = Silhouettes(frames, (w, h))
    tracked = Tracked(b, frames, skel, 1.3, 0.0, "left", 1.0, lambda: sil, fps=walk.fps)
    assert not any(isinstance(s, FitLegs) for s in post_stages(PostOptions()))
    stage = post_stages(PostOptions(leg_fit=True))[-1]
    assert isinstance(stage, FitLegs)
    stage(tracked)
    assert tracked.report["leg_fit"]["applies"]
    est = tracked.buffers.angles
    for jh, (kn, an) in ((2, (7, 8)), (6, (13, 14))):
        shown = np.isfinite(est[:, jh])
        assert shown.mean() >= 0.4
        assert np.isnan(tracked.buffers.keypoints[~shown][:, [kn, an]]).all()
    err = np.degrees(np.abs(est[:, [2, 3, 6, 7]] - truth[:, [2, 3, 6, 7]]))
    swapped = np.degrees(np.abs(est[:, [2, 3, 6, 7]] - truth[:, [6, 7, 2, 3]]))
    err = np.where(np.nansum(err, 1, keepdims=True) <= np.nansum(swapped, 1, keepdims=True), err, swapped)
    per_leg = err.reshape(n, 2, 2).max(axis=-1)
    assert float(np.sqrt(np.nanmean(per_leg ** 2))) <= 15.0
    kp, true_kp = tracked.buffers.keypoints, np.asarray(walk.keypoints)
    d = np.linalg.norm(kp[:, [7, 8, 13, 14]] - true_kp[:, [7, 8, 13, 14]], axis=-1)
    d_sw = np.linalg.norm(kp[:, [7, 8, 13, 14]] - true_kp[:, [13, 14, 7, 8]], axis=-1)
    assert float(np.nanmedian(np.minimum(d, d_sw))) <= 6.0
