"""DASH: zero when aligned beyond the margins, positive otherwise, and its gradient reaches the denoiser."""
import pytest
import torch
import torch.nn.functional as F

from motionduet_lite import config
from motionduet_lite.diffusion import Diffusion
from motionduet_lite.losses import alignment_loss, dash_loss, denoiser_training_step, infonce_loss, pair_loss, token_loss
from motionduet_lite.models import Denoiser


def test_zero_when_aligned_beyond_margins():
    v = torch.randn(16, 32)
    out = dash_loss(v * 2.5, v, m_cos=0.2, m_pair=0.1)                  # same directions
    assert float(out["loss"]) == 0.0
    z = v + 0.01 * torch.randn(16, 32)                                   # nearly aligned: inside both margins
    assert float(dash_loss(z, v, 0.2, 0.1)["loss"]) == 0.0


def test_positive_when_misaligned():
    torch.manual_seed(0)
    v = torch.randn(16, 32)
    assert float(token_loss(-v, v, 0.2)) == pytest.approx(1.8)          # ReLU(1 - 0.2 - (-1))
    z = torch.randn(16, 32)
    out = dash_loss(z, v, 0.2, 0.1)
    assert out["token"] > 0 and out["pair"] > 0
    # a rotation keeps the pairwise structure (pair = 0) while breaking token alignment
    q, _ = torch.linalg.qr(torch.randn(32, 32))
    out = dash_loss(v @ q, v, 0.2, 0.1)
    assert float(out["pair"]) < 1e-6 and out["token"] > 0


def test_margin_is_a_hinge():
    v = F.normalize(torch.randn(1, 2), dim=-1)
    angle = torch.tensor(0.5)                                           # cos = 0.8776 > 0.8: inside margin 0.2
    rot = torch.stack([torch.stack([angle.cos(), -angle.sin()]), torch.stack([angle.sin(), angle.cos()])])
    z = v @ rot
    assert float(token_loss(z, v, 0.2)) == 0.0
    assert float(token_loss(z, v, 0.1)) == pytest.approx(0.9 - float(angle.cos()), abs=1e-5)


def test_infonce_prefers_matching_pairs():
    v = torch.randn(8, 16)
    assert infonce_loss(v, v) < infonce_loss(v[torch.randperm(8)], v)
    with pytest.raises(ValueError, match="same shape"):
        pair_loss(torch.randn(4, 3), torch.randn(5, 3), 0.1)


@pytest.mark.parametrize("kind", ["dash", "token", "infonce"])
def test_gradient_reaches_the_denoiser(kind):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"denoiser": {"dash_loss": kind, "dash_weight": 1.0, "dash_layer": 1}})
    den = Denoiser(cfg.denoiser, (1, 32))
    c = cfg.denoiser
    batch = {"latent": torch.randn(8, 1, 32), "text": torch.randn(8, c.text_dim),
             "video": torch.randn(8, c.video_tokens, c.video_dim)}
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), batch, torch.Generator().manual_seed(0))
    assert float(out["dash"]) > 0
    out["loss"].backward()                                               # the full Eq. 18 loss trains
    assert den.dash_head[0].weight.grad.abs().sum() > 0
    # the alignment term alone must reach the layers up to d and the fusion module
    den.zero_grad()
    H, _ = den.encode_condition(batch["text"], batch["video"])
    _, hidden = den(batch["latent"], torch.full((8,), 500), H, return_hidden=True)
    alignment_loss(kind, den.dash_head(hidden), batch["video"].mean(1), c.m_cos, c.m_pair).backward()
    first_block = den.transformer.input_blocks[0]
    assert first_block.linear1.weight.grad.abs().sum() > 0
    assert den.latent_in.weight.grad.abs().sum() > 0
    assert den.fusion.proj.video.weight.grad.abs().sum() > 0
    assert den.transformer.output_blocks[0].linear1.weight.grad is None or \
        den.transformer.output_blocks[0].linear1.weight.grad.abs().sum() == 0   # beyond layer d: untouched


def test_baseline_has_no_dash_and_text_only_batches_work():
    cfg = config.load("smoke", {"denoiser": {"fusion": "none"}})
    den = Denoiser(cfg.denoiser, (1, 32))
    c = cfg.denoiser
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), {"latent": torch.randn(4, 1, 32),
                                 "text": torch.randn(4, c.text_dim), "video": torch.randn(4, c.video_tokens, c.video_dim)})
    assert float(out["dash"]) == 0.0 and torch.equal(out["loss"].detach(), out["mld"])
    cfg = config.load("smoke")
    den = Denoiser(cfg.denoiser, (1, 32))
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), {"latent": torch.randn(4, 1, 32),
                                 "text": torch.randn(4, cfg.denoiser.text_dim)})
    assert torch.isfinite(out["loss"]) and float(out["dash"]) == 0.0
