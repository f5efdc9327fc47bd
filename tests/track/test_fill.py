"""Bridging hidden limbs: gait phase, gait symmetry, then spline."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.track.post._fill import fill_hidden, gait_phase


def _gait(n=150, period=34.0):
    t = np.arange(n)
    ph = 2 * np.pi * t / period
    # left side leads the right by half a period; arms swing opposite to the legs
    A = np.stack([
        0.3 * np.sin(ph + np.pi), 0.5 + 0.2 * np.sin(2 * ph), 0.4 * np.sin(ph), 0.6 + 0.5 * np.sin(ph - 1),
        0.3 * np.sin(ph), 0.5 + 0.2 * np.sin(2 * ph + np.pi * 2), 0.4 * np.sin(ph + np.pi),
        0.6 + 0.5 * np.sin(ph + np.pi - 1),
    ], axis=1)
    return A


def test_symmetry_fills_a_long_gap():
    truth = _gait()
    angles = truth.copy()
    frozen = np.zeros((150, 4), dtype=bool)
    frozen[40:60, 0] = True  # left arm hidden for 20 frames (0.6 of a stride)
    angles[40:60, 0:2] = angles[39, 0:2]  # held while hidden
    counts = fill_hidden(angles, frozen, np.zeros(150, dtype=bool))
    assert counts == [21, 0, 0, 0]  # the 20 hidden frames and the re-acquired frame after them
    # exact symmetry: the contralateral arm half a period away reproduces it to 0.5 deg
    assert np.max(np.abs(np.degrees(angles - truth))) < 0.5


def test_spline_when_sides_differ_and_lost_frames_untouched():
    rng = np.random.default_rng(0)
    truth = _gait()
    truth[:, 4] = 0.05 * rng.standard_normal(150)  # right arm unrelated: no symmetry map fits
    angles = truth.copy()
    frozen = np.zeros((150, 4), dtype=bool)
    frozen[70:74, 0] = True
    angles[70:74, 0:2] = angles[69, 0:2]
    lost = np.zeros(150, dtype=bool)
    lost[:10] = True
    angles[:10] = np.nan
    fill_hidden(angles, frozen, lost)
    # a 4-frame gap in a smooth curve: the spline is within 1 deg
    assert np.max(np.abs(np.degrees(angles[70:74, 0] - truth[70:74, 0]))) < 1.0
    assert np.isnan(angles[:10]).all()


def _synthetic_run(seed):
    synthetic = pytest.importorskip("vid2gait.synthetic")
    series = synthetic.gait_angles("run", 150, rng=seed)
    return series.values.copy(), 2 * np.pi * series.meta["phase"]


def _hold(angles, frozen):
    """The tracker's view: a hidden limb keeps its last angles."""
    for t in range(1, len(angles)):
        for i, (j1, j2) in enumerate(((0, 1), (2, 3), (4, 5), (6, 7))):
            if frozen[t, i]:
                angles[t, [j1, j2]] = angles[t - 1, [j1, j2]]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_gait_phase_from_the_legs(seed):
    angles, truth = _synthetic_run(seed)
    phase = gait_phase(angles[:, [2, 3, 6, 7]])
    assert phase is not None
    err = phase - truth
    err -= err.mean()
    # stride rate varying by 4 %, leg amplitudes by 6 %: measured 0.008-0.013 rad RMS on the tracked runs
    assert np.sqrt(np.mean(err ** 2)) < 0.03


def test_gait_phase_rejects_a_non_gait():
    rng = np.random.default_rng(0)
    legs = np.cumsum(0.02 * rng.standard_normal((150, 4)), axis=0)  # random walk, no stride
    assert gait_phase(legs) is None
    assert gait_phase(np.zeros((150, 4))) is None


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_phase_bridge_of_a_run_arm_hidden_in_every_stride(seed):
    angles, _ = _synthetic_run(seed)
    truth = angles.copy()
    n = len(angles)
    # hide the left arm over its backward swing (shoulder below -5 deg), as behind the trunk
    frozen = np.zeros((n, 4), dtype=bool)
    frozen[:, 0] = np.degrees(truth[:, 0]) < -5.0
    frozen[:3, 0] = frozen[-3:, 0] = False
    hid = frozen[:, 0].copy()
    assert 0.4 < hid.mean() < 0.55
    _hold(angles, frozen)
    fill_hidden(angles, frozen, np.zeros(n, dtype=bool))
    err = np.degrees(angles[:, 0:2] - truth[:, 0:2])
    # amplitude and offset vary by 6 % and 1 deg from stride to stride (independently per joint), which
    # no bridge sees in the hidden frames: measured 1.05-1.33 / 0.41-0.94 deg RMS there (shoulder /
    # elbow; the contralateral arm shifted by a fixed lag: 2.7-5.8 / 1.1-1.3), 0.7-0.9 over all frames
    assert np.all(np.sqrt(np.mean(err[hid] ** 2, axis=0)) < 1.5)
    assert np.all(np.sqrt(np.mean(err ** 2, axis=0)) <= 1.0)  # issue 3's target, over all frames


def test_short_stretch_between_gaps_that_disagrees_is_bridged():
    angles, _ = _synthetic_run(3)
    truth = angles.copy()
    n = len(angles)
    frozen = np.zeros((n, 4), dtype=bool)
    frozen[:, 0] = np.degrees(truth[:, 0]) < -5.0
    frozen[:3, 0] = frozen[-3:, 0] = False
    gaps = np.flatnonzero(np.diff(frozen[:, 0].astype(int)) == 1) + 1  # gap starts
    s = int(gaps[2])
    frozen[s + 3:s + 5, 0] = False  # a 2-frame tracked stretch inside a gap, its elbow 6 deg off
    angles[s + 3:s + 5, 1] += np.radians(6.0)
    _hold(angles, frozen)
    fill_hidden(angles, frozen, np.zeros(n, dtype=bool))
    assert np.all(np.abs(np.degrees(angles[s + 3:s + 5, 1] - truth[s + 3:s + 5, 1])) < 1.5)


def test_unvalidated_gap_is_left_and_reacquired_frame_flagged():
    rng = np.random.default_rng(1)
    truth = _gait()
    truth[:, 4:6] = np.cumsum(0.03 * rng.standard_normal((150, 2)), axis=0)  # right arm: no gait, jittery
    truth[:, 0:2] = np.cumsum(0.03 * rng.standard_normal((150, 2)), axis=0)  # left arm: a random walk
    angles = truth.copy()
    frozen = np.zeros((150, 4), dtype=bool)
    frozen[60:80, 0] = True  # 20 frames: no bridge predicts a random walk that far
    angles[60:80, 0:2] = angles[59, 0:2]
    held = angles.copy()
    fill_hidden(angles, frozen, np.zeros(150, dtype=bool))
    # the gap keeps the held values (the tracker reports it unknown), and the re-acquired frame after
    # it is flagged as well
    assert np.array_equal(angles[60:80, 0:2], held[60:80, 0:2])
    assert frozen[60:81, 0].all() and not frozen[81:, 0].any() and not frozen[:60, 0].any()


def test_gap_at_the_end_of_a_run_is_not_extrapolated():
    angles, _ = _synthetic_run(2)
    n = len(angles)
    frozen = np.zeros((n, 4), dtype=bool)
    frozen[:, 0] = np.degrees(angles[:, 0]) < -5.0
    frozen[:3, 0] = False
    frozen[-9:-5, 0] = False
    frozen[-5:, 0] = True  # the run ends hidden for 5 frames (a quarter of a stride)
    _hold(angles, frozen)
    held = angles.copy()
    fill_hidden(angles, frozen, np.zeros(n, dtype=bool))
    # unbridged: before, it followed the template from the tracked side
    assert np.array_equal(angles[-5:, 0:2], held[-5:, 0:2])
    assert not np.array_equal(angles[:-5, 0:2], held[:-5, 0:2])  # the inner gaps are bridged


def test_glimpse_between_two_gaps_is_absorbed():
    # a tracked stretch of <= 2 frames between two gaps is flagged hidden (the gaps are bridged as one);
    # 3 frames stay tracked. (Measured: a run from automatic initialisation had one such frame 46 deg
    # off, and the far shoulder around it 18-39 deg off; absorbed, the arm is 2.4 deg RMSE over the clip.)
    from vid2gait.track.post._fill import _absorb_glimpses

    hid = np.zeros(30, dtype=bool)
    hid[5:10] = hid[11:13] = True  # one tracked frame (10) between two gaps
    hid[20:23] = hid[26:28] = True  # three tracked frames (23-25) between two gaps
    _absorb_glimpses(hid)
    assert hid[5:13].all()
    assert not hid[23:26].any() and hid[20:23].all() and hid[26:28].all()
    assert not hid[:5].any() and not hid[13:20].any()


def test_short_stretch_between_unknown_gaps_is_flagged():
    # Two gaps left unknown with three tracked frames between them: the first is flagged as re-acquired,
    # and the two left between unknown gaps are flagged too (a cluttered, noisy walk's far arm there was
    # 10 / 23 deg off; its far arm where reported 3.9 / 7.6 deg -> 0.45 / 0.96). Four tracked frames
    # leave three after the re-acquired one: kept. Bridged gaps do not count as unknown.
    from vid2gait.track.post._fill import _flag_reacquired

    hid = np.zeros(60, dtype=bool)
    hid[5:15] = hid[18:28] = True  # 3 tracked frames (15-17) between two unknown gaps
    hid[35:45] = hid[49:55] = True  # 4 tracked frames (45-48)
    bridged = np.zeros(60, dtype=bool)
    _flag_reacquired(hid, bridged)
    assert hid[5:28].all()
    assert hid[45] and not hid[46:49].any()
    assert hid[28] and not hid[29:35].any() and hid[55] and not hid[56:].any()
    hid = np.zeros(60, dtype=bool)
    hid[5:15] = hid[18:28] = True
    bridged = hid.copy()
    bridged[5:15] = False  # the first gap unknown, the second bridged
    _flag_reacquired(hid, bridged)
    assert hid[15] and not hid[16:18].any()
