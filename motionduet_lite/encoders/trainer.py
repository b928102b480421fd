"""A small resumable training loop shared by pretraining, fine-tuning and distillation.

    history = train(model, step_loss, steps, lr, ckpt=path)      step_loss(step) -> scalar loss

AdamW with linear warm-up and cosine decay. Every `save_every` steps the model, optimiser and loss history go
to `ckpt` atomically; a rerun resumes from there (a finished run returns at once). Batches are drawn from a
generator seeded by the step number, so a resumed run sees the same batches as an uninterrupted one.
"""
from __future__ import annotations

import io
import math
import time
from pathlib import Path
from typing import Callable

import torch
from torch import nn
from tqdm.auto import tqdm

from .. import io as mio


def lr_at(step: int, steps: int, lr: float, warmup: float = 0.05) -> float:
    """Linear warm-up over the first `warmup` share of steps, then cosine decay to 0."""
    w = max(1, int(warmup * steps))
    if step < w:
        return lr * (step + 1) / w
    return 0.5 * lr * (1 + math.cos(math.pi * (step - w) / max(1, steps - w)))


def train(model: nn.Module, step_loss: Callable[[int], torch.Tensor], steps: int, lr: float,
          ckpt: str | Path | None = None, save_every: int = 200, weight_decay: float = 0.05,
          desc: str = "train", log_every: int = 1, on_log: Callable[[int, float], None] | None = None,
          params=None) -> dict:
    """Run `steps` optimiser steps of `step_loss`; returns {"loss": [...], "step": [...], "seconds": float}."""
    params = [p for p in (params if params is not None else model.parameters()) if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay, betas=(0.9, 0.95))  # MAE betas
    start, hist = 0, {"loss": [], "step": [], "seconds": 0.0}
    ckpt = Path(ckpt) if ckpt else None
    if ckpt is not None and ckpt.is_file():
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        start, hist = state["step"], state["history"]
    model.train()
    t0 = time.perf_counter() - hist["seconds"]
    for step in tqdm(range(start, steps), desc=desc, initial=start, total=steps, leave=False):
        for g in opt.param_groups:
            g["lr"] = lr_at(step, steps, lr)
        loss = step_loss(step)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"{desc}: loss became {loss.item()} at step {step}; lower the learning rate")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        if step % log_every == 0 or step == steps - 1:
            hist["loss"].append(float(loss.detach()))
            hist["step"].append(step)
            if on_log is not None:
                on_log(step, hist["loss"][-1])
        hist["seconds"] = time.perf_counter() - t0
        if ckpt is not None and ((step + 1) % save_every == 0 or step == steps - 1):
            buf = io.BytesIO()
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "step": step + 1,
                        "history": hist}, buf)
            mio.atomic_write_bytes(ckpt, buf.getvalue())
    model.eval()
    return hist
