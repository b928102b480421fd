"""DDPM training schedule and DDIM sampling, written out (checked step by step against diffusers in tests).

Training (DDPM, Ho et al.): 1000 steps, MLD's "scaled_linear" betas, beta_t = (linspace(sqrt b0, sqrt b1))^2,
    alpha_bar_t = prod_{s <= t} (1 - beta_s),   z_t = sqrt(alpha_bar_t) z_0 + sqrt(1 - alpha_bar_t) eps.
Sampling (DDIM, Song et al.), 50 steps, eta = 0, timesteps t_k = k * 1000 / 50 + 1 ("leading" spacing with
steps_offset = 1, as MLD configures diffusers):
    z0_hat = (z_t - sqrt(1 - a_t) eps_hat) / sqrt(a_t)
    z_prev = sqrt(a_prev) z0_hat + sqrt(1 - a_prev - s^2) eps_hat + s noise,
    s = eta sqrt((1 - a_prev) / (1 - a_t) (1 - a_t / a_prev)),  a_prev = alpha_bar_0 past the last step.
Walkthrough: notebooks/07_auto_guidance.ipynb.
"""
from __future__ import annotations

import torch
from torch import Tensor
from tqdm.auto import tqdm

PREDICTIONS = ("epsilon", "sample")


class Diffusion:
    """Noise schedule + DDIM sampler. cfg: DiffusionConfig (train_steps, beta_start, beta_end, ...)."""

    def __init__(self, cfg, steps_offset: int = 1):
        if cfg.beta_schedule == "scaled_linear":
            betas = torch.linspace(cfg.beta_start ** 0.5, cfg.beta_end ** 0.5, cfg.train_steps,
                                   dtype=torch.float64) ** 2
        elif cfg.beta_schedule == "linear":
            betas = torch.linspace(cfg.beta_start, cfg.beta_end, cfg.train_steps, dtype=torch.float64)
        else:
            raise ValueError(f"beta_schedule must be scaled_linear | linear, got {cfg.beta_schedule!r}")
        self.cfg, self.steps_offset = cfg, steps_offset
        self.train_steps = cfg.train_steps
        self.betas = betas.float()
        self.alphas_cumprod = torch.cumprod(1.0 - betas, dim=0).float()        # alpha_bar_t, (1000,)
        self.final_alpha_cumprod = self.alphas_cumprod[0]                      # set_alpha_to_one = False (MLD)
        self.prediction = cfg.prediction
        if self.prediction not in PREDICTIONS:
            raise ValueError(f"diffusion.prediction must be one of {PREDICTIONS}, got {self.prediction!r}")

    def target(self, z0: Tensor, noise: Tensor) -> Tensor:
        """What the denoiser is trained to output: the noise (epsilon, Eq. 14) or the clean latent (sample)."""
        return noise if self.prediction == "epsilon" else z0

    def to_eps(self, out: Tensor, z_t: Tensor, t: Tensor) -> Tensor:
        """The denoiser's output as a noise prediction: identity for epsilon; for sample (x0) prediction
        eps = (z_t - sqrt(a_t) x0) / sqrt(1 - a_t). Affine in `out`, so guidance (Eq. 13) commutes with it."""
        if self.prediction == "epsilon":
            return out
        a = self.alphas_cumprod.to(z_t.device)[t.to(z_t.device).long()].reshape(-1, *[1] * (z_t.dim() - 1))
        return (z_t - a.sqrt() * out) / (1 - a).sqrt()

    # ---- training -------------------------------------------------------------------------------------
    def sample_timesteps(self, batch_size: int, generator: torch.Generator | None = None) -> Tensor:
        """t ~ Uniform{0, ..., 999}, (B,) long."""
        return torch.randint(0, self.train_steps, (batch_size,), generator=generator)

    def add_noise(self, z0: Tensor, noise: Tensor, t: Tensor) -> Tensor:
        """Forward process q(z_t | z_0): sqrt(a_t) z0 + sqrt(1 - a_t) eps. z0, noise: (B, ...); t: (B,)."""
        if z0.shape != noise.shape:
            raise ValueError(f"add_noise: z0 {tuple(z0.shape)} and noise {tuple(noise.shape)} differ")
        a = self.alphas_cumprod.to(z0.device)[t.to(z0.device).long()].reshape(-1, *[1] * (z0.dim() - 1))
        return a.sqrt() * z0 + (1 - a).sqrt() * noise

    # ---- DDIM -----------------------------------------------------------------------------------------
    def timesteps(self, n_steps: int | None = None) -> Tensor:
        """DDIM timesteps, descending, e.g. 981, 961, ..., 1 for 50 steps (long)."""
        n_steps = self.cfg.sample_steps if n_steps is None else n_steps
        if not 1 <= n_steps <= self.train_steps:
            raise ValueError(f"DDIM steps must be in 1..{self.train_steps}, got {n_steps}")
        ratio = self.train_steps // n_steps
        return (torch.arange(n_steps) * ratio).flip(0).long() + self.steps_offset

    def ddim_step(self, eps: Tensor, t: int, z_t: Tensor, n_steps: int | None = None, eta: float | None = None,
                  generator: torch.Generator | None = None, noise: Tensor | None = None) -> Tensor:
        """One DDIM update z_t -> z_{t - 1000/n_steps} from the predicted noise eps (same shape as z_t)."""
        n_steps = self.cfg.sample_steps if n_steps is None else n_steps
        eta = self.cfg.eta if eta is None else eta
        t = int(t)
        prev_t = t - self.train_steps // n_steps
        a_t = self.alphas_cumprod[t]
        a_prev = self.alphas_cumprod[prev_t] if prev_t >= 0 else self.final_alpha_cumprod
        z0_hat = (z_t - (1 - a_t).sqrt() * eps) / a_t.sqrt()
        var = (1 - a_prev) / (1 - a_t) * (1 - a_t / a_prev)
        std = eta * var.sqrt()
        z_prev = a_prev.sqrt() * z0_hat + (1 - a_prev - std ** 2).sqrt() * eps
        if eta > 0:
            if noise is None:
                noise = torch.randn(z_t.shape, generator=generator, dtype=z_t.dtype, device=z_t.device)
            z_prev = z_prev + std * noise
        return z_prev

    def sample(self, prediction_fn, shape: tuple, generator: torch.Generator | None = None, n_steps: int | None = None,
               eta: float | None = None, z_T: Tensor | None = None, progress: bool = False) -> Tensor:
        """Run DDIM from pure noise. prediction_fn(z_t (B, ...), t (B,) long) -> the denoiser's (guided) output, read
        through `to_eps` (so an x0-predicting denoiser samples with the same DDIM); returns z_0 (shape)."""
        n_steps = self.cfg.sample_steps if n_steps is None else n_steps
        z = torch.randn(shape, generator=generator) if z_T is None else z_T
        steps = self.timesteps(n_steps)
        if progress:
            steps = tqdm(steps, desc="DDIM", leave=False)
        for t in steps:
            tt = torch.full((shape[0],), int(t), dtype=torch.long, device=z.device)
            z = self.ddim_step(self.to_eps(prediction_fn(z, tt), z, tt), int(t), z, n_steps, eta, generator)
        return z
