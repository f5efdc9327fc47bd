"""The one model registry: ``--model`` names make the right classes, and ``load`` finds each class."""

from __future__ import annotations

import pytest

from vid2gait.errors import ModelFormatError
from vid2gait.models import MODEL_KINDS, ARModel, ParticleLDS, SubspaceLDS, load, make_model
from vid2gait.models._registry import file_kinds, model_class


def test_kinds_make_their_classes_with_fixed_and_default_keywords():
    ar = make_model("ar-ica", order=3)
    assert isinstance(ar, ARModel) and ar.input == "ica" and ar.order == 3 and ar.max_order == 8
    assert make_model("ar-gauss").order == "auto"  # GAIT_AR's default
    assert isinstance(make_model("lds"), SubspaceLDS) and make_model("lds-ica").input == "ica"
    particle = make_model("particle", order=2)  # the one keyword every kind takes, renamed
    assert isinstance(particle, ParticleLDS) and particle.n_states == 2
    with pytest.raises(TypeError, match=r"fixes \['input'\]"):
        MODEL_KINDS["ar-ica"](input="gaussian")
    with pytest.raises(ValueError, match="unknown model kind 'nope'; known kinds"):
        make_model("nope")


def test_load_reads_every_registered_class_and_names_the_known_kinds(tmp_path):
    assert file_kinds() == ["ar", "ar-ml", "dynica", "lds", "particle", "phase-ar", "phase-osc"]
    assert all(model_class(k.cls.kind) is k.cls for k in MODEL_KINDS.values())
    d = tmp_path / "m"
    d.mkdir()
    (d / "model.json").write_text('{"kind": "spline", "format_version": 1}')
    with pytest.raises(ModelFormatError,
                       match=r"unknown kind 'spline'; known kinds: \['ar', 'ar-ml', 'dynica'"):
        load(d)
