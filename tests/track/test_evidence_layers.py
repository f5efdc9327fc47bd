"""The likelihood judgement's parts measured on known quantities (issue 14): the model's own hidden parts
as an explanation of a pixel (a forearm slid onto the trunk), the light-change test that lets the fit
take the lighting, and the relative misfit rule (painted limbs against loose clothing)."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.track.frame._evidence import behind_residual, light_changed, person_posterior, segment_evidence


def _grid(x0: float, y0: float, n: int) -> np.ndarray:
    """An n x n grid of points one pixel apart from (x0, y0)."""
    xs, ys = np.meshgrid(np.arange(n, dtype=float) + x0, np.arange(n, dtype=float) + y0)
    return np.column_stack([xs.ravel(), ys.ravel()])


def test_the_part_behind_explains_a_forearm_slid_onto_the_trunk():
    rng = np.random.default_rng(2)
    sigma, k = 4.0, 3.0
    # the trunk (segment 0) is hidden behind the model's forearm (segment 1) on a 10 x 10 px patch: the
    # trunk's keyframe there is 60-90 grey, the forearm's 150-200 grey, the background 20 grey
    uv = _grid(30.0, 40.0, 10)
    trunk = rng.uniform(60, 90, len(uv))
    forearm = rng.uniform(150, 200, len(uv))
    seg = np.ones(len(uv), dtype=int)
    background = np.full(len(uv), 20.0)
    # the image shows the trunk there (the forearm is elsewhere), with noise 2 grey levels
    image = trunk + rng.normal(0, 2.0, len(uv))
    e_h = behind_residual(image, forearm, uv + rng.uniform(-0.4, 0.4, uv.shape), seg, uv,
                          np.zeros(len(uv), dtype=int), trunk, (100, 100), 1, k * sigma)
    assert np.all(np.isfinite(e_h)) and float(np.median(e_h)) < 2 * sigma  # the trunk explains it
    e_p, e_b = image - forearm, image - background
    alone = segment_evidence(person_posterior(e_p, e_b, sigma, k), seg, 2)[0][1]
    judged = segment_evidence(person_posterior(e_p, np.minimum(np.abs(e_b), e_h), sigma, k), seg, 2)[0][1]
    # against the background alone neither explains the pixels (0.5: no evidence); with the part behind
    # the forearm is judged off (below evidence_bad 0.4)
    assert abs(alone - 0.5) < 1e-6
    assert judged < 0.1, judged
    # the forearm where the model has it: its own keyframe explains the pixels, the part behind does not
    shown = forearm + rng.normal(0, 2.0, len(uv))
    e_h2 = behind_residual(shown, forearm, uv, seg, uv, np.zeros(len(uv), dtype=int), trunk, (100, 100), 1,
                           k * sigma)
    q_on = person_posterior(shown - forearm, np.minimum(np.abs(shown - background), e_h2), sigma, k)
    assert float(np.mean(q_on)) > 0.95
    # two legs in the same trousers (the part behind within the band of the front's keyframe): no
    # evidence either way, whatever the pixel shows
    cloth = np.full(len(uv), 75.0)
    same = behind_residual(image, cloth + 5.0, uv, seg, uv, np.zeros(len(uv), dtype=int), cloth, (100, 100),
                           1, k * sigma)
    assert np.all(np.isinf(same))
    # a hidden point of the segment itself (its own far side) or further than the radius is no evidence
    itself = behind_residual(image, forearm, uv, seg, uv, seg, trunk, (100, 100), 1, k * sigma)
    assert np.all(np.isinf(itself))
    far = behind_residual(image, forearm, uv, seg, uv + 3.0, np.zeros(len(uv), dtype=int), trunk, (100, 100),
                          1, k * sigma)
    assert np.all(np.isinf(far[:20]))  # (the first two rows: no hidden point within 1 px)


def test_light_change_needs_two_segments_shifted_beyond_the_band():
    rng = np.random.default_rng(3)
    template = rng.uniform(40, 200, 600)
    seg = np.repeat([0, 1, 2], 200)
    noise = rng.normal(0, 4.0, 600)
    # constant light: texture noise averages out
    assert not light_changed(template + noise, template, seg, 3, 50, 4.0, 2)
    # one segment slid onto another colour (+30 grey on segment 1 only): not the light
    slid = template + noise + 30.0 * (seg == 1)
    assert not light_changed(slid, template, seg, 3, 50, 4.0, 2)
    # shade over the legs (0.6 of the sun on segments 1 and 2): the light changed
    shade = template * np.where(seg >= 1, 0.6, 1.0) + noise
    assert light_changed(shade, template, seg, 3, 50, 4.0, 2)
    # ... but not where those segments have fewer than min_points points seen
    assert not light_changed(shade, template, seg, 3, 250, 4.0, 2)


def test_relative_misfit_flags_a_painted_limb_not_loose_clothing():
    from dataclasses import replace

    from vid2gait.track._options import TrackOptions
    from vid2gait.track.frame._step import FrameStep

    class _State:  # the two attributes FrameStep.misfits reads
        def __init__(self, opts):
            self.fit_opts = opts.fit
            self.segment_fit = np.array([1.0, 0.5, np.nan])  # painted limb, trousers, not yet measured

    opts = TrackOptions()
    opts = replace(opts, fit=replace(opts.fit, evidence_misfit_relative=0.6))
    step = FrameStep.__new__(FrameStep)
    step.state, step.fit_opts = _State(opts), opts.fit
    # the same inlier share 0.45: a misfit for the painted limb, usual for the trousers, unjudged without
    # a usual share; a segment not measured this frame (NaN) is never a misfit
    assert step.misfits(np.array([0.45, 0.45, 0.45])).tolist() == [True, False, False]
    assert step.misfits(np.array([np.nan, 0.2, 0.9])).tolist() == [False, True, False]
    step.fit_opts = replace(opts.fit, evidence_misfit_relative=0.0)  # off
    assert not step.misfits(np.array([0.0, 0.0, 0.0])).any()


@pytest.mark.slow
def test_judged_stick_figure_run_keeps_its_accuracy_with_the_four_mechanisms():
    import warnings
    from dataclasses import replace

    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.track import TrackOptions, track_video

    synthetic = pytest.importorskip("vid2gait.synthetic")
    # test_track_accuracy's run (rng 1, 150 frames, facing right: the left arm is the far one)
    video = synthetic.render_gait("run", 150, rng=1)
    opts = TrackOptions()
    opts = replace(opts, fit=replace(opts.fit, likelihood_reliability=True, evidence_behind=True,
                                     evidence_misfit_relative=0.6, template_stale_share=0.9,
                                     evidence_light_change=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps, options=opts)
    err = np.degrees(res.angles.values - video.truth.values)
    rmse = dict(zip(JOINT_NAMES, np.sqrt(np.nanmean(err ** 2, axis=0))))
    assert video.facing == "right" and not res.lost.any()
    main = {k: v for k, v in rmse.items() if k not in ("left_shoulder", "left_elbow")}
    # measured: main worst 0.61 (far knee), far elbow 0.78 (the branch point's likelihood judgement:
    # 1.17 and 1.81); the far shoulder (0.997, as 0.998 with the grey-level rule) is the bridge's error,
    # test_track_accuracy's to hold
    assert max(main.values()) <= 1.0, main
    assert rmse["left_elbow"] <= 1.0, rmse["left_elbow"]
