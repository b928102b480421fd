"""MotionDuetPipeline: batched with lengths, save -> load bit-exact, clear errors."""
import json

import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.pipeline import MotionDuetPipeline


def _pipe(**den):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"denoiser": den} if den else None)
    mean, std = np.linspace(-1, 1, 263).astype(np.float32), np.linspace(0.5, 2, 263).astype(np.float32)
    return MotionDuetPipeline.from_config(cfg, mean, std), cfg


@pytest.mark.parametrize("mode", ["none", "cfg", "auto"])
def test_batched_with_lengths(mode):
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text, video = torch.randn(3, c.text_dim), torch.randn(3, c.video_tokens, c.video_dim)
    out = pipe(text, [20, 12, 8], video=video, mode=mode, progress=False)
    assert out["features"].shape == (3, 20, 263) and out["joints"].shape == (3, 20, 22, 3)
    assert out["features"][1, 12:].abs().max() == 0 and out["features"][2, 8:].abs().max() == 0
    assert torch.isfinite(out["features"]).all() and torch.isfinite(out["joints"]).all()
    again = pipe(text, [20, 12, 8], video=video, mode=mode, progress=False)       # seeded: reproducible
    assert torch.equal(out["features"], again["features"])


def test_text_only_and_video_differ():
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text = torch.randn(2, c.text_dim)
    a = pipe(text, 10, progress=False, return_joints=False)["features"]
    b = pipe(text, 10, video=torch.randn(2, c.video_tokens, c.video_dim), progress=False, return_joints=False)["features"]
    assert a.shape == b.shape == (2, 10, 263) and not torch.allclose(a, b)


@pytest.mark.parametrize("fusion", ["duet", "none"])
def test_save_load_bit_exact(tmp_path, fusion):
    pipe, cfg = _pipe(fusion=fusion)
    c = cfg.denoiser
    pipe.save(tmp_path / "p")
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == [
        "config.json", "denoiser.safetensors", "stats.safetensors", "vae.safetensors"]
    assert json.loads((tmp_path / "p" / "config.json").read_text())["denoiser"]["fusion"] == fusion
    back = MotionDuetPipeline.load(tmp_path / "p")
    for a, b in ((pipe.vae, back.vae), (pipe.denoiser, back.denoiser)):
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    assert np.array_equal(pipe.mean, back.mean) and np.array_equal(pipe.std, back.std)
    text, video = torch.randn(2, c.text_dim), torch.randn(2, c.video_tokens, c.video_dim)
    x = pipe(text, [9, 6], video=video, seed=3, progress=False, return_joints=False)["features"]
    y = back(text, [9, 6], video=video, seed=3, progress=False, return_joints=False)["features"]
    assert torch.equal(x, y)


def test_bad_inputs(tmp_path):
    pipe, cfg = _pipe()
    c = cfg.denoiser
    with pytest.raises(ValueError, match="non-empty"):
        pipe(["a person walks", " "], 10, progress=False)
    with pytest.raises(ValueError, match="lengths"):
        pipe(torch.randn(2, c.text_dim), [10, 10, 10], progress=False)
    with pytest.raises(ValueError, match="video features"):
        pipe(torch.randn(2, c.text_dim), 10, video=torch.randn(2, 3, 5), progress=False)
    with pytest.raises(ValueError, match="NaN"):
        pipe(torch.full((2, c.text_dim), float("nan")), 10, progress=False)
    with pytest.raises(FileNotFoundError, match="config.json"):
        MotionDuetPipeline.load(tmp_path / "nothing")


def test_progress_bar(capsys):
    pipe, cfg = _pipe()
    pipe(torch.randn(1, cfg.denoiser.text_dim), 8, progress=True, return_joints=False)
    assert "DDIM" in capsys.readouterr().err
