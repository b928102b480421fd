"""The encoders' training schedule on the project's one training loop (train.py).

    history = train(model, step_loss, steps, lr, ckpt=folder)      step_loss(step) -> scalar loss

AdamW (MAE betas 0.9 / 0.95, weight decay 0.05) with linear warm-up over the first 5% of steps, then cosine
decay to 0 (VideoMAE's recipe). Checkpoints are train.py's: a folder with safetensors weights and optimizer
state, state.json and losses.csv, written atomically; a rerun resumes from there and a finished run returns at
once. Batches are drawn from a generator seeded by the step number, so a resumed run sees the same batches as
an uninterrupted one.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import torch
from torch import nn

from .. import train as loop


def train(model: nn.Module, step_loss: Callable[[int], torch.Tensor], steps: int, lr: float,
          ckpt: str | Path | None = None, save_every: int = 200, weight_decay: float = 0.05,
          desc: str = "train", log_every: int = 1, on_log: Callable[[int, float], None] | None = None,
          params=None, seed: int = 0) -> dict:
    """Run `steps` optimiser steps of `step_loss`; returns {"loss": [...], "step": [...], "seconds": float}.

    ckpt: a checkpoint folder (train.py layout) or None for no checkpoints.
    """
    return loop.train(model, step_loss, steps, lr, ckpt_dir=ckpt, save_every=save_every, seed=seed,
                      weight_decay=weight_decay, betas=(0.9, 0.95), schedule="cosine",
                      warmup=max(1, int(0.05 * steps)), clip_grad=1.0, log_every=log_every, desc=desc,
                      params=params, on_log=on_log)
