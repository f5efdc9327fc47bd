"""The pipeline's modelling step: which joints are modelled, and syntheses that start from a random
stretch of the tracked gait (issue 15, item 8), not in phase with the clip."""

from __future__ import annotations

import numpy as np

from vid2gait.pipeline._modelling import fit_and_simulate, model_input, random_start
from vid2gait.synthetic import walk_angles


def test_syntheses_start_from_a_random_tracked_stretch():
    walk = walk_angles(150, rng=0)
    v = walk.values.copy()
    v[1:, 4] = np.nan  # right shoulder seen only in the first frame: left out, empty in the synthesis
    inp = model_input(walk.with_values(v), np.zeros(150, dtype=bool), "walk")
    assert "right_shoulder" not in inp.fit_on.joint_names and "right_shoulder" in inp.joint_names
    starts = set()
    for kind in ("ar-gauss", "lds"):
        fit = fit_and_simulate(kind, inp, 150, fit_seed=1, sim_seed=7)
        k = len(fit.model.initial_)
        assert fit.start_frame is not None and 0 < fit.start_frame <= 150 - k
        starts.add(fit.start_frame)
        # the synthesis begins with the chosen tracked frames (exactly), and the hidden joint stays empty
        synth = fit.synth.select(inp.fit_on.joint_names).values
        np.testing.assert_array_equal(synth[:k], inp.fit_on.values[fit.start_frame:fit.start_frame + k])
        assert np.isnan(fit.synth.column("right_shoulder")).all()
        again = fit_and_simulate(kind, inp, 150, fit_seed=1, sim_seed=7)
        assert again.start_frame == fit.start_frame  # the same seed, the same start
    # other seeds start elsewhere: over 20 seeds at least 10 different starts among 140 possible
    model = fit_and_simulate("ar-gauss", inp, 20, fit_seed=1, sim_seed=0).model
    assert len({random_start(model, inp.fit_on, s) for s in range(20)}) >= 10
