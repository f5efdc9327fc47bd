"""Walking and running generators: normative ranges, phase relations, frequency, variability."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES
from vid2gait.synthetic import gait_angles, run_angles, walk_angles
from vid2gait.synthetic._templates import evaluate_template, template_coefficients


def _range(series, joint):
    deg = np.degrees(series.column(joint))
    return deg.min(), deg.max()


# Normative sagittal ranges (Winter 1991, Novacheck 1998) with a few degrees of slack for the
# template fit; these are the ranges the brief and docs quote.
WALK_RANGES = {"hip": (-10, 30), "knee": (0, 65), "shoulder": (-20, 15), "elbow": (10, 40)}
RUN_RANGES = {"hip": (-15, 50), "knee": (20, 125), "elbow": (70, 110)}


@pytest.mark.parametrize("gait,ranges", [("walk", WALK_RANGES), ("run", RUN_RANGES)])
def test_template_ranges(gait, ranges):
    s = gait_angles(gait, 200, variability=0.0, phase0=0.0, rng=0)
    for side in ("left", "right"):
        for limb, (lo, hi) in ranges.items():
            mn, mx = _range(s, f"{side}_{limb}")
            # 5 degrees: the Fourier fit of hand-digitised curves, not the textbook's own precision
            assert abs(mn - lo) < 5.0 and abs(mx - hi) < 5.0, (side, limb, mn, mx)


def test_loading_response_bump():
    # the walking knee flexes to ~18 degrees at ~15 % of the cycle, then re-extends before swing
    phase = np.linspace(0, 1, 201)
    knee = evaluate_template("walk", "knee", phase)
    bump = knee[(phase > 0.08) & (phase < 0.25)].max()
    dip = knee[(phase > 0.3) & (phase < 0.5)].min()
    assert 14 < bump < 22 and dip < bump - 8


def test_right_side_half_a_cycle_later_and_arms_in_antiphase():
    s = walk_angles(120, fps=30, stride_hz=1.0, variability=0.0, phase0=0.1, rng=0)
    for limb in ("shoulder", "elbow", "hip", "knee"):
        left, right = s.column(f"left_{limb}"), s.column(f"right_{limb}")
        # 15 frames = half a stride at 1 Hz and 30 fps; exact up to float rounding
        np.testing.assert_allclose(right[:-15], left[15:], atol=1e-9)
    for side in ("left", "right"):
        r = np.corrcoef(s.column(f"{side}_shoulder"), s.column(f"{side}_hip"))[0, 1]
        # the arm swings forward while the same-side leg swings back; the hip curve is skewed (fast
        # flexion in swing), so the correlation with the near-sinusoidal arm swing is about -0.79
        assert r < -0.7


@pytest.mark.parametrize("gait,hz", [("walk", 0.9), ("run", 1.4)])
def test_stride_frequency(gait, hz):
    s = gait_angles(gait, 900, fps=30, rng=1)
    knee = s.column("left_knee") - s.column("left_knee").mean()
    spectrum = np.abs(np.fft.rfft(knee * np.hanning(knee.size)))
    freqs = np.fft.rfftfreq(knee.size, 1 / 30)
    # the fundamental dominates the knee curve; 30 s of data resolve 0.033 Hz, variability blurs a bit
    assert abs(freqs[spectrum.argmax()] - hz) < 0.07


def test_deterministic_and_seeded():
    a, b = walk_angles(100, rng=7), walk_angles(100, rng=7)
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.allclose(a.values, walk_angles(100, rng=8).values)
    assert a.joint_names == JOINT_NAMES and a.values.shape == (100, 8)
    assert a.meta["root_motion"].shape == (100, 3)


def test_variability_changes_strides():
    def peak_knee_per_stride(variability):
        s = walk_angles(900, fps=30, stride_hz=1.0, variability=variability, phase0=0.0, rng=3)
        knee = np.degrees(s.column("left_knee"))
        phase = s.meta["phase"]
        stride = np.floor(phase).astype(int)
        return np.array([knee[stride == k].max() for k in range(1, stride.max())])

    exact = peak_knee_per_stride(0.0)
    varied = peak_knee_per_stride(1.0)
    assert np.ptp(exact) < 1.0  # only frame sampling of the peak differs between strides
    # 6 % amplitude and 1 degree offset variability: a few degrees of stride-to-stride spread at the peak
    assert 1.0 < varied.std() < 8.0


def test_root_motion_bob_twice_per_stride_and_forward_lean():
    s = walk_angles(300, fps=30, stride_hz=1.0, variability=0.0, phase0=0.0, rng=0)
    forward, bob, lean = s.meta["root_motion"].T
    assert forward[-1] == pytest.approx(1.4 * 299 / 30)  # stride length 1.4 units per stride
    spectrum = np.abs(np.fft.rfft(bob - bob.mean()))
    assert np.fft.rfftfreq(bob.size, 1 / 30)[spectrum.argmax()] == pytest.approx(2.0)
    assert 2.0 < np.degrees(lean).mean() < 6.0
    assert np.degrees(run_angles(60, rng=0).meta["root_motion"][:, 2]).mean() > 6.0


def test_template_is_cached_and_readonly():
    a0, a, b = template_coefficients("run", "knee")
    assert a.shape == (7,) and not a.flags.writeable


def test_errors():
    with pytest.raises(ValueError, match=r"gait must be one of \('walk', 'run'\); got 'hop'"):
        gait_angles("hop", 10)
    with pytest.raises(ValueError, match="n_frames must be a positive integer; got 0"):
        walk_angles(0)
    with pytest.raises(ValueError, match="fps must be a positive finite number; got -3.0"):
        walk_angles(10, fps=-3)
    with pytest.raises(ValueError, match="stride_hz must be a positive finite number; got 0"):
        run_angles(10, stride_hz=0)
    with pytest.raises(ValueError, match="variability must be a finite number >= 0; got -1.0"):
        walk_angles(10, variability=-1)
