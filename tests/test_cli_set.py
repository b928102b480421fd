"""`--set` in every subcommand: repeatable, every override kept and checked; a bad one is a one-line error."""
import pytest

from motionduet_lite import cli

# (subcommand, the arguments it needs besides --set)
COMMANDS = [("reproduce", ["--profile", "smoke"]), ("train", ["baseline", "--profile", "smoke"]),
            ("encoders", ["all", "--profile", "smoke"]), ("render", ["--profile", "smoke"]),
            ("clean", ["--profile", "smoke"]), ("data", ["build", "--profile", "smoke"])]


@pytest.mark.parametrize("command, args", COMMANDS)
def test_set_accumulates(command, args):
    argv = [command, *args, "--set", "data.n_base=5", "--set", "render.n_frames=4", "vae.steps=3"]
    parsed = cli.build_parser(command).parse_args(argv)
    assert parsed.set == ["data.n_base=5", "render.n_frames=4", "vae.steps=3"]      # nothing dropped


@pytest.mark.parametrize("command, args", COMMANDS)
def test_a_bad_first_override_is_not_dropped(command, args, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    assert cli.main([command, *args, "--set", "nosuch.x=1", "--set", "data.n_base=5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nosuch" in err and err.startswith(f"motionduet-lite {command}: error:")
    assert not (tmp_path / "smoke" / "data").exists()                  # failed before any work


@pytest.mark.parametrize("argv, msg", [
    (["train", "baseline", "--profile", "smoke", "--threads", "0"], "--threads=0: expected >= 1"),
    (["render", "--profile", "smoke", "--limit", "-3"], "--limit=-3: expected >= 0"),
    (["render", "--profile", "smoke", "--workers", "0"], "--workers=0: expected >= 1"),
    (["encoders", "all", "--profile", "smoke", "--threads", "-1"], "--threads=-1: expected >= 0"),
    (["train", "nosuchrun", "--profile", "smoke"], "run 'nosuchrun': expected one of"),
    (["reproduce", "--profile", "smoke", "--set", "denoiser.dash_loss=foo"], "denoiser.dash_loss=foo"),
    (["train", "baseline", "--profile", "smoke", "--set", "denoiser.n_heads=3"], "must divide denoiser.d_model"),
])
def test_bad_options_are_one_line_errors_before_any_work(argv, msg, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1
    assert not (tmp_path / "smoke" / "data").exists()


def test_reproduce_checks_render_and_encoder_sizes_before_rendering(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    assert cli.main(["reproduce", "--profile", "smoke", "--set", "render.n_frames=4"]) == 2
    err = capsys.readouterr().err.strip()
    assert "video.num_frames=8 must equal render.n_frames=4" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "smoke" / "renders").exists() and not (tmp_path / "smoke" / "data").exists()
