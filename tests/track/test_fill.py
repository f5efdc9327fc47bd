"""Bridging hidden limbs: gait symmetry, then spline."""

from __future__ import annotations

import numpy as np

from vid2gait.track._fill import fill_hidden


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
    assert counts == [20, 0, 0, 0]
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
