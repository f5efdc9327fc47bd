"""GaitClassifier and the baseline on simulated systems with known, distinct A matrices (different
lengths and frame rates, unobserved joints) and on the CMU mocap fixtures; bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from vid2gait.errors import NotFittedError, SequenceTooShortError
from vid2gait.mocap import load_mocap
from vid2gait.recognize import BaselineClassifier, GaitClassifier, gait_features, martin_distance
from vid2gait.series import AngleSeries

JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"
#: Each class: two damped oscillators (Hz); the continuous-time system is sampled at any frame rate.
CLASS_HZ = {"slow": (1.0, 2.0), "fast": (1.3, 2.6), "odd": (1.0, 3.0)}


def simulate(label: str, n_frames: int, fps: float, rng: np.random.Generator) -> AngleSeries:
    """x' = F x + noise with F block-diagonal damped rotations, y = C x (C shared by every class)."""
    blocks = []
    for hz in CLASS_HZ[label]:
        w = 2 * np.pi * hz
        blocks.append(np.array([[-0.3, -w], [w, -0.3]]))
    f = np.block([[blocks[0], np.zeros((2, 2))], [np.zeros((2, 2)), blocks[1]]])
    a = expm(f / fps)
    c = np.random.default_rng(99).normal(size=(4, 4)) * 0.2
    x = np.zeros(4)
    out = np.empty((n_frames, 4))
    scale = np.sqrt(1.0 / fps)
    for t in range(n_frames + 50):
        x = a @ x + scale * rng.laplace(size=4)
        if t >= 50:
            out[t - 50] = c @ x
    return AngleSeries(out, fps=fps, joint_names=JOINTS)


def dataset(n_per_class: int, rng: np.random.Generator, *, mixed: bool) -> tuple[list, list]:
    series, labels = [], []
    for label in CLASS_HZ:
        for i in range(n_per_class):
            fps = 60.0 if (mixed and i % 2) else 30.0
            seconds = float(rng.uniform(7, 13)) if mixed else 10.0
            series.append(simulate(label, int(seconds * fps), fps, rng))
            labels.append(label)
    return series, labels


def test_simulated_systems_are_told_apart_across_lengths_and_frame_rates() -> None:
    rng = np.random.default_rng(0)
    train, y_train = dataset(3, rng, mixed=False)
    test, y_test = dataset(6, rng, mixed=True)
    # the subspace LDS of the true state dimension (4)
    clf = GaitClassifier("lds", "martin", model_params={"order": 4}).fit(train, y_train)
    # measured 18/18 (the default AR(3): 16/18)
    assert clf.score(test, y_test) >= 17 / 18
    proba = clf.predict_proba(test[:4])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    dist, idx = clf.kneighbors(test[:2], 3)
    assert dist.shape == idx.shape == (2, 3) and np.all(np.diff(dist, axis=1) >= 0)
    d = clf.distance_matrix()
    np.testing.assert_allclose(d, d.T, atol=1e-12)
    within = [d[i, j] for i in range(9) for j in range(9) if i != j and y_train[i] == y_train[j]]
    between = [d[i, j] for i in range(9) for j in range(9) if y_train[i] != y_train[j]]
    assert max(within) < min(between)  # medians: 0.19 of each other


def test_a_probe_with_an_unobserved_joint_is_compared_on_the_rest() -> None:
    rng = np.random.default_rng(1)
    train, y_train = dataset(2, rng, mixed=False)
    clf = GaitClassifier(distance="binet-cauchy", k=1).fit(train, y_train)
    probes, y_probe = dataset(2, rng, mixed=False)
    hidden = []
    for s in probes:
        v = s.values.copy()
        v[:, 1] = np.nan  # the left knee never seen
        v[40:45, 0] = np.nan  # and a short gap in the left hip
        hidden.append(s.with_values(v))
    assert clf.score(hidden, y_probe) >= 5 / 6  # measured 6/6


@pytest.mark.slow
def test_input_distance_tells_inputs_apart_where_the_dynamics_cannot() -> None:
    # one A for every class; the input is Laplace, Gaussian or skewed (centred exponential)
    draws = {"laplace": lambda r, n: r.laplace(size=n) / np.sqrt(2), "gauss": lambda r, n: r.normal(size=n),
             "skewed": lambda r, n: r.exponential(size=n) - 1.0}
    rng = np.random.default_rng(2)

    def series(label: str) -> AngleSeries:
        a = np.array([[1.6, -0.8], [1.0, 0.0]])  # AR(2) of one joint pair, radius 0.89
        x, out = np.zeros(2), np.empty((300, 2))
        for t in range(300):
            x = a @ x + np.array([draws[label](rng, 1)[0], 0.0])
            out[t] = [x[0], 0.5 * x[0] + draws[label](rng, 1)[0]]
        return AngleSeries(out, fps=30.0, joint_names=("left_knee", "right_knee"))

    train = [series(label) for label in draws for _ in range(2)]
    y = [label for label in draws for _ in range(2)]
    # one ICA run per fit (the default four cost seconds each on 2 shared cores)
    clf = GaitClassifier(distance="input", model_params={"order": 2, "ica_restarts": 1}).fit(train, y)
    assert clf.models_[0].input == "ica"
    probes = [series(label) for label in draws for _ in range(2)]
    assert clf.score(probes, y) >= 5 / 6  # measured 6/6


def test_baseline_features_and_classifier() -> None:
    rng = np.random.default_rng(3)
    train, y_train = dataset(3, rng, mixed=False)
    test, y_test = dataset(3, rng, mixed=True)
    f = gait_features(train[0])
    assert f.shape == (4 * 12,)
    # the spectral shares of each joint sum to at most 1 (power below 0.25 Hz or above 6 Hz is left out)
    assert np.all(f[4 * 5:].reshape(7, 4).sum(axis=0) <= 1 + 1e-12)
    base = BaselineClassifier("logistic").fit(train, y_train)
    assert base.score(test, y_test) >= 6 / 9  # the spectra separate the stride frequencies (measured 9/9)
    assert base.predict_proba(test).shape == (9, 3)


def test_cmu_walk_in_two_formats_is_nearer_than_a_run() -> None:
    amc = load_mocap(FIXTURES / "subject16" / "16_15.amc")
    bvh = load_mocap(FIXTURES / "subject16" / "16_15.bvh")
    run = load_mocap(FIXTURES / "subject09" / "09_06.amc")
    clf = GaitClassifier(distance="martin")
    m_amc, m_bvh, m_run = clf.fit_models([amc, bvh, run])
    assert martin_distance(m_amc, m_bvh) < 0.2 * martin_distance(m_amc, m_run)  # measured 0.06
    gallery = [amc.crop(0, 60), amc.crop(58, 118), run]
    clf.fit(gallery, ["walk", "walk", "run"])
    assert list(clf.predict([bvh])) == ["walk"]


def test_bad_input_is_named() -> None:
    rng = np.random.default_rng(4)
    train, y_train = dataset(1, rng, mixed=False)
    with pytest.raises(ValueError, match="at least two classes.*all 3 labels are 'x'"):
        GaitClassifier().fit(train, ["x", "x", "x"])
    with pytest.raises(ValueError, match="3 series, 2 labels"):
        GaitClassifier().fit(train, ["a", "b"])
    with pytest.raises(ValueError, match="distance must be one of"):
        GaitClassifier(distance="euclid").fit(train, y_train)
    short = train[0].crop(0, 8)
    with pytest.raises(SequenceTooShortError, match="series 1: .*needs at least 16 frames; got 8"):
        GaitClassifier().fit([train[0], short], ["a", "b"])
    with pytest.raises(NotFittedError, match="not fitted"):
        GaitClassifier().predict(train)
    clf = GaitClassifier().fit(train, y_train)
    with pytest.raises(ValueError, match="n_neighbors must be in 1..3"):
        clf.kneighbors(train, 4)
