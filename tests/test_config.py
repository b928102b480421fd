import dataclasses

import pytest

from motionduet_lite import config


@pytest.mark.parametrize("profile", config.PROFILE_NAMES)
def test_profiles_build_and_round_trip(profile, tmp_path):
    cfg = config.load(profile)
    assert cfg.profile == profile
    config.save(cfg, tmp_path / "c.json")
    assert config.from_json(tmp_path / "c.json") == cfg


def test_profiles_differ_where_they_should():
    smoke, lite = config.load("smoke"), config.load("lite")
    assert smoke.data.n_base < lite.data.n_base
    assert smoke.vae.steps < lite.vae.steps


def test_overrides_are_typed():
    cfg = config.load("lite", ["denoiser.d_model=64", "render.track_root=false", "render.views=east,west"])
    assert cfg.denoiser.d_model == 64 and cfg.render.track_root is False and cfg.render.views == ("east", "west")
    assert config.load("lite", {"data": {"n_base": 5}}).data.n_base == 5


@pytest.mark.parametrize("bad, msg", [
    (["denoiser.nope=1"], "unknown field"), (["nosection.x=1"], "unknown config section"),
    (["denoiser.d_model=abc"], "expected int"), (["d_model=3"], "section.field=value")])
def test_bad_overrides(bad, msg):
    with pytest.raises(ValueError, match=msg):
        config.load("lite", bad)


def test_unknown_profile():
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        config.load("huge")


def test_every_section_has_profiles():
    for f in dataclasses.fields(config.Config):
        if f.name != "profile":
            cls = config._section_types()[f.name]
            assert set(cls.PROFILES) <= set(config.PROFILE_NAMES), cls
