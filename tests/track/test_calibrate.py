"""Self-calibration of the initial pose over many frames (``vid2gait.track._calibrate``) against the
renderer's ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vid2gait.body import Pose, Skeleton, root_rotation
from vid2gait.conventions import JOINT_NAMES
from vid2gait.keypoints import Keypoints
from vid2gait.track.foreground import Silhouettes
from vid2gait.track.init._calibrate import calibrate_init
from vid2gait.track.init._passes import TrackPass, refine_auto_init
from vid2gait.track.init._unseen_arms import place_unseen_arms

synthetic = pytest.importorskip("vid2gait.synthetic")

_INIT = 5


@pytest.fixture(scope="module")
def walk():
    video = synthetic.render_gait("walk", 60, rng=7)
    return video, Silhouettes(video.frames, video.frame_size)


def _seen(video):
    far = "left" if video.facing == "right" else "right"
    return [j for j, k in enumerate(JOINT_NAMES) if not k.startswith((f"{far}_shoulder", f"{far}_elbow"))]


def _errors(cal, video):
    f = cal.frames[0] if cal.frames[0] == _INIT else _INIT
    ang = np.degrees(cal.pose.angles - video.truth.values[f])
    root = cal.pose.root_row() - video.truth.root[f]
    return ang, root


def test_truth_needs_no_correction(walk):
    video, sil = walk
    tr = video.truth
    cal = calibrate_init(sil, Skeleton(), tr.values, tr.root, facing=tr.facing, yaw=0.0, init_frame=_INIT)
    ang, root = _errors(cal, video)
    # The model is the renderer's figure, so at the true poses the boundary fits to the quantisation
    # noise (measured RMS 0.25 px) and the fitted correction is near zero: the six joints other than the
    # far arm measured within 0.12 deg (the elbow; the others 0.06), the pelvis 0.003 px, the scale 0.02 %.
    assert cal.rms_after < 0.3
    assert np.abs(ang[_seen(video)]).max() < 0.2, np.round(ang, 3)
    assert np.abs(root[:2]).max() < 0.05 and abs(root[3] / tr.root[_INIT, 3]) < 1e-3, root
    assert len(cal.frames) == 23 and cal.frames[0] == _INIT


def test_recovers_a_constant_pose_error(walk):
    video, sil = walk
    tr = video.truth
    rng = np.random.default_rng(3)
    offsets = np.radians(rng.uniform(-2.0, 2.0, 8))
    root = tr.root + [0.6, -0.5, math.radians(0.5), 0.0]
    root[:, 3] *= 1.012  # the automatic initialisation's scale was measured 1.2 % off
    cal = calibrate_init(sil, Skeleton(), tr.values + offsets, root, facing=tr.facing, yaw=0.0,
                         init_frame=_INIT)
    ang, err = _errors(cal, video)
    # From errors of up to 2 deg per joint, 0.6 px and 1.2 % of scale (boundary RMS 0.96 px): measured
    # back within 0.15 deg on the six joints other than the far arm (the elbow; the others 0.08), the
    # pelvis within 0.01 px and the scale 0.03 % (RMS 0.25 px).
    assert cal.rms_before > 0.8 and cal.rms_after < 0.3
    assert np.abs(ang[_seen(video)]).max() < 0.25, np.round(ang, 3)
    assert np.abs(err[:2]).max() < 0.1 and abs(err[3] / tr.root[_INIT, 3]) < 1e-3, err
    summary = cal.summary()
    assert summary["frames"] == len(cal.frames) and summary["points"] == cal.n_points > 5000


@pytest.mark.parametrize("thickness", [1.3, 0.8])
def test_limb_thickness_is_fitted(thickness):
    # People are not built like the default skeleton: a figure drawn with every radius but the head's
    # scaled. Measured: thickness 1.306 / 0.807, the six joints other than the far arm within 0.30 /
    # 0.09 deg (a thick upper arm covers more of the trunk), the pelvis within 0.03 px.
    video = synthetic.render_gait("walk", 60, rng=7, limb_thickness=thickness)
    tr = video.truth
    sil = Silhouettes(video.frames, video.frame_size)
    cal = calibrate_init(sil, Skeleton(), tr.values, tr.root, facing=tr.facing, yaw=0.0, init_frame=_INIT)
    ang, root = _errors(cal, video)
    assert cal.summary()["thickness_ratio"] == pytest.approx(thickness, abs=0.03)
    assert np.abs(ang[_seen(video)]).max() < 0.5, np.round(ang, 3)
    assert np.abs(root[:2]).max() < 0.1, root


def test_hidden_angles_do_not_inform_the_correction(walk):
    video, sil = walk
    tr = video.truth
    angles = tr.values.copy()
    known = np.ones(angles.shape, bool)
    j = JOINT_NAMES.index("left_elbow")
    angles[:, j] += math.radians(3.0)
    known[:, j] = False
    cal = calibrate_init(sil, Skeleton(), angles, tr.root, facing=tr.facing, yaw=0.0, init_frame=_INIT,
                         known=known)
    assert cal.correction[4 + j] == pytest.approx(0.0, abs=1e-9)  # kept as tracked


def test_refinement_passes_stop_when_the_correction_is_small(walk):
    video, sil = walk
    tr = video.truth
    calls = []

    def track(kp, last):  # a perfect tracker of a pose that starts 1 deg off at every joint
        calls.append((kp.frame, last))
        skeleton, pose = Skeleton.from_keypoints(kp)
        delta = pose.angles - tr.values[kp.frame]
        n = min(last, video.n_frames - 1) + 1
        root = tr.root[:n].copy()
        root[:, :2] += pose.position - tr.root[kp.frame, :2]
        return TrackPass(skeleton, tr.values[:n] + delta, np.ones((n, 8), bool), root, 0.0, tr.facing)

    r = tr.root[_INIT]
    start = Skeleton().keypoints_at(Pose(position=r[:2], scale=float(r[3]),
                                         rotation=root_rotation(float(r[2]), facing=tr.facing),
                                         angles=tr.values[_INIT] + math.radians(1.0), facing=tr.facing))
    kp, passes = refine_auto_init(Keypoints(start, frame=_INIT, facing=tr.facing), sil, track, window=40)
    assert calls[0] == (_INIT, _INIT + 40)
    assert 1 <= len(passes) <= 4 and all(p["kept"] for p in passes)
    assert max(abs(v) for v in passes[-1]["joint_offsets_deg"]) < 0.1  # the stopping rule
    err = np.linalg.norm(kp.points - video.keypoints[_INIT], axis=1)
    # measured: 2 passes, every keypoint within 0.035 px of the truth (1 deg is ~0.8 px at the ankle)
    assert np.median(err) < 0.1 and err.max() < 0.2, np.round(err, 3)


def _pose_with_far_arm(video, frame, far_deg=None):
    skeleton, pose = Skeleton.from_keypoints(video.keypoints_at(frame))
    if far_deg is not None:
        angles = pose.angles.copy()
        angles[:2] = np.radians(far_deg)  # the far arm of a figure facing right: left shoulder, elbow
        pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                    facing=pose.facing, yaw=pose.yaw)
    return skeleton, pose


@pytest.mark.parametrize(("yaw", "frame", "far_deg", "moved"), [
    (30.0, 9, None, False),  # the truth: the far arm behind the trunk, where the silhouette has room for it
    (30.0, 9, (2.9, 32.5), True),  # where the side-view fit put it: over the background behind the trunk
    (0.0, 9, None, False),  # side view: the far arm shows behind the trunk, as at the truth
    (0.0, 9, (-14.3, 17.2), False),  # 5 deg off at both joints: visible, left to the tracker
])
def test_unseen_arm_drawn_over_the_background_is_hidden(yaw, frame, far_deg, moved):
    video = synthetic.render_gait("walk", 150, rng=1, yaw_deg=yaw)
    assert video.facing == "right"
    sil = Silhouettes(video.frames, video.frame_size)
    skeleton, pose = _pose_with_far_arm(video, frame, far_deg)
    out, report = place_unseen_arms(sil, skeleton, pose, frame, [0])
    assert len(report) == 1 and report[0]["shoulder"] == "left_shoulder"
    rep = report[0]
    # Measured (ties of the 5-degree grid within 1 % of the arm's 654 px; excess of the given pose over
    # the best, px): yaw 30 truth 37 ties, excess 1; the fit's pose 37 ties, excess 210, moved to
    # (-15, 30) deg, whose excess is 1; side view truth 1 tie, excess 1; 5 deg off 1 tie, excess 163.
    assert rep["moved"] is moved, rep
    assert (out is not pose) is moved
    if not moved:
        return
    assert rep["ties"] >= 20 and rep["excess_px"] > 0.2 * rep["area_px"]
    again = place_unseen_arms(sil, skeleton, out, frame, [0])[1][0]
    assert not again["moved"] and again["excess_px"] <= 0.01 * again["area_px"], again  # a best pose
    assert np.array_equal(out.angles[2:], pose.angles[2:])  # only the arm moved


@pytest.mark.parametrize(("far_deg", "moved"),
                         [(None, False), ((-25.3, 15.3), False), ((-30.43, 20.68), True)])
def test_visible_arm_the_silhouette_contradicts_is_hidden(far_deg, moved):
    # A walk at yaw -30 facing left: the far (right) arm shows behind the trunk at frame 1 (truth -20.3 /
    # 10.3 deg); the automatic fit put it at (-30.4, 20.7). Measured excess over the best grid pose
    # (area 647 px, one tie): truth 2 px; 5 deg off at both joints 184 px (0.28 of the area: kept,
    # the grid places it no better); the fit's pose 427 px (0.66: contradicted), moved to the grid
    # pose that shows least of it, (5, 0) deg, 1 % of it outside the rest of the body.
    video = synthetic.render_gait("walk", 90, rng=8, yaw_deg=-30.0, facing="left", background="texture")
    sil = Silhouettes(video.frames, video.frame_size)
    skeleton, pose = Skeleton.from_keypoints(video.keypoints_at(1))
    if far_deg is not None:
        angles = pose.angles.copy()
        angles[4:6] = np.radians(far_deg)
        pose = Pose(position=pose.position, scale=pose.scale, rotation=pose.rotation, angles=angles,
                    facing=pose.facing, yaw=pose.yaw)
    out, (rep,) = place_unseen_arms(sil, skeleton, pose, 1, [4])
    assert rep["shoulder"] == "right_shoulder" and rep["ties"] < 20
    assert rep["moved"] is moved, rep
    if moved:
        again = place_unseen_arms(sil, skeleton, out, 1, [4])[1][0]
        assert not again["moved"] and again["showing"] <= 0.15, again  # out of sight: nothing learned
        kept = [0, 1, 2, 3, 6, 7]  # only the arm moved
        assert np.array_equal(out.angles[kept], pose.angles[kept])


def test_no_silhouette_is_an_error():
    video = synthetic.render_gait("walk", 20, rng=8)
    tr = video.truth
    sil = Silhouettes(video.frames, video.frame_size)
    far = tr.root.copy()
    far[:, 0] += 1000.0  # the tracked figure is nowhere near the person
    with pytest.raises(ValueError, match="no silhouette boundary found near the tracked figure"):
        calibrate_init(sil, Skeleton(), tr.values, far, facing=tr.facing, yaw=0.0, init_frame=0)
    short = tr.root.copy()
    short[3:] = np.nan  # tracked for 3 frames only
    with pytest.raises(ValueError, match=r"found in 3 calibration frame\(s\); at least 5 are needed"):
        calibrate_init(sil, Skeleton(), tr.values, short, facing=tr.facing, yaw=0.0, init_frame=0)


def test_short_clip_tracks_without_refinement():
    from vid2gait.track import track_video

    video = synthetic.render_gait("walk", 4, rng=9)
    res = track_video(video.frames, fps=video.fps)  # too few frames to calibrate: the fit is kept as is
    assert res.info["init"] == "auto" and "failed" in res.info["init_refinement"][0]


def test_silhouettes_of_grey_and_unit_range_frames(walk):
    video, sil = walk
    unit = Silhouettes(video.frames.astype(np.float32) / 255.0, video.frame_size)
    assert unit.threshold == pytest.approx(sil.threshold)
    assert (unit.mask(10) != sil.mask(10)).sum() <= 2  # the same silhouette (rounding at the threshold)
    grey = Silhouettes(video.frames.mean(axis=-1).round().astype(np.uint8), video.frame_size)
    m, g = sil.mask(10), grey.mask(10)
    # grey loses the parts as bright as the background (measured IoU 0.80 with the colour silhouette)
    assert g.shape == m.shape and (g & m).sum() / (g | m).sum() > 0.7
