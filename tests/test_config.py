import dataclasses
import json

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


# ---- every field checked up front, one line naming it -------------------------------------------------------
@pytest.mark.parametrize("bad, msg", [
    (["denoiser.n_heads=3"], "denoiser.n_heads=3: must divide denoiser.d_model=32"),
    (["vae.n_heads=3"], "vae.n_heads=3: must divide vae.d_model=32"),
    (["video.num_heads=3"], "video.num_heads=3: must divide video.hidden_size=32"),
    (["diffusion.train_steps=0"], "diffusion.train_steps=0: expected >= 1"),
    (["diffusion.sample_steps=2000"], "diffusion.sample_steps=2000: expected >= 1 and <= 1000"),
    (["render.n_frames=0"], "render.n_frames=0: expected >= 1"),
    (["vae.lr=1e9"], "vae.lr=1000000000.0: expected > 0 and <= 1.0"),
    (["denoiser.lr=0"], "denoiser.lr=0.0: expected > 0"),
    (["denoiser.dash_loss=foo"], "denoiser.dash_loss=foo: expected one of dash | token | infonce | none"),
    (["diffusion.prediction=x0"], "diffusion.prediction=x0: expected one of epsilon | sample"),
    (["render.backend=opengl"], "render.backend=opengl: expected one of egl | osmesa | xvfb"),
    (["denoiser.fusion=concat+nope"], "denoiser.fusion=concat+nope: expected one of none | concat"),
    (["guidance.omega=-0.5"], "guidance.omega=-0.5: expected >= 0"),
    (["guidance.p=1.5"], "guidance.p=1.5: expected >= 0 and <= 1"),
    (["data.n_base=2.5"], "data.n_base: expected int, got '2.5'"),
    (["data.max_frames=10"], "data.max_frames=10: expected >= 40"),
    (["vae.n_layers=4"], "vae.n_layers=4: expected an odd number"),
    (["denoiser.dash_layer=9"], "denoiser.dash_layer=9: expected >= 1 and <= 3"),
    (["render.views=east,up"], "render.views=east,up: expected a non-empty list of distinct names"),
    (["clean.rho=2"], "clean.rho=2.0: expected >= 0 and <= 1"),
    (["eval.mm_pairs=3"], "eval.mm_pairs=3: must be < eval.mm_repeats=3"),
    (["exp.sweep=dropout:big"], "exp.sweep=dropout:big: expected items kind:p"),
    (["exp.seeds=0"], "exp.seeds=0: expected distinct training seeds >= 1"),
    (["exp.workers=0"], "exp.workers=0: expected >= 1"),
    (["data.split=1,0,0"], "data.split=1.0,0.0,0.0: expected positive train / val / test shares that leave each set"),
    (["data.split=0.8,0.2,0"], "data.split=0.8,0.2,0.0: expected positive train / val / test shares"),
    (["data.split=0.999,0.0005,0.0005", "data.n_base=2"], "(with data.n_base=2: 2 / 0 / 0)"),
    (["data.split=0,1,1"], "data.split=0.0,1.0,1.0: expected positive train / val / test shares"),
    (["render.track_root=2"], "render.track_root: expected true/false, got '2'"),
    (["guidance.omega=nan"], "guidance.omega: expected a finite number"),
])
def test_bad_values_fail_at_load_with_one_line_naming_the_field(bad, msg):
    with pytest.raises(ValueError) as e:
        config.load("smoke", bad)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_every_problem_is_reported_not_only_the_first():
    with pytest.raises(ValueError) as e:
        config.load("smoke", ["vae.lr=1e9", "render.n_frames=0", "denoiser.dash_loss=foo"])
    for field in ("vae.lr", "render.n_frames", "denoiser.dash_loss"):
        assert field in str(e.value)


def test_saved_sections_are_checked_on_load(tmp_path):
    cfg = config.load("smoke")
    d = cfg.to_dict()
    d["guidance"]["omega"] = "big"
    (tmp_path / "c.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"c\.json: guidance\.omega: expected float, got 'big'"):
        config.from_json(tmp_path / "c.json")
    d = cfg.to_dict()
    d["denoiser"]["n_heads"] = 3
    (tmp_path / "c.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"c\.json: denoiser\.n_heads=3: must divide"):
        config.from_json(tmp_path / "c.json")
    d = cfg.to_dict()
    d["vae"]["steps"] = 2.5
    (tmp_path / "c.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="vae.steps: expected int, got 2.5"):
        config.from_json(tmp_path / "c.json")
    # one section alone (a pipeline's config.json holds a few), named by its file
    assert config.section_from_dict("guidance", {"omega": 2.0}).omega == 2.0
    with pytest.raises(ValueError, match=r"w/config\.json: guidance\.mode=loud: expected one of auto"):
        config.section_from_dict("guidance", {"mode": "loud"}, where="w/config.json")
    with pytest.raises(ValueError, match="unknown field"):
        config.section_from_dict("vae", {"width": 3})


def test_resolve_takes_a_config_or_a_profile():
    cfg = config.load("smoke", ["data.n_base=5"])
    assert config.resolve(cfg) is cfg
    assert config.resolve("smoke", ["data.n_base=5"]) == cfg
    more = config.resolve(cfg, ["render.n_frames=4"])
    assert more.data.n_base == 5 and more.render.n_frames == 4 and cfg.render.n_frames == 8
    with pytest.raises(ValueError, match="render.n_frames=0"):
        config.with_overrides(cfg, ["render.n_frames=0"])
    assert config.section_hash(cfg, "data") != config.section_hash(config.load("smoke"), "data")
    assert config.section_hash(cfg, "render") == config.section_hash(config.load("smoke"), "render")


def test_rules_between_sections():
    with pytest.raises(ValueError, match="eval.unit_length=4: must divide data.unit_length=2"):
        config.load("smoke", ["data.unit_length=2"])
    assert config.load("smoke", ["data.unit_length=8"]).data.unit_length == 8


def test_validation_lives_in_config_checks_and_config_keeps_its_names():
    """config.py holds the profiles; config_checks.py the rules (config re-exports check_section, check)."""
    from motionduet_lite import config_checks
    assert config.check_section is config_checks.check_section and config.check is config_checks.check
    assert config.FUSION_NAMES is config_checks.FUSION_NAMES
    assert not hasattr(config, "ADDED_FIELDS") and not hasattr(config.VAEConfig, "HASH_NEUTRAL")


def test_fusion_names_have_one_definition():
    """models.fusion builds its registry in config_checks.FUSION_NAMES' order: one list of names, torch-free."""
    from motionduet_lite import config_checks
    from motionduet_lite.models.fusion import FUSIONS
    assert tuple(FUSIONS) == config_checks.FUSION_NAMES


def test_split_sizes_follow_the_builder():
    """config_checks.split_sizes counts what synth.build.split_ids makes."""
    from motionduet_lite import config_checks
    from motionduet_lite.synth.build import split_ids
    for n, split in ((24, (0.8, 0.05, 0.15)), (2000, (0.8, 0.05, 0.15)), (3, (0.9, 0.05, 0.05)), (7, (1, 1, 1))):
        got = split_ids(n, split, 0)
        assert config_checks.split_sizes(n, split) == (len(got["train"]), len(got["val"]), len(got["test"]))


def test_a_data_root_is_not_split_by_n_base():
    """With data.root (a HumanML3D folder) the split lists come from the folder: only the shares are checked."""
    assert config.load("smoke", ["data.root=/some/folder", "data.n_base=1"]).data.n_base == 1


def test_the_paper_profile_trains_one_model_per_row_as_the_paper():
    assert config.load("paper").exp.seeds == () and config.load("lite").exp.seeds
