"""Every fusion variant of the paper's ablation builds, runs (with and without video) and trains a step."""
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.diffusion import Diffusion
from motionduet_lite.losses import denoiser_training_step
from motionduet_lite.models import FUSIONS, Denoiser, build_fusion

PAPER_ROWS = ["concat", "concat+cross_attn", "concat+fft", "concat+dmm", "concat+self_attn", "concat+self_attn+dmm",
              "hadamard", "hadamard+fft", "hadamard+fft+dmm", "add", "add+fft", "add+dmm", "add+dmm+fft",
              "add+dmm+fft+identity", "duet"]


def test_registry_covers_the_paper_table():
    assert set(PAPER_ROWS) | {"none"} == set(FUSIONS)
    with pytest.raises(ValueError, match="unknown fusion"):
        build_fusion("concat+fft+magic", 8, 8, 4, 8)


@pytest.mark.parametrize("name", list(FUSIONS))
def test_variant_builds_runs_and_trains(name):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"denoiser": {"fusion": name}})
    den = Denoiser(cfg.denoiser, (1, 32))
    c = cfg.denoiser
    text, video = torch.randn(6, c.text_dim), torch.randn(6, c.video_tokens, c.video_dim)
    H_video, _ = den.encode_condition(text, video)
    H_text, _ = den.encode_condition(text, None)
    assert H_video.shape == H_text.shape == (6, *den.cond_shape)
    batch = {"latent": torch.randn(6, 1, 32), "text": text, "video": video}
    opt = torch.optim.AdamW(den.parameters(), lr=1e-3)
    before = {k: v.clone() for k, v in den.state_dict().items()}
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), batch, torch.Generator().manual_seed(0))
    assert torch.isfinite(out["loss"])
    opt.zero_grad()
    out["loss"].backward()
    opt.step()
    changed = [k for k, v in den.state_dict().items() if not torch.equal(v, before[k])]
    assert any(k.startswith("fusion.") for k in changed)
    assert any(k.startswith("transformer.") for k in changed)
    if name != "none":                                    # the video path is used (and trained)
        assert not torch.allclose(H_video, H_text)
        assert "fusion.proj.video.weight" in changed
