"""The two-sample measure with a floor (issue 17), on simulated gaits whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait import AngleSeries
from vid2gait.errors import SequenceTooShortError
from vid2gait.evaluate import fidelity_auc, gait_distances, leaves_range, synthesis_fidelity
from vid2gait.evaluate._synthesis_fidelity import floor_pieces, held_out_plan, min_frames
from vid2gait.evaluate._two_sample import block_starts
from vid2gait.models._base import GaitModel

NAMES = ["right_shoulder", "right_elbow", "right_hip", "right_knee"]
LAGS = (0.0, 1.2, 2.5, 0.6)
#: Trees of the forest in these tests: half the default, AUCs within the spread over seeds.
TREES = 30


def gait_process(n: int, seed, *, hz: float = 1.0, lags=LAGS, fps: float = 30.0) -> AngleSeries:
    """A stationary gait of 4 joints: a fundamental and its harmonic with fixed phase lags per joint,
    phase diffusion (0.03 rad per frame) and AR(1) noise (0.5 per frame) of 1.7 degrees: every
    dependence is shorter than a window, so two stretches of it differ by chance only."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi) + np.cumsum(2 * np.pi * hz / fps + 0.03 * rng.standard_normal(n))
    base = np.array([0.35, 0.5, 0.3, 0.6])
    arg = phi[:, None] + np.asarray(lags)
    v = base * np.sin(arg) + 0.3 * base * np.sin(2 * arg)
    e, noise = np.zeros(4), np.empty((n, 4))
    for t in range(n):
        e = 0.5 * e + 0.03 * rng.standard_normal(4)
        noise[t] = e
    return AngleSeries(values=v + noise, fps=fps, joint_names=NAMES)


class TrueProcess(GaitModel):
    """A "model" that ignores its data and simulates :func:`gait_process` (the right answer, or a
    known wrong one)."""

    kind = "true-process"

    def __init__(self, hz: float = 1.0, lags=LAGS) -> None:
        self.hz, self.lags = hz, lags

    def fit(self, series, rng=None):
        self.A_ = np.eye(1)
        return self

    def simulate(self, n_frames, *, rng=None):
        return gait_process(n_frames, rng, hz=self.hz, lags=self.lags)


def _old_folds(n_frames: int, w: int, n_blocks: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The folds fidelity_auc used before issue 17 (blocks without a gap, hop w // 4, blocks shuffled
    into stratified group folds), as (window starts scored, window starts trained on) of one series
    of the real side against a synthesized one of the same length."""
    from sklearn.model_selection import StratifiedGroupKFold

    edges = np.linspace(0, n_frames, n_blocks + 1).astype(int)
    starts, groups = [], []
    for side in (0, 1):
        for b in range(n_blocks):
            for s in range(edges[b], edges[b + 1] - w + 1, max(1, w // 4)):
                starts.append(s)
                groups.append(side * 1000 + b)
    starts_a, groups_a = np.array(starts), np.array(groups)
    y = (groups_a < 1000).astype(int)
    cv = StratifiedGroupKFold(n_splits=n_blocks, shuffle=True, random_state=seed)
    real = np.flatnonzero(y == 1)
    return [(starts_a[np.intersect1d(te, real)], starts_a[np.intersect1d(tr, real)])
            for tr, te in cv.split(starts_a[:, None], y, groups_a)]


def _new_folds(n_frames: int, w: int, n_blocks: int) -> list[tuple[np.ndarray, np.ndarray]]:
    starts, blocks = block_starts(n_frames, window=w, n_blocks=n_blocks, gap=w, hop=w // 2)
    return [(starts[blocks == k], starts[blocks != k]) for k in range(n_blocks)]


def _scored_beside_a_neighbour(folds, w: int) -> bool:
    """Whether some scored window lies within one window (``< w`` frames between them) of a window
    its fold's classifier was trained on, in the same series."""
    for test, train in folds:
        if test.size and train.size:
            d = np.abs(test[:, None] - train[None, :]) - w  # frames between the two windows
            if (d < w).any():
                return True
    return False


def test_no_window_is_scored_beside_a_neighbour_it_was_trained_on():
    """The leak the issue names: the old folds score windows whose neighbour (touching, 0 frames
    between them) was in the training set; the new ones leave a window between every pair."""
    w = 10
    for n in (300, 900):
        assert _scored_beside_a_neighbour(_old_folds(n, w, 5, seed=0), w)
        assert not _scored_beside_a_neighbour(_new_folds(n, w, 5), w)


@pytest.mark.slow
def test_real_against_real_of_one_stationary_process_is_near_half():
    # 6 pairs of 20-s stretches, 10-frame windows: mean AUC 0.5 within 0.08, each within 0.2
    aucs = [fidelity_auc(gait_process(600, 2 * s), gait_process(600, 2 * s + 1), window_s=1 / 3, rng=s,
                         n_trees=TREES) for s in range(6)]
    assert abs(np.mean(aucs) - 0.5) < 0.08
    assert np.all(np.abs(np.asarray(aucs) - 0.5) < 0.2)


def test_a_clearly_different_process_is_near_one():
    # 1.3 Hz against 1 Hz (same joints, shapes and noise): told apart, AUC above 0.9
    for s in range(2):
        auc = fidelity_auc(gait_process(600, 2 * s), gait_process(600, 2 * s + 1, hz=1.3), window_s=1 / 3,
                           rng=s, n_trees=TREES)
        assert auc > 0.9


@pytest.mark.slow
def test_synthesis_fidelity_floor_and_difference():
    series = gait_process(900, 3)
    right = synthesis_fidelity(TrueProcess(), series, rng=0, n_trees=TREES, n_boot=200)
    # the true process: AUC at its floor (difference within 0.15, the interval holds 0)
    assert abs(right.difference) < 0.15
    assert right.interval[0] < 0 < right.interval[1]
    assert right.n_held == 300 and right.n_train == 600 and right.out_of_range == 0
    # the floor's sample is shaped like the syntheses': 2 pieces of the training part, 2 syntheses
    assert right.n_synth == 2 and right.windows["synth"] == right.windows["train"]
    # a knee one radian later in the cycle: told apart beyond the floor, explained by the phase
    late_knee = (*LAGS[:3], LAGS[3] + 1.0)
    wrong = synthesis_fidelity(TrueProcess(lags=late_knee), series, rng=0, n_trees=TREES, n_boot=200)
    assert wrong.auc > 0.85 and wrong.difference > 0.3 and wrong.interval[0] > 0
    pairs = wrong.distances["phase_pairs"]
    err = np.abs(np.subtract(wrong.distances["phase_other_deg"], wrong.distances["phase_real_deg"]))
    hip_knee = pairs.index(("right_hip", "right_knee"))
    assert err[hip_knee] == pytest.approx(57.3, abs=10)  # the one radian moved
    assert np.delete(err, hip_knee).max() < 10
    assert wrong.distances["stride_rel_error"] < 0.05  # the stride is the same


def test_floor_pieces_match_the_held_out_length_with_a_gap():
    # 600 training frames, 300 held out, 10-frame gap: 2 pieces of 295 frames (590 + the gap)
    assert floor_pieces(600, 300, 10) == (2, 295)
    assert floor_pieces(130, 65, 10) == (2, 60)  # the 195-frame Bandai Namco walk
    assert floor_pieces(100, 300, 10) == (1, 100)  # a training part shorter than the held-out one


def test_gait_distances_measure_known_changes():
    real = gait_process(600, 0)
    fast = gait_process(600, 1, hz=1.2)
    d = gait_distances(real, [fast])
    assert d["stride_rel_error"] == pytest.approx(0.2, abs=0.03)
    big = real.with_values(real.values * 2)
    d = gait_distances(real, [big])
    np.testing.assert_allclose(d["amplitude_ratio"], 2.0, rtol=1e-9)
    assert d["phase_error_deg"] < 1e-6 and d["spectrum_distance"] < 1e-9
    assert not leaves_range(real, real)
    assert leaves_range(real, real.with_values(real.values + np.radians(50)))


def test_too_short_series_name_the_numbers():
    with pytest.raises(SequenceTooShortError, match=r"needs 60 held-out frames .* at least 120 frames"):
        synthesis_fidelity(TrueProcess(), gait_process(119, 0), n_trees=5, n_boot=5)
    with pytest.raises(SequenceTooShortError, match=r"at least 180 frames"):  # no widening asked
        synthesis_fidelity(TrueProcess(), gait_process(150, 0), max_holdout=0.2, n_trees=5, n_boot=5)
    with pytest.raises(SequenceTooShortError, match="needs at least 3 blocks of windows"):
        fidelity_auc(gait_process(40, 0), gait_process(600, 1), window_s=1 / 3)


def test_held_out_plan_widens_a_short_series_to_two_blocks():
    # 6 s and more: the last third in 3 blocks, as before; 4-6 s: 60 frames in 2 blocks, pieces exact
    assert min_frames(30.0) == 120
    assert held_out_plan(180, 10) == (60, 3, False)
    assert held_out_plan(300, 10) == (100, 3, False)
    assert held_out_plan(177, 10) == (60, 2, True)  # its last third: 59 frames
    assert held_out_plan(120, 10) == (60, 2, True)
    assert floor_pieces(90, 60, 10, exact=True) == (1, 60)
    assert floor_pieces(130, 60, 10, exact=True) == (2, 60)


@pytest.mark.slow
def test_short_series_measure_floor_near_half_and_a_changed_stride_detected():
    # 8 series of 5 s (150 frames; a run's stride, 1.4 Hz): 60 held-out frames in 2 blocks against
    # one 60-frame piece of the training part (the floor) or one synthesis. Measured (12 series):
    # floor 0.48 +- 0.06, the true process's difference +0.03 +- 0.08, a stride 30 % faster +0.33.
    hz, floors, right, fast = 1.4, [], [], []
    for s in range(8):
        series = gait_process(150, 100 + s, hz=hz)
        r = synthesis_fidelity(TrueProcess(hz=hz), series, rng=s, n_trees=TREES, n_boot=20)
        f = synthesis_fidelity(TrueProcess(hz=1.3 * hz), series, rng=s, n_trees=TREES, n_boot=20)
        assert (r.n_held, r.n_train, r.n_synth, r.windows["blocks"]) == (60, 90, 1, 2)
        assert r.windows["held"] == r.windows["synth"] == r.windows["train"]  # one shape
        floors.append(r.floor)
        right.append(r.difference)
        fast.append(f.difference)
    assert abs(np.mean(floors) - 0.5) < 0.1
    assert abs(np.mean(right)) < 0.1
    assert np.mean(fast) > 0.15 and np.mean(fast) > np.mean(right) + 0.15
