"""Tiny trainers for the notebooks: a motion VAE and a denoiser pipeline trained in seconds, cached by config.

    vae, history = tiny_vae(cfg, data, steps=300)                 # <cache>/<profile>/runs/teach_vae/<hash>
    pipe, history = tiny_pipeline(cfg, data, vae, den_steps=400)  # a MotionDuetPipeline folder under runs/teach
    err = denoising_error(pipe, held_out)                         # held-out denoising error (Eq. 14)

Both train with train.train (the project's one loop) on a dict from standin.motion_text_video; a second call
with the same config, sizes and data loads the cached result instead of training again.
"""
from __future__ import annotations

import hashlib

import numpy as np
import torch
from safetensors.torch import load_file, save

from .. import io as mio
from ..diffusion import Diffusion
from ..losses import denoiser_training_step
from ..models import Denoiser, MotionVAE, vae_training_step
from ..paths import stage_dir
from ..pipeline import MotionDuetPipeline
from ..train import train


def _data_key(data: dict) -> dict:
    """What a cached model depends on in `data`: a hash of every tensor it trains on."""
    h = hashlib.sha256()
    for k in ("motion", "lengths", "text", "video"):
        h.update(data[k].detach().contiguous().numpy().tobytes())
    return {"sources": data["sources"], "n": len(data["captions"]), "data_sha256": h.hexdigest()[:16]}


def tiny_vae(cfg, data: dict, steps: int, lr: float = 1e-3, batch_size: int = 16, cache: bool = True,
             progress: bool = False):
    """Train the motion VAE on `data` with train.train (or load it from <cache>/<profile>/runs/teach_vae/<hash>).

    Returns (vae in eval mode, history).
    """

    key = mio.config_hash({"vae": cfg.vae, "steps": [steps, lr, batch_size], **_data_key(data)})
    folder = stage_dir(cfg.profile, "runs") / "teach_vae" / key
    vae = MotionVAE(cfg.vae)
    if cache and (folder / "history.json").is_file():
        vae.load_state_dict(load_file(folder / "vae.safetensors"))
        return vae.eval(), mio.load_json(folder / "history.json")
    N = len(data["captions"])
    g = torch.Generator().manual_seed(0)

    def step_loss(step):
        i = torch.randint(0, N, (min(batch_size, N),), generator=g)
        return vae_training_step(vae, {"motion": data["motion"][i], "lengths": data["lengths"][i]})

    history = train(vae, step_loss, steps, lr, progress=progress, desc="VAE")
    if cache:
        mio.atomic_write_bytes(folder / "vae.safetensors", save({k: v.contiguous() for k, v in vae.state_dict().items()}))
        mio.save_json(folder / "config.json", cfg.vae)
        mio.save_json(folder / "history.json", history)
    return vae.eval(), history


def tiny_pipeline(cfg, data: dict, vae, den_steps: int, lr: float = 1e-3, batch_size: int = 16,
                  cache: bool = True, progress: bool = False, tag: str = "teach"):
    """Train a denoiser (cfg.denoiser: fusion, DASH, ...) on the latents of a trained `vae`, or load it.

    Uses train.train with losses.denoiser_training_step; saved as a MotionDuetPipeline folder under
    <cache>/<profile>/runs/<tag>/<hash> with history.json. Returns (pipeline, history).
    """

    vae_hash = hashlib.sha256(b"".join(v.detach().numpy().tobytes() for v in vae.state_dict().values())).hexdigest()
    key = mio.config_hash({"denoiser": cfg.denoiser, "diffusion": cfg.diffusion, "vae": vae_hash[:16],
                           "steps": [den_steps, lr, batch_size], **_data_key(data)})
    folder = stage_dir(cfg.profile, "runs") / tag / key
    if cache and (folder / "config.json").is_file() and (folder / "history.json").is_file():
        return MotionDuetPipeline.from_pretrained(folder), mio.load_json(folder / "history.json")
    with torch.no_grad():
        latent = vae.eval().encode(data["motion"], data["lengths"], sample=False)[0]       # (N, n, d) = mu
    den = Denoiser(cfg.denoiser, vae.latent_shape)
    diffusion = Diffusion(cfg.diffusion)
    N = len(data["captions"])
    g = torch.Generator().manual_seed(0)

    def step_loss(step):
        i = torch.randint(0, N, (min(batch_size, N),), generator=g)
        return denoiser_training_step(den, diffusion, {"latent": latent[i], "text": data["text"][i],
                                                       "video": data["video"][i]})

    history = train(den, step_loss, den_steps, lr, progress=progress, desc="denoiser")
    pipe = MotionDuetPipeline(vae, den, cfg.diffusion, cfg.guidance, cfg.text, data["mean"], data["std"])
    if cache:
        pipe.save_pretrained(folder)
        mio.save_json(folder / "history.json", history)
    return pipe, history


@torch.no_grad()
def denoising_error(pipe, data: dict, with_video: bool = True, n_t: int = 8, seed: int = 0) -> float:
    """Held-out epsilon MSE (Eq. 14) of a pipeline's denoiser on `data`, averaged over n_t fixed timesteps."""
    den, vae = pipe.denoiser.eval(), pipe.vae.eval()
    z0 = vae.encode(data["motion"], data["lengths"], sample=False)[0]
    H, _ = den.encode_condition(data["text"], data["video"] if with_video else None)
    diffusion = Diffusion(pipe.diffusion_cfg)
    g = torch.Generator().manual_seed(seed)
    errs = []
    for t in torch.linspace(0, diffusion.train_steps - 1, n_t).long():
        noise = torch.randn(z0.shape, generator=g)
        tt = torch.full((len(z0),), int(t))
        errs.append(float(((den(diffusion.add_noise(z0, noise, tt), tt, H) - noise) ** 2).mean()))
    return float(np.mean(errs))
