"""The 2-D toy of notebook 07: a class-conditioned mixture of Gaussians and a tiny MLP denoiser.

    x, y = toy_mixture(20000, rng)     # (N, 2) points, (N,) classes: each class a ring of four tight Gaussians
    toy = ToyDenoiser(n_classes=3)     # toy(x_t (B, 1, 2), t (B,), toy.condition(y)) -> eps (B, 1, 2)

Small enough to train in seconds, so guidance (guidance.py) can be seen acting on a density one can draw.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from ..models.skip_transformer import sinusoidal_embedding

CLASS_CENTERS = np.array([[-1.0, 1.0], [1.0, 1.0], [0.0, -1.2]])                   # 3 classes, 4 modes each


def toy_mixture(n: int, rng: np.random.Generator) -> tuple[Tensor, Tensor]:
    """n points from a class-conditioned mixture: each class is a ring of 4 tight Gaussians. -> x (n, 2), y (n,)."""
    y = rng.integers(0, len(CLASS_CENTERS), n)
    angle = rng.integers(0, 4, n) * np.pi / 2 + np.pi / 4
    x = CLASS_CENTERS[y] + 0.45 * np.stack([np.cos(angle), np.sin(angle)], 1) + 0.06 * rng.standard_normal((n, 2))
    return torch.tensor(x, dtype=torch.float32), torch.tensor(y)


class ToyDenoiser(nn.Module):
    """Tiny MLP eps-predictor for 2-D points: model(x_t (B, 1, 2), t (B,), H (B, 1, D)) -> eps (B, 1, 2).

    H is a learned class embedding (plus a "null" class for CFG), the toy analogue of the fused condition.
    """

    def __init__(self, n_classes: int = 3, dim: int = 32, hidden: int = 128):
        super().__init__()
        self.embed = nn.Embedding(n_classes + 1, dim)                                 # last row = null
        self.null_class = n_classes
        self.net = nn.Sequential(nn.Linear(2 + dim + 16, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(),
                                 nn.Linear(hidden, hidden), nn.SiLU(), nn.Linear(hidden, 2))

    def condition(self, y: Tensor) -> Tensor:
        return self.embed(y)[:, None]                                                 # (B, 1, D)

    def forward(self, x_t: Tensor, t: Tensor, H: Tensor) -> Tensor:
        h = torch.cat([x_t[:, 0], H[:, 0], sinusoidal_embedding(t, 16)], dim=-1)
        return self.net(h)[:, None]
