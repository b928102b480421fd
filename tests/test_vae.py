"""MLD motion VAE: overfits one batch, respects padding, rejects bad input."""
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.models import MotionVAE, vae_training_step


def _vae(**over):
    torch.manual_seed(0)
    return MotionVAE(config.load("smoke", {"vae": {"dropout": 0.0, **over}}).vae)


def test_overfits_one_batch():
    torch.set_num_threads(1)
    vae = _vae()
    g = torch.Generator().manual_seed(0)
    t = torch.arange(16).float()[None, :, None]                       # smooth per-sample curves, like motion
    x = torch.sin(torch.rand(4, 1, 263, generator=g) * 0.5 * t + torch.rand(4, 1, 263, generator=g) * 6.28)
    batch = {"motion": x, "lengths": torch.tensor([16, 12, 10, 8])}
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)
    first = None
    for step in range(120):
        out = vae_training_step(vae, batch, generator=torch.Generator().manual_seed(step))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        first = float(out["rec"]) if first is None else first
    assert float(out["rec"]) < 0.1 * first, (first, float(out["rec"]))


def test_padding_is_masked():
    vae = _vae().eval()
    x = torch.randn(2, 12, 263)
    lengths = torch.tensor([12, 7])
    mu1 = vae.encode(x, lengths, sample=False)[1]
    x2 = x.clone()
    x2[1, 7:] = 100.0                                    # garbage in the padded frames of sample 1
    mu2 = vae.encode(x2, lengths, sample=False)[1]
    assert torch.allclose(mu1, mu2, atol=1e-5)
    recon = vae.decode(mu1, lengths)
    assert recon.shape == (2, 12, 263) and recon[1, 7:].abs().max() == 0


def test_latent_shape_configurable():
    vae = _vae(latent_tokens=3, latent_dim=16).eval()
    z, mu, logvar = vae.encode(torch.randn(2, 10, 263), torch.tensor([10, 5]))
    assert z.shape == mu.shape == logvar.shape == (2, 3, 16)
    assert vae.decode(z, torch.tensor([10, 5])).shape == (2, 10, 263)


def test_bad_inputs():
    vae = _vae().eval()
    with pytest.raises(ValueError, match="263"):
        vae.encode(torch.randn(2, 10, 100), torch.tensor([10, 10]))
    x = torch.randn(2, 10, 263)
    x[0, 3, 5] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        vae.encode(x, torch.tensor([10, 10]))
    with pytest.raises(ValueError, match="lengths"):
        vae.encode(torch.randn(2, 10, 263), torch.tensor([11, 10]))
    with pytest.raises(ValueError, match="latent"):
        vae.decode(torch.randn(2, 2, 32), torch.tensor([10, 10]))
    with pytest.raises(ValueError, match="odd"):
        MotionVAE(config.load("smoke", {"vae": {"n_layers": 4}}).vae)
