"""Supervised fine-tuning: make the video tokens carry the motion's dynamics.

    reg = MotionRegressor(encoder, motion_dim=263)
    finetune(reg, videos, targets (N, Tv, 263), cfg.video)      every view of clip n regresses targets[n]

Choice of target: each token V_k regresses the clip's normalised
HumanML3D 263-feature vector at the token's time (root velocities and height, joint positions in the root frame,
6D rotations, joint velocities, foot contacts; data.motion_targets). Why this and not the VAE latent:
  * it is what the denoiser's VAE encodes, and DASH later pulls motion tokens toward these video tokens, so
    tokens that linearly predict the motion frame by frame are the most useful condition;
  * it has one target per time step, matching V's one token per tubelet time step, whereas MLD's latent is one
    token per clip and would teach V nothing about *when* things happen;
  * it exists before any VAE is trained (no circular dependency between stages) and is view-independent
    (the features live in the body's own frame), so the four cameras of a clip share one target and the
    encoder must learn camera-invariant body dynamics.
Paper Sec. 4 "Implementation details": VideoMAEv2 fine-tuned on the rendered motion videos. notebooks/04.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from . import trainer
from .augment import augment
from .data import resample_to_tokens
from .video import VideoViT, preprocess


class MotionRegressor(nn.Module):
    """Encoder + linear read-out from each time token to the motion features at that time.

    The read-out first standardises every feature across the batch (BatchNorm without affine, MAE's linear-probe
    recipe): a freshly pretrained encoder's tokens differ between clips only by a small part of their scale, and
    without this the head takes hundreds of steps to find that signal (measured: the loss sat at the targets'
    variance for 300 steps on the lite renders with a LayerNorm head).
    """

    def __init__(self, encoder: VideoViT, motion_dim: int = 263):
        super().__init__()
        self.encoder = encoder
        self.norm = nn.BatchNorm1d(encoder.hidden_size, affine=False)
        self.head = nn.Linear(encoder.hidden_size, motion_dim)

    def forward(self, pixels: Tensor) -> Tensor:                             # (B, F, 3, H, W) -> (B, Tv, Dm)
        tokens = self.encoder.encode(pixels).tokens                          # (B, Tv, D)
        return self.head(self.norm(tokens.flatten(0, 1)).view_as(tokens))    # (B, Tv, Dm)


def check_targets(targets, n_clips: int, n_tokens: int, num_frames: int, tubelet: int) -> np.ndarray:
    """Validate (N, T, D) motion targets and bring them to the token times -> (N, Tv, D) float32."""
    y = np.asarray(targets, dtype=np.float32)
    if y.ndim != 3:
        raise ValueError(f"expected motion targets shaped (N, T, D), got {y.shape}")
    if len(y) != n_clips:
        raise ValueError(f"got motion targets for {len(y)} clips but {n_clips} videos")
    if not np.isfinite(y).all():
        raise ValueError("motion targets contain NaN or inf values")
    if y.shape[1] != n_tokens:   # any length: resample, assuming the frames were spread evenly over the motion
        y = np.stack([resample_to_tokens(t, num_frames, tubelet) for t in y])
    return y


def finetune(model: MotionRegressor, videos, targets, c, steps: int | None = None, ckpt=None, seed: int = 1,
             clips: np.ndarray | None = None, on_log=None, save_every: int = 200) -> dict:
    """Full fine-tuning of encoder + head on (video view, motion) pairs; returns the loss history.

    targets: (N, T, D) for the N clips of `videos` (T = Tv, or any length: resampled). c: VideoEncoderConfig.
    """
    steps = c.finetune_steps if steps is None else steps
    enc = model.encoder
    y = torch.from_numpy(check_targets(targets, len(videos), enc.grid[0], enc.num_frames, enc.tubelet_size))

    def step_loss(step: int) -> Tensor:
        rng = np.random.default_rng((seed, step))
        frames, ci, _ = videos.sample(c.batch_size, rng, clips)
        return F.mse_loss(model(preprocess(augment(frames, rng, c.augment), c.image_size, c.num_frames)), y[ci])

    return trainer.train(model, step_loss, steps, c.finetune_lr, ckpt=ckpt, desc="finetune", on_log=on_log,
                         save_every=save_every)
