"""The leg-swap stage (issue 14): near/far legs relabelled at crossings, a mirrored facing undone.

Ground truth: the CMU walk 16_15 and run 09_06 of ``fixtures/mocap`` (both held out of the shipped prior,
``gait_prior.json``'s ``held_out``), drawn as keypoints by the tracker's skeleton; legs swapped over
known stretches; and two capsule legs drawn in known depth order.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from vid2gait.body import Skeleton
from vid2gait.errors import FileFormatError
from vid2gait.mocap import load_mocap
from vid2gait.track._options import PostOptions
from vid2gait.track._shared import draw_capsules
from vid2gait.track.post._gaitprior import load_gait_prior
from vid2gait.track.post._legfront import front_evidence
from vid2gait.track.post._legswap import choose_labels, crossings, mirror_angles, swap_legs
from vid2gait.track.post._stages import Tracked, post_stages
from vid2gait.track.post._swapstage import SwapLegs
from vid2gait.track.run._buffers import TrackBuffers

_MOCAP = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"
_TAKES = {"walk": _MOCAP / "subject16" / "16_15.amc", "run": _MOCAP / "subject09" / "09_06.amc"}
_LEGS = [2, 3, 6, 7]


def _tracked(angles: np.ndarray, fps: float, facing: str = "right",
             frames: np.ndarray | None = None) -> Tracked:
    """A clip tracked exactly at ``angles`` (a person 100 px tall walking across a grey 320x240 frame)."""
    n = len(angles)
    skel = Skeleton()
    root = np.column_stack([np.linspace(60, 260, n), np.full(n, 120.0), np.zeros(n), np.full(n, 30.0)])
    b = TrackBuffers.empty(n)
    b.angles, b.root = np.array(angles, dtype=float), root
    b.keypoints = skel.pose_keypoints(b.angles, root, facing=facing)
    b.lost[:] = False
    b.confidence[:] = 1.0
    if frames is None:
        frames = np.full((n, 240, 320, 3), 128, np.uint8)
    return Tracked(b, frames, skel, 1.0, 0.0, facing, 1.0, lambda: None, fps=fps)


def _swapped_share(est: np.ndarray, truth: np.ndarray) -> float:
    asis = np.abs(est[:, _LEGS] - truth[:, _LEGS]).sum(1)
    sw = np.abs(est[:, _LEGS] - truth[:, [6, 7, 2, 3]]).sum(1)
    distinct = np.abs(truth[:, [2, 3]] - truth[:, [6, 7]]).sum(1) > np.radians(10)
    return float(np.mean((sw < asis)[distinct]))


def test_prior_is_shipped_with_provenance_and_held_out_takes():
    prior = load_gait_prior()
    assert prior.info["made_by"] == "scripts/make_gait_prior.py"
    takes = [t["take"] for t in prior.info["takes"]]
    assert len(takes) >= 10
    for held in ("16_15", "09_06"):
        assert held in prior.info["held_out"] and not any(held in t for t in takes)
    assert np.isclose(prior.weights.sum(), 1.0) and np.all(np.linalg.eigvalsh(prior.covariances) > 0)


def test_prior_refuses_a_file_of_another_version(tmp_path):
    bad = tmp_path / "prior.json"
    bad.write_text('{"version": 99}')
    with pytest.raises(FileFormatError, match="version 1"):
        load_gait_prior(bad)


@pytest.mark.parametrize("gait", ["walk", "run"])
def test_prior_prefers_legs_that_go_on_through_a_crossing(gait):
    """On mocap it never learned from, exchanging the legs at a crossing costs the prior more than
    going on, at every crossing of the hips (measured: 35-65 nats at 5 deg noise; required > 10)."""
    from vid2gait.track.post._legswap import boundary_costs

    series = load_mocap(_TAKES[gait])
    a = series.values
    d = a[:, 2] - a[:, 6]
    cuts = [int(t) for t in np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1])) + 1 if 4 <= t <= len(a) - 4]
    assert len(cuts) >= 2
    bc = boundary_costs(load_gait_prior(), a, series.fps, cuts, SwapLegs.of(PostOptions()).params)
    assert np.all(bc[:, 1] - bc[:, 0] > 10.0)


@pytest.mark.parametrize("gait", ["walk", "run"])
def test_stage_restores_legs_swapped_over_stretches(gait):
    """Legs exchanged from one crossing of the legs in the image to a later one (and, for the walk, a
    second stretch): the stage finds the crossings and relabels; <= 2 % of the frames left swapped (it
    cannot tell apart what it cannot see: frames where both legs are alike are not counted)."""
    series = load_mocap(_TAKES[gait])
    truth = series.values
    tr = _tracked(truth, series.fps)
    from vid2gait.track.post._legfront import leg_separation

    cuts = crossings(leg_separation(tr.buffers.keypoints), 0.35, 6)
    assert len(cuts) >= 2
    mask = np.zeros(len(truth), dtype=bool)
    pairs = [(cuts[0], cuts[1])] + ([(cuts[2], cuts[4])] if gait == "walk" and len(cuts) >= 5 else [])
    for a, b in pairs:
        mask[a:b] = True
    tr = _tracked(swap_legs(truth, mask), series.fps)
    assert _swapped_share(tr.buffers.angles, truth) > 0.2
    SwapLegs.of(PostOptions())(tr)
    assert _swapped_share(tr.buffers.angles, truth) <= 0.02
    # the keypoints follow: drawn again from the relabelled angles, as the truth's to 1e-6 px
    expected = Skeleton().pose_keypoints(truth, tr.buffers.root, facing="right")
    assert np.nanmax(np.abs(tr.buffers.keypoints - expected)) < 1e-6
    assert tr.report["leg_swaps"]["swapped_frames"] == int(mask.sum())


def test_stage_leaves_a_correct_track_alone():
    series = load_mocap(_TAKES["walk"])
    tr = _tracked(series.values, series.fps, facing="left")
    before = tr.buffers.angles.copy()
    SwapLegs.of(PostOptions())(tr)
    assert tr.report["leg_swaps"]["swapped_frames"] == 0 and not tr.report["leg_swaps"]["mirrored"]
    np.testing.assert_array_equal(tr.buffers.angles, before)


def test_no_single_mirror_for_runs_of_either_facing():
    """A clip re-acquired with the other facing half way: the stage does not mirror the clip as one."""
    series = load_mocap(_TAKES["walk"])
    tr = _tracked(mirror_angles(series.values), series.fps, facing="left")
    tr.buffers.facing[: len(series.values) // 2] = "right"
    SwapLegs.of(PostOptions())(tr)
    assert tr.report["leg_swaps"]["mirror_gain"] is None and not tr.report["leg_swaps"]["mirrored"]


def test_stage_undoes_a_mirrored_facing():
    """A track fitted with the other facing (same image: near and far exchanged, flexions reversed,
    knees bending forward): the prior's cost falls by far more than the margin and the stage restores
    the facing and the angles exactly."""
    series = load_mocap(_TAKES["walk"])
    tr = _tracked(mirror_angles(series.values), series.fps, facing="left")
    SwapLegs.of(PostOptions())(tr)
    rep = tr.report["leg_swaps"]
    assert rep["mirrored"] and rep["mirror_gain"] > 10 * PostOptions().legswap_mirror_margin
    assert tr.facing == "right"
    np.testing.assert_allclose(tr.buffers.angles, series.values, atol=1e-12)


def _two_legs(near_colour: int, far_colour: int, near_left: bool) -> tuple[np.ndarray, np.ndarray]:
    """One frame: two crossed capsule legs, the near one drawn over the far one (different greys, a
    dark rim on each), and its keypoints (left leg, right leg) in ``KEYPOINT_NAMES`` order."""
    kp = np.zeros((15, 2))
    hip = np.array([160.0, 80.0])
    left = np.array([hip, hip + [25, 38], hip + [-5, 78]])
    right = np.array([hip, hip + [-22, 40], hip + [10, 78]])
    kp[[6, 7, 8]], kp[[12, 13, 14]] = left, right
    near, far = (left, right) if near_left else (right, left)
    img = np.full((240, 320), 200, np.uint8)
    for pts, colour in ((far, far_colour), (near, near_colour)):
        ends = np.stack([pts[:2], pts[1:]], axis=1)
        img[draw_capsules(ends, np.array([7.0, 6.0]), img.shape)] = 40  # the rim
        img[draw_capsules(ends, np.array([5.5, 4.5]), img.shape)] = colour
    return np.repeat(img[None, ..., None], 3, axis=3), kp[None]


@pytest.mark.parametrize(("near_colour", "far_colour"), [(120, 80), (100, 100)])
def test_front_evidence_says_which_leg_is_in_front(near_colour, far_colour):
    """Positive where the leg labelled near is drawn in front, negative with the labels exchanged (the
    outline cue holds for legs of one colour too); |cue| >= 0.1 (measured 0.3-0.9)."""
    skel = Skeleton()
    root = np.array([[160.0, 80.0, 0.0, 1.0 / 0.13 * 7.0]])  # thigh radius 7 px
    for near_left in (True, False):
        frame, kp = _two_legs(near_colour, far_colour, near_left)
        near, far = ("left", "right") if near_left else ("right", "left")
        right_labels = front_evidence(frame, kp, root, skel, near, np.ones(1, bool))
        wrong_labels = front_evidence(frame, kp, root, skel, far, np.ones(1, bool))
        assert right_labels[0, 1] >= 0.1 and wrong_labels[0, 1] <= -0.1
        # the near side given per frame (each run's facing) reads the same
        per_frame = front_evidence(frame, kp, root, skel, np.array([near]), np.ones(1, bool))
        np.testing.assert_array_equal(per_frame, right_labels)
        if near_colour != far_colour:
            assert right_labels[0, 0] >= 0.1 and wrong_labels[0, 0] <= -0.1


def test_viterbi_finds_the_cheapest_labels():
    rng = np.random.default_rng(3)
    for _ in range(20):
        m = int(rng.integers(1, 7))
        unary, pairwise = rng.normal(size=(m, 2)), rng.normal(size=(m - 1, 2))
        labels, best = choose_labels(unary, pairwise)

        def cost(ls, unary=unary, pairwise=pairwise):
            return sum(unary[j, s] for j, s in enumerate(ls)) + sum(
                pairwise[j, int(ls[j] != ls[j + 1])] for j in range(len(ls) - 1))

        brute = min(itertools.product((0, 1), repeat=m), key=cost)
        assert np.isclose(best, cost(brute)) and np.isclose(cost(labels), best)


def test_crossings_are_deep_minima_apart():
    t = np.arange(100)
    sep = np.abs(np.sin(t * np.pi / 17)) + 0.001 * t  # crossings every 17 frames, the earlier deeper
    assert crossings(sep, 0.35, 6) == [17, 34, 51, 68, 85]
    # 17 and 85 too near an end, 51 too near the deeper 34
    assert crossings(sep, 0.35, 20) == [34, 68]
    assert crossings(sep, 0.01, 6) == []


@pytest.mark.parametrize(("field", "value"), [
    ("legswap_switch_cost", -1.0), ("legswap_noise_deg", 0.0), ("legswap_min_stretch", 2),
    ("legswap_image_weight", float("nan"))])
def test_options_out_of_range_are_named(field, value):
    with pytest.raises(ValueError, match=f"PostOptions.{field}"):
        SwapLegs.of(PostOptions(**{field: value}))


def test_stage_is_registered_first_and_can_be_switched_off():
    assert isinstance(post_stages(PostOptions())[0], SwapLegs)
    assert not any(isinstance(s, SwapLegs) for s in post_stages(PostOptions(leg_swaps=False)))


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "facing"), [(0, "right"), (1, "left")])
def test_stage_restores_swapped_labels_on_a_footage_like_render(seed, facing):
    """The true track of a ``render_person`` walk (CMU 16_15, 48 frames, clothed, on a photograph, codec)
    with its legs exchanged over one stretch between crossings (the first, a middle one, the last; the
    labels given at a frame outside it): the stage restores every frame (tolerance 5 %), and the image
    evidence alone points the right way on at least half of the 4 stretches, never mostly the wrong
    way (measured since the take's zeroed left arm in its first frames is dropped: 2 of 4 on seed 0 in
    each of the three exchanges, 4 of 4 on seeds 1, 2 and 3; before, on the other frames, 4 of 4 and
    3 of 4 on seeds 0 and 1; the outline cue is right in about two frames of three). With no frame's
    labels given, the image alone must decide which side of a change is right: seed 1's first stretch
    then went the wrong way (its next stretch read -0.6), which this test does not ask of it."""
    from vid2gait.synthetic.person import render_person
    from vid2gait.track.post._legfront import leg_separation

    video = render_person(_TAKES["walk"], size=(320, 240), facing=facing, n_frames=48, gait="walk", rng=seed)
    n, kp, truth = video.n_frames, np.array(video.keypoints, dtype=float), video.truth.values
    skel = Skeleton()
    ref = skel.pose_keypoints(np.zeros((1, 8)), np.array([[0.0, 0.0, 0.0, 1.0]]), facing="right")[0]
    scale = np.linalg.norm(kp[:, 7] - kp[:, 6], axis=1).mean() / np.linalg.norm(ref[7] - ref[6])
    cuts = crossings(leg_separation(kp), 0.35, 6)
    assert len(cuts) >= 2
    for a, b in ((0, cuts[0]), (cuts[0], cuts[1]), (cuts[-1], n)):
        mask = np.zeros(n, dtype=bool)
        mask[a:b] = True
        buf = TrackBuffers.empty(n)
        buf.angles = swap_legs(truth, mask)
        buf.keypoints = kp.copy()
        left, right = [6, 7, 8], [12, 13, 14]
        buf.keypoints[np.ix_(mask, left)], buf.keypoints[np.ix_(mask, right)] = (kp[np.ix_(mask, right)],
                                                                                 kp[np.ix_(mask, left)])
        buf.root = np.column_stack([kp[:, 2, 0], kp[:, 2, 1], np.zeros(n), np.full(n, scale)])
        buf.lost[:] = False
        # the labels given at a frame outside the exchanged stretch (the initialising keypoints; for the
        # first stretch, a start late in the clip tracked backward)
        tr = Tracked(buf, video.frames, skel.thickened(1.5), 1.5, 0.0, facing, 1.0, lambda: None,
                     fps=video.fps, start=n - 1 if a == 0 else 0)
        SwapLegs.of(PostOptions())(tr)
        rep = tr.report["leg_swaps"]
        wrong = np.mean(np.any(np.abs(tr.buffers.angles - truth) > 1e-9, axis=1))
        assert wrong <= 0.05, (a, b, rep)
        starts = [0, *rep["crossings"]]
        signs = [(ev < 0) == bool(mask[s]) for ev, s in zip(rep["stretch_evidence"], starts)]
        assert sum(signs) >= 2, (a, b, rep)
