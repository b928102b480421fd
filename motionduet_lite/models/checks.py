"""Input checks shared by the models: a wrong shape or a NaN fails early, with a message naming what was expected."""
from __future__ import annotations

import torch
from torch import Tensor


def check_tensor(name: str, x, shape: tuple, finite: bool = True) -> Tensor:
    """Check that x is a tensor of the given rank and sizes (None = any size); optionally that it is finite.

    shape: e.g. (None, None, 263) for (B, T, 263). Returns x unchanged.
    """
    expected = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
    if not isinstance(x, Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor of shape {expected}, got {type(x).__name__}")
    if x.dim() != len(shape) or any(s is not None and s != d for s, d in zip(shape, x.shape)):
        raise ValueError(f"{name}: expected shape {expected}, got {tuple(x.shape)}")
    if finite and x.is_floating_point() and not torch.isfinite(x).all():
        raise ValueError(f"{name}: contains NaN or inf values")
    return x


def lengths_to_mask(lengths: Tensor, max_len: int) -> Tensor:
    """(B,) lengths -> (B, T) bool mask, True on valid frames."""
    lengths = torch.as_tensor(lengths)
    if lengths.dim() != 1:
        raise ValueError(f"lengths: expected shape (B,), got {tuple(lengths.shape)}")
    if (lengths < 1).any() or (lengths > max_len).any():
        raise ValueError(f"lengths must be in 1..{max_len} (the padded length), got {lengths.tolist()}")
    return torch.arange(max_len, device=lengths.device)[None] < lengths[:, None]
