"""Our DDPM schedule and DDIM sampler against diffusers' DDPMScheduler / DDIMScheduler, step by step."""
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.diffusion import Diffusion

CFG = config.load("lite").diffusion
KW = dict(num_train_timesteps=1000, beta_start=CFG.beta_start, beta_end=CFG.beta_end, beta_schedule="scaled_linear")


def test_schedule_matches_ddpm():
    from diffusers import DDPMScheduler          # imported here: diffusers takes seconds to import
    ours, ref = Diffusion(CFG), DDPMScheduler(**KW)
    assert torch.allclose(ours.betas, ref.betas, rtol=1e-5)
    assert torch.allclose(ours.alphas_cumprod, ref.alphas_cumprod, rtol=1e-5)
    z0, noise = torch.randn(5, 1, 8), torch.randn(5, 1, 8)
    t = torch.tensor([0, 10, 500, 998, 999])
    assert torch.allclose(ours.add_noise(z0, noise, t), ref.add_noise(z0, noise, t), atol=1e-5)


def _ref_ddim():
    from diffusers import DDIMScheduler
    return DDIMScheduler(**KW, clip_sample=False, set_alpha_to_one=False, steps_offset=1)   # MLD's settings


@pytest.mark.parametrize("n_steps", [50, 4])
def test_ddim_timesteps(n_steps):
    ref = _ref_ddim()
    ref.set_timesteps(n_steps)
    assert torch.equal(Diffusion(CFG).timesteps(n_steps), ref.timesteps.long())


@pytest.mark.parametrize("eta", [0.0, 0.5])
def test_ddim_matches_step_by_step(eta):
    ours, ref = Diffusion(CFG), _ref_ddim()
    ref.set_timesteps(50)
    g = torch.Generator().manual_seed(0)
    prediction_fn = lambda z, t: torch.tanh(z) * 0.5 + 0.01 * t.float().reshape(-1, 1, 1) / 1000   # any deterministic net
    z_ours = z_ref = torch.randn(3, 1, 8, generator=g)
    for t in ref.timesteps:
        noise = torch.randn(3, 1, 8, generator=g)
        tt = torch.full((3,), int(t))
        z_ours = ours.ddim_step(prediction_fn(z_ours, tt), int(t), z_ours, 50, eta, noise=noise)
        z_ref = ref.step(prediction_fn(z_ref, tt), t, z_ref, eta=eta, variance_noise=noise).prev_sample
        assert torch.allclose(z_ours, z_ref, atol=1e-4), int(t)


def test_sample_runs_the_whole_loop():
    ours = Diffusion(CFG)
    seen = []
    def prediction_fn(z, t):
        seen.append(int(t[0]))
        return torch.zeros_like(z)
    z = ours.sample(prediction_fn, (2, 1, 4), torch.Generator().manual_seed(0), n_steps=50)
    assert seen == ours.timesteps(50).tolist() and z.shape == (2, 1, 4)
    with pytest.raises(ValueError, match="DDIM steps"):
        ours.timesteps(0)


def test_sample_prediction_reads_as_the_true_noise_and_samples_with_ddim():
    """prediction="sample": the denoiser outputs z0; to_eps turns the true z0 into the true noise exactly."""
    import dataclasses

    from motionduet_lite import config
    from motionduet_lite.diffusion import Diffusion

    cfg = dataclasses.replace(config.load("smoke").diffusion, prediction="sample")
    d = Diffusion(cfg)
    g = torch.Generator().manual_seed(0)
    z0, noise = torch.randn(8, 1, 16, generator=g), torch.randn(8, 1, 16, generator=g)
    t = torch.tensor([0, 10, 100, 300, 500, 700, 900, 999])
    z_t = d.add_noise(z0, noise, t)
    torch.testing.assert_close(d.to_eps(z0, z_t, t), noise, rtol=1e-3, atol=1e-3)
    assert d.target(z0, noise) is z0 and Diffusion(config.load("smoke").diffusion).target(z0, noise) is noise
    # an oracle that always predicts the same z0 makes DDIM land on it, up to the last step's leftover noise:
    # set_alpha_to_one = False (MLD) ends at alpha_bar_0 = 0.99915, i.e. 0.03 x the predicted noise
    target = torch.full((2, 1, 16), 0.5)
    out = d.sample(lambda z, tt: target, (2, 1, 16), torch.Generator().manual_seed(1), n_steps=10)
    assert float((out - target).abs().max()) < 0.15 and float((out - target).abs().mean()) < 0.05
    with pytest.raises(ValueError, match="prediction"):
        Diffusion(dataclasses.replace(cfg, prediction="v"))
