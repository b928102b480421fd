"""Tube masking: hide the same spatial patches in every time step, so a masked body part cannot be copied
from the neighbouring frame (VideoMAE, Tong et al. 2022).

    tube_mask(B, grid=(Tv, h, w), ratio) -> (B, Tv*h*w) bool, True = masked, tokens ordered (t, h, w)

Exactly int(ratio * h * w) patches are hidden per time step (VideoMAE's TubeMaskingGenerator rounds down the
same way), identically in every time step. Walkthrough: notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import torch
from torch import Tensor


def n_masked_per_frame(n_space: int, ratio: float) -> int:
    """How many of the h*w patches of a time step are hidden; at least one stays visible and one hidden."""
    if not 0.0 < ratio < 1.0:
        raise ValueError(f"mask ratio must be in (0, 1), got {ratio}")
    k = int(ratio * n_space)
    if k < 1 or k >= n_space:
        raise ValueError(f"ratio {ratio} over {n_space} patches per frame hides {k}: need 1..{n_space - 1}; "
                         "use more patches (smaller patch_size) or another ratio")
    return k


def tube_mask(batch: int, grid: tuple[int, int, int], ratio: float = 0.9,
              generator: torch.Generator | None = None) -> Tensor:
    """A random tube mask per clip: (B, Tv*h*w) bool, True where the token is hidden."""
    tv, h, w = grid
    n_space = h * w
    k = n_masked_per_frame(n_space, ratio)
    scores = torch.rand(batch, n_space, generator=generator)                 # (B, h*w)
    hidden = torch.zeros(batch, n_space, dtype=torch.bool)
    hidden.scatter_(1, scores.argsort(dim=1)[:, :k], True)                   # k random patches per clip
    return hidden[:, None, :].expand(batch, tv, n_space).reshape(batch, tv * n_space)  # same in every step
