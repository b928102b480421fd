"""Tampered weights: a pipeline folder or a training checkpoint that was truncated, edited or mixed up stops
with one line naming the file and the field, before any model runs, and leaves the files as they were."""
import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file
from torch import nn

from motionduet_lite import config
from motionduet_lite import train as T
from motionduet_lite.pipeline import MotionDuetPipeline
from motionduet_lite.weights import WeightsError


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("pipe") / "p"
    MotionDuetPipeline.from_config(config.load("smoke")).save_pretrained(folder)
    return folder


def _copy(saved, tmp_path, name="p"):
    dst = tmp_path / name
    dst.mkdir()
    for f in saved.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


def _edit_json(path, fn):
    d = json.loads(path.read_text())
    fn(d)
    path.write_text(json.dumps(d))


def _snapshot(folder):
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir())}


def _one_line(e):
    msg = str(e.value)
    assert "\n" not in msg, msg
    return msg


def _rm(d, *keys):
    for k in keys[:-1]:
        d = d[k]
    del d[keys[-1]]


def _shrink(path, name):
    state = load_file(str(path))
    state[name] = state[name][..., :-1].contiguous()
    save_file(state, str(path))


def _drop(path, name):
    state = load_file(str(path))
    del state[name]
    save_file(state, str(path))


def _poison(path, name):
    state = load_file(str(path))
    state[name] = state[name].clone()
    state[name].view(-1)[0] = float("nan")
    save_file(state, str(path))


CASES = [
    ("truncated vae", lambda p: (p / "vae.safetensors").write_bytes((p / "vae.safetensors").read_bytes()[:500]),
     r"vae\.safetensors: not a readable safetensors file .*truncated"),
    ("garbage stats", lambda p: (p / "stats.safetensors").write_bytes(b"not weights"),
     r"stats\.safetensors: not a readable safetensors file"),
    ("omega big", lambda p: _edit_json(p / "config.json", lambda d: d["guidance"].update(omega="big")),
     r"config\.json: .*omega.*'big'"),          # the wording is config.py's own check
    ("layers a string", lambda p: _edit_json(p / "config.json", lambda d: d["vae"].update(n_layers="three")),
     r"config\.json: .*n_layers.*'three'"),
    ("unknown field", lambda p: _edit_json(p / "config.json", lambda d: d["denoiser"].update(widht=3)),
     r"config\.json: .*widht"),
    ("missing section", lambda p: _edit_json(p / "config.json", lambda d: _rm(d, "denoiser")),
     r"config\.json: missing field 'denoiser'"),
    ("section not an object", lambda p: _edit_json(p / "config.json", lambda d: d.update(text=3)),
     r"config\.json: field 'text' must be an object, got 3"),
    ("format version", lambda p: _edit_json(p / "config.json", lambda d: d.update(format_version=9)),
     r"weights format 9, newer than this package reads \(2\)"),
    ("format version not a number", lambda p: _edit_json(p / "config.json", lambda d: d.update(format_version="2")),
     r"config\.json: field 'format_version' is '2', expected 2"),
    ("a field missing", lambda p: _edit_json(p / "config.json", lambda d: d["vae"].pop("finetune_balance")),
     r"config\.json: section 'vae' lacks field\(s\) 'finetune_balance'"),
    ("bad profile", lambda p: _edit_json(p / "config.json", lambda d: d.update(profile="huge")),
     r"config\.json: field 'profile' is 'huge'"),
    ("max_frames", lambda p: _edit_json(p / "config.json", lambda d: d.update(max_frames="196")),
     r"config\.json: field 'max_frames' must be an integer, got '196'"),
    ("not json", lambda p: (p / "config.json").write_text("{\"vae\": "),
     r"config\.json is not valid JSON"),
    ("config no longer builds", lambda p: _edit_json(p / "config.json", lambda d: d["denoiser"].update(dash_layer=99)),
     r"config\.json: .*dash_layer"),
    ("heads do not divide the width", lambda p: _edit_json(p / "config.json", lambda d: d["denoiser"].update(n_heads=3)),
     r"config\.json: .*n_heads"),                              # config.py's own range and cross-field checks
    ("negative omega", lambda p: _edit_json(p / "config.json", lambda d: d["guidance"].update(omega=-1.0)),
     r"config\.json: .*omega"),
    ("unknown fusion", lambda p: _edit_json(p / "config.json", lambda d: d["denoiser"].update(fusion="magic")),
     r"config\.json: .*fusion.*magic"),
    ("missing tensor", lambda p: _drop(p / "denoiser.safetensors", "latent_in.weight"),
     r"denoiser\.safetensors: missing tensor\(s\) 'latent_in\.weight'"),
    ("shape mismatch", lambda p: _shrink(p / "vae.safetensors", "embed.weight"),
     r"vae\.safetensors: tensor 'embed\.weight' has shape \(32, 262\), the model built from the saved config "
     r"\(vae section\) expects \(32, 263\)"),
    ("width edited in the json", lambda p: _edit_json(p / "config.json", lambda d: d["vae"].update(d_model=48)),
     r"vae\.safetensors: tensor '.*' has shape .*expects"),
    ("NaN weights", lambda p: _poison(p / "denoiser.safetensors", "latent_in.weight"),
     r"denoiser\.safetensors: tensor 'latent_in\.weight' contains NaN"),
    ("zero std", lambda p: save_file({"mean": torch.zeros(263), "std": torch.zeros(263)}, str(p / "stats.safetensors")),
     r"stats\.safetensors: tensor 'std' has zero or negative entries"),
    ("stats shape", lambda p: save_file({"mean": torch.zeros(262), "std": torch.ones(263)}, str(p / "stats.safetensors")),
     r"stats\.safetensors: tensor 'mean' has shape \(262,\)"),
    ("missing file", lambda p: (p / "denoiser.safetensors").unlink(),
     r"denoiser\.safetensors: missing"),
]


@pytest.mark.parametrize("name,tamper,message", CASES, ids=[c[0] for c in CASES])
def test_tampered_pipeline_folder(saved, tmp_path, name, tamper, message):
    folder = _copy(saved, tmp_path)
    tamper(folder)
    before = _snapshot(folder)
    with pytest.raises((WeightsError, FileNotFoundError), match=message) as e:
        MotionDuetPipeline.from_pretrained(folder)
    assert str(folder) in _one_line(e)                            # names the file
    assert _snapshot(folder) == before                            # reading changed nothing


def test_tampered_folder_through_the_cli(saved, tmp_path, capsys):
    from motionduet_lite import cli
    folder = _copy(saved, tmp_path)
    _edit_json(folder / "config.json", lambda d: d["guidance"].update(omega="big"))
    out = tmp_path / "m.npz"
    rc = cli.main(["generate", "--weights", str(folder), "--text", "walk", "--length", "8", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert f"{folder}/config.json: " in err and "omega" in err and "'big'" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["p"]


# ---- train.py checkpoints ---------------------------------------------------------------------------------
def _model():
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(4, 8), nn.ReLU(), nn.Linear(8, 1))


def _loss(model):
    def step_loss(step):
        g = torch.Generator().manual_seed(step)
        x = torch.randn(8, 4, generator=g)
        return ((model(x) - x.sum(-1, keepdim=True)) ** 2).mean()
    return step_loss


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ck") / "ckpt"
    m = _model()
    T.train(m, _loss(m), steps=6, lr=1e-2, ckpt_dir=folder, config=config.load("smoke").vae, save_every=3,
            progress=False)
    return folder


def _copy_ckpt(ckpt, tmp_path):
    return _copy(ckpt, tmp_path, "ckpt")


def _opt_shape(path):
    state = load_file(str(path))
    key = next(k for k in state if k.endswith("exp_avg"))
    state[key] = torch.zeros(3, 3)
    save_file(state, str(path))


CKPT_CASES = [
    ("truncated model", lambda p: (p / "model.safetensors").write_bytes((p / "model.safetensors").read_bytes()[:100]),
     r"model\.safetensors: not a readable safetensors file"),
    ("model shape", lambda p: _shrink(p / "model.safetensors", "0.weight"),
     r"model\.safetensors: tensor '0\.weight' has shape \(8, 3\).*expects \(8, 4\)"),
    ("missing model tensor", lambda p: _drop(p / "model.safetensors", "2.bias"),
     r"model\.safetensors: missing tensor\(s\) '2\.bias'"),
    ("step a string", lambda p: _edit_json(p / "state.json", lambda d: d.update(step="ten")),
     r"state\.json: field 'step' must be an integer, got 'ten'"),
    ("negative step", lambda p: _edit_json(p / "state.json", lambda d: d.update(step=-1)),
     r"state\.json: field 'step' must be >= 0"),
    ("history lengths", lambda p: _edit_json(p / "state.json", lambda d: d["history"]["loss"].pop()),
     r"state\.json: field 'history\.loss' must be \d+ numbers"),
    ("history missing", lambda p: _edit_json(p / "state.json", lambda d: _rm(d, "history")),
     r"state\.json: missing field 'history'"),
    ("optimizer groups", lambda p: _edit_json(p / "state.json", lambda d: d["optimizer"]["param_groups"][0]["params"].pop()),
     r"state\.json: field 'optimizer\.param_groups' lists 3 parameters"),
    ("optimizer moment shape", lambda p: _opt_shape(p / "optimizer.safetensors"),
     r"optimizer\.safetensors: tensor '\d+\.exp_avg' has shape \(3, 3\)"),
    ("config value big", lambda p: _edit_json(p / "config.json", lambda d: d.update(lr="big")),
     r"config\.json: .*lr.*'big'"),
    ("config of another run", lambda p: _edit_json(p / "config.json", lambda d: d.update(lr=0.5)),
     r"config\.json: field 'lr' is 0\.5 but this run has .*belongs to another run"),
]


@pytest.mark.parametrize("name,tamper,message", CKPT_CASES, ids=[c[0] for c in CKPT_CASES])
def test_tampered_checkpoint(ckpt, tmp_path, name, tamper, message):
    folder = _copy_ckpt(ckpt, tmp_path)
    tamper(folder)
    before = _snapshot(folder)
    m = _model()
    with pytest.raises(WeightsError, match=message) as e:
        T.train(m, _loss(m), steps=9, lr=1e-2, ckpt_dir=folder, config=config.load("smoke").vae, save_every=3,
                progress=False)
    assert str(folder) in _one_line(e)
    assert _snapshot(folder) == before                            # nothing was overwritten by a bad resume
    fresh = _model()
    assert all(torch.equal(a, b) for a, b in zip(m.parameters(), fresh.parameters()))   # the model untouched


def test_good_checkpoint_still_resumes(ckpt, tmp_path):
    folder = _copy_ckpt(ckpt, tmp_path)
    m = _model()
    hist = T.train(m, _loss(m), steps=9, lr=1e-2, ckpt_dir=folder, config=config.load("smoke").vae, save_every=3,
                   progress=False)
    assert hist["step"][-1] == 8 and json.loads((folder / "state.json").read_text())["step"] == 9
    assert np.isfinite(hist["loss"]).all()


# ---- the T2M evaluator's folder ---------------------------------------------------------------------------
@pytest.mark.parametrize("tamper,message", [
    (lambda p: _edit_json(p / "evaluator.json", lambda d: d["config"].update(margin="big")),
     r"evaluator\.json: .*margin.*'big'"),
    (lambda p: (p / "evaluator.safetensors").write_bytes((p / "evaluator.safetensors").read_bytes()[:300]),
     r"evaluator\.safetensors: not a readable safetensors file"),
    (lambda p: _edit_json(p / "evaluator.json", lambda d: d["config"].update(embed_dim=33)),
     r"evaluator\.safetensors: tensor '.*' has shape .* expects"),
], ids=["margin big", "truncated", "size edited"])
def test_tampered_evaluator(tmp_path, tamper, message):
    import dataclasses

    from motionduet_lite.eval import evaluator as ev
    cfg = dataclasses.replace(config.load("smoke").eval, word_dim=6, text_hidden=5, motion_hidden=7,
                              movement_hidden=6, movement_latent=5, embed_dim=4)
    folder = ev.save(ev.T2MEvaluator(cfg), tmp_path / "evaluator")
    assert ev.load(folder).cfg == cfg                             # the good folder loads
    tamper(folder)
    with pytest.raises(WeightsError, match=message) as e:
        ev.load(folder)
    assert str(folder) in _one_line(e)


def test_missing_buffers_are_an_error(saved, tmp_path):
    """Every buffer is in a saved file (format 2): a VAE file without its feature stats does not load."""
    folder = _copy(saved, tmp_path)
    _drop(folder / "vae.safetensors", "latent_scale")
    with pytest.raises(WeightsError, match=r"vae\.safetensors: missing tensor\(s\) 'latent_scale'"):
        MotionDuetPipeline.from_pretrained(folder)


def test_shipped_lite_weights_load():
    from pathlib import Path
    folder = Path(__file__).resolve().parents[1] / "weights" / "lite" / "ours_filtered"
    pipe = MotionDuetPipeline.from_pretrained(folder)
    assert pipe.vae is not None and pipe.denoiser is not None


def _format1(folder):
    """`folder` (a format-2 pipeline) as format 1 wrote it: version 1, no newer VAE fields, no newer buffers."""
    cfg = json.loads((folder / "config.json").read_text())
    cfg["format_version"] = 1
    for k in ("decay_steps", "decoder_arch", "posterior_noise", "finetune_steps", "finetune_decay",
              "finetune_cycles", "finetune_balance"):
        cfg["vae"].pop(k)
    (folder / "config.json").write_text(json.dumps(cfg))
    for name, drop in (("vae", ("feature_mean", "feature_std", "latent_scale", "has_feature_stats")),
                       ("denoiser", ("dash_center", "dash_whiten", "dash_view_center"))):
        state = load_file(str(folder / f"{name}.safetensors"))
        save_file({k: v for k, v in state.items() if k not in drop}, str(folder / f"{name}.safetensors"))


def test_an_old_folder_names_itself_and_the_converter(saved, tmp_path):
    """A format-1 folder stops with one line: the folder, its format and the command; after it, it loads with
    the values format 1 read (the newer VAE fields at their former behaviour, neutral buffers)."""
    from motionduet_lite import cli
    from motionduet_lite import weights as W
    folder = _copy(saved, tmp_path)
    _format1(folder)
    with pytest.raises(WeightsError) as e:
        MotionDuetPipeline.from_pretrained(folder)
    assert _one_line(e) == (f"{folder}: weights format 1, this package reads format {W.FORMAT_VERSION}; convert it "
                            f"with `motionduet-lite convert-weights {folder}`")
    assert cli.main(["convert-weights", str(tmp_path)]) == 0
    pipe = MotionDuetPipeline.from_pretrained(folder)
    assert pipe.vae.cfg.decay_steps == 0 and pipe.vae.cfg.finetune_cycles == 1     # format 1's reading
    assert float(pipe.vae.latent_scale) == 1.0 and not bool(pipe.vae.has_feature_stats)
    assert torch.equal(pipe.denoiser.dash_whiten, torch.eye(pipe.denoiser.cfg.video_dim))
    assert W.convert_weights(tmp_path) == []                       # converted once: nothing left to do


def test_conversion_keeps_the_tensor_bytes(saved, tmp_path):
    """A folder whose files hold every tensor keeps their bytes: only its JSON changes."""
    from motionduet_lite import weights as W
    folder = _copy(saved, tmp_path)
    cfg = json.loads((folder / "config.json").read_text())
    cfg["format_version"] = 1
    cfg["vae"].pop("finetune_balance")
    (folder / "config.json").write_text(json.dumps(cfg))
    before = {f.name: f.read_bytes() for f in folder.glob("*.safetensors")}
    assert [what for _, what in W.convert_weights(folder)] == ["pipeline"]
    assert {f.name: f.read_bytes() for f in folder.glob("*.safetensors")} == before
    assert json.loads((folder / "config.json").read_text())["vae"]["finetune_balance"] == 0.0
