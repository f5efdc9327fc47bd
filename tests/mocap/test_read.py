"""Mocap import on real CMU takes: AMC vs BVH agreement, gait ranges, signs, dispatch."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait import JOINT_NAMES
from vid2gait.mocap import load_mocap, read_asf_amc, read_bvh
from vid2gait.mocap._asf_amc import asf_positions, parse_amc, parse_asf

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"
S16 = FIX / "subject16"
S09 = FIX / "subject09"


@pytest.fixture(scope="module")
def walk_amc():
    return read_asf_amc(S16 / "16.asf", S16 / "16_15.amc")


@pytest.fixture(scope="module")
def walk_bvh():
    return read_bvh(S16 / "16_15.bvh")


@pytest.fixture(scope="module")
def run_amc():
    return read_asf_amc(S09 / "09.asf", S09 / "09_06.amc")


def test_amc_and_bvh_of_the_same_take_agree():
    # as recorded, leading frames kept: the two files give the same geometry frame by frame
    walk_amc = read_asf_amc(S16 / "16.asf", S16 / "16_15.amc", drop_tpose=False)
    walk_bvh = read_bvh(S16 / "16_15.bvh", drop_tpose=False)
    assert walk_amc.fps == walk_bvh.fps == 30.0
    assert walk_amc.n_frames == walk_bvh.n_frames == 118  # 471 frames at 120 Hz = 3.92 s
    assert walk_amc.joint_names == walk_bvh.joint_names == JOINT_NAMES
    diff = walk_amc.degrees - walk_bvh.degrees
    rmse = np.sqrt(np.nanmean(diff**2, axis=0))
    # issue 2: <= 0.5 deg per joint (measured <= 0.18 deg; the files round angles to ~1e-4 deg and
    # the two rest poses/Euler orders differ, so only geometry makes them agree)
    assert rmse.max() <= 0.5, dict(zip(JOINT_NAMES, rmse.round(3)))
    # the same frames are undefined in both (left arm held out sideways in the first frames)
    np.testing.assert_array_equal(np.isnan(walk_amc.values), np.isnan(walk_bvh.values))
    assert np.isnan(walk_amc.values[0]).any()


def test_leading_zeroed_arm_is_dropped(walk_amc, walk_bvh):
    # CMU 16_15: lhumerus 0 0 0 in the AMC's first two frames (the arm out sideways, its sagittal angles
    # undefined); the BVH swings the arm in over its first 4 frames at 120 Hz (17-27 deg each, then < 4)
    assert walk_amc.meta["dropped_frames"] == 2 and walk_bvh.meta["dropped_frames"] == 4
    assert np.isfinite(walk_amc.values).all() and np.isfinite(walk_bvh.values).all()
    assert walk_amc.n_frames == 118 and walk_bvh.n_frames == 117
    # the same motion after the drop: within 1 deg per joint once the BVH's start (2 source frames
    # later, 1/60 s) is accounted for by comparing on the AMC's time base
    t_amc = np.arange(walk_amc.n_frames) / 30.0
    t_bvh = np.arange(walk_bvh.n_frames) / 30.0 + 2 / 120.0
    common = t_amc[(t_amc >= t_bvh[0]) & (t_amc <= t_bvh[-1])]
    bvh = np.column_stack([np.interp(common, t_bvh, walk_bvh.degrees[:, j]) for j in range(8)])
    amc = walk_amc.degrees[np.isin(t_amc, common)]
    assert np.sqrt(np.mean((amc - bvh) ** 2, axis=0)).max() < 1.0


def test_meta_names_source_and_rate(walk_amc, walk_bvh):
    assert walk_bvh.meta["source_fps"] == 120.0  # Frame Time 0.00833333 s snaps to 120 Hz
    assert walk_amc.meta["source_fps"] == 120.0
    assert walk_bvh.meta["source"].endswith("16_15.bvh")
    assert walk_amc.meta["skeleton"].endswith("16.asf")
    assert walk_amc.meta["joints"]["left_thigh"] == "lfemur"
    assert walk_bvh.meta["dropped_frames"] == 4 and walk_amc.meta["dropped_frames"] == 2
    assert walk_bvh.root is None


def test_walking_knee_spans_0_to_75_and_running_knee_exceeds_100(walk_amc, run_amc):
    walk = np.degrees([walk_amc.column("left_knee"), walk_amc.column("right_knee")])
    # normative walking: knee near straight at heel strike (0-15 deg), ~60-75 deg in swing
    assert -5 < np.nanmin(walk) < 20 and 60 < np.nanmax(walk) < 80
    run = np.degrees([run_amc.column("left_knee"), run_amc.column("right_knee")])
    assert np.nanmax(run) > 100  # running swing flexion exceeds 100 deg


def test_ranges_match_independent_parser_on_fixtures(walk_amc, walk_bvh, run_amc):
    # SOURCES.md (independent parser), right side, 30 Hz: knee, hip, elbow, shoulder min..max
    expected = {
        "16_15_amc": (walk_amc, [12, 73, -18, 30, 19, 37, -13, 1]),
        "16_15_bvh": (walk_bvh, [12, 73, -18, 30, 19, 37, -13, 1]),
        "09_06_amc": (run_amc, [0, 112, -27, 49, 79, 110, -41, 3]),
    }
    for name, (s, exp) in expected.items():
        got = []
        for j in ("right_knee", "right_hip", "right_elbow", "right_shoulder"):
            c = np.degrees(s.column(j))
            got += [np.nanmin(c), np.nanmax(c)]
        # the table rounds to whole degrees and its parser differs in trunk axis details: 2.5 deg
        np.testing.assert_allclose(got, exp, atol=2.5, err_msg=name)


def test_hip_flexion_is_positive_when_thigh_is_forward():
    # geometry independent of the importer's body frame: the direction of travel of the root
    skel = parse_asf(S16 / "16.asf")
    motion = parse_amc(S16 / "16_15.amc", skel)
    start, end = asf_positions(skel, motion)
    s = read_asf_amc(S16 / "16.asf", S16 / "16_15.amc", fps=None, drop_tpose=False)
    travel = start["root"][-1] - start["root"][0]
    travel[1] = 0.0
    travel /= np.linalg.norm(travel)
    for side in "lr":
        ahead = (end[f"{side}femur"] - start[f"{side}femur"]) @ travel  # knee ahead of hip
        hip = s.column(("left" if side == "l" else "right") + "_hip")
        # sin(hip) and the knee's lead are the same curve up to thigh length and trunk lean
        assert np.corrcoef(np.sin(hip), ahead)[0, 1] > 0.95
        assert np.degrees(hip[np.argmax(ahead)]) > 15  # thigh farthest forward: clearly flexed


def test_walking_knee_has_two_bumps_per_stride(walk_amc):
    # loading-response flexion (~15-25 deg) and swing flexion (~60-75 deg) alternate in each stride
    knee = np.degrees(walk_amc.column("right_knee"))
    knee = knee[np.isfinite(knee)]
    peaks = [i for i in range(1, len(knee) - 1) if knee[i] >= knee[i - 1] and knee[i] > knee[i + 1]]
    heights = knee[peaks]
    assert (heights > 55).sum() >= 3 and ((heights > 12) & (heights < 45)).sum() >= 2


def test_source_rate_is_kept_when_fps_is_none():
    s = read_bvh(S16 / "16_15.bvh", fps=None)
    assert s.fps == 120.0 and s.n_frames == 471 - 4  # the 4 leading frames of the swinging-in arm dropped
    a = read_asf_amc(S16 / "16.asf", S16 / "16_15.amc", fps=None, source_fps=60.0)
    assert a.fps == 60.0 and a.n_frames == 471 - 2  # the 2 frames of the zeroed arm


def test_load_mocap_dispatches_on_suffix(walk_amc, walk_bvh):
    a = load_mocap(S16 / "16_15.amc")  # finds 16.asf by subject number
    np.testing.assert_array_equal(a.values, walk_amc.values)
    b = load_mocap(S16 / "16_15.bvh")
    np.testing.assert_array_equal(b.values, walk_bvh.values)


def test_points_start_where_the_angles_start():
    # read_mocap_points drops the same leading frames: in its first frame the left arm hangs (the upper
    # arm's vertical drop at least 0.6 thigh lengths; it is 0.73), not held out toward the camera (0.04)
    from vid2gait.mocap import read_mocap_points

    for path in (S16 / "16_15.amc", S16 / "16_15.bvh"):
        p = read_mocap_points(path)
        assert p.n_frames == load_mocap(path).n_frames
        drop = p.point("left_shoulder")[0] - p.point("left_elbow")[0]
        assert drop[1] > 0.6, (path.name, drop)  # y is up (thigh lengths)
