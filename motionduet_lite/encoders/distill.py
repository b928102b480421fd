"""Distillation: a smaller student ViT learns to reproduce the big encoder's tokens, then is fine-tuned.

    student = VideoViT.from_config(cfg.video, student=True)
    distill(Distiller(student, teacher), videos, cfg.video)     MSE(proj(student tokens), LN(teacher tokens))

Feature distillation as in VideoMAEv2 (where ViT-B is distilled from ViT-g): every one of the N patch tokens of
the student, linearly projected to the teacher's width, regresses the frozen teacher's token, standardised per
token (parameter-free LayerNorm) so the loss scale does not depend on the teacher's width. The lite analogue of
the paper's "ViT-B distilled, fine-tuned" row then runs finetune.finetune on the student (paper Sec. 4.2.1).
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from . import trainer
from .augment import augment
from .video import VideoViT, preprocess


class Distiller(nn.Module):
    """Student + projection to the teacher's width; the teacher is frozen and kept out of the optimiser."""

    def __init__(self, student: VideoViT, teacher: VideoViT):
        super().__init__()
        if student.grid != teacher.grid:
            raise ValueError(f"student grid {student.grid} differs from teacher grid {teacher.grid}")
        self.student = student
        self.proj = nn.Linear(student.hidden_size, teacher.hidden_size)
        self.teacher = [teacher.eval().requires_grad_(False)]   # a list hides it from .parameters()/state_dict

    def loss(self, pixels: Tensor) -> Tensor:
        with torch.no_grad():
            t = self.teacher[0](pixels)                                      # (B, N, Dt)
            t = F.layer_norm(t, t.shape[-1:])
        return F.mse_loss(self.proj(self.student(pixels)), t)


def distill(model: Distiller, videos, c, steps: int | None = None, ckpt=None, seed: int = 2,
            clips: np.ndarray | None = None, on_log=None, save_every: int = 200) -> dict:
    """Train the student to match the teacher on single views from a VideoSet; returns the loss history."""
    steps = c.distill_steps if steps is None else steps

    def step_loss(step: int) -> Tensor:
        rng = np.random.default_rng((seed, step))
        frames, _, _ = videos.sample(c.batch_size, rng, clips)
        return model.loss(preprocess(augment(frames, rng, c.augment), c.image_size, c.num_frames))

    return trainer.train(model, step_loss, steps, c.lr, ckpt=ckpt, desc="distill", on_log=on_log,
                         save_every=save_every)
