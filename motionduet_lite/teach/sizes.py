"""How big the notebooks' tiny runs are, per profile: one place instead of a dict copied into each notebook.

    S = sizes(PROFILE)          # S.n clips, S.n_held held out, S.vae_steps, S.den_steps, S.lr, S.toy_steps
    data, held_out = teach.split(teach.motion_text_video(cfg, n=S.n), n_held=S.n_held)

smoke: seconds per model on one CPU core, so that every notebook runs in CI; lite: the lite profile's own
VAE and denoiser steps and learning rate (config.py) on 1,024 clips. Used by notebooks 05, 06 and 07.
"""
from __future__ import annotations

from dataclasses import dataclass

from .. import config


@dataclass(frozen=True)
class NotebookSizes:
    n: int              # clips drawn for training (motion, caption, text and video features)
    n_held: int         # of those, held out for the evaluation cells
    vae_steps: int      # motion VAE training steps (teach.tiny_vae)
    den_steps: int      # denoiser training steps (teach.tiny_pipeline)
    lr: float           # learning rate of both
    toy_steps: int      # the 2-D toy denoiser of notebook 07


def sizes(profile: str, cfg=None) -> NotebookSizes:
    """The sizes for `profile` (smoke | lite). cfg: a loaded Config for lite (default: config.load("lite"))."""
    if profile == "smoke":
        return NotebookSizes(n=64, n_held=8, vae_steps=150, den_steps=200, lr=1e-3, toy_steps=2500)
    if profile == "lite":
        if cfg is None:
            cfg = config.load("lite")
        return NotebookSizes(n=1024, n_held=128, vae_steps=cfg.vae.steps, den_steps=cfg.denoiser.steps,
                             lr=cfg.vae.lr, toy_steps=6000)
    raise ValueError(f"notebook sizes: profile must be smoke | lite, got {profile!r}")
