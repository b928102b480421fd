"""MLD's skip transformer: a U-Net made of transformer layers, shared by the VAE and the denoiser.

With an odd number of layers n = 2k + 1: k input blocks, one middle block, k output blocks; output block i
first merges its input with the output of input block k - i (concatenate, then a linear map back to D), the
long skip connections of a U-Net. MLD uses n = 9 (docs/paper_notes.md#mld). Walkthrough: notebooks/05_duet.ipynb.
"""
from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def sinusoidal_embedding(t: Tensor, dim: int, max_period: float = 10000.0) -> Tensor:
    """Sinusoidal embedding of diffusion timesteps (or frame indices).

    t: (B,) integers or floats -> (B, dim). As in DDPM / MLD's TimestepEmbedding (cos first).
    """
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=t.device) / half)
    args = t.float()[:, None] * freqs[None]                            # (B, half)
    emb = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)         # (B, 2 * half)
    if dim % 2:
        emb = torch.cat([emb, torch.zeros_like(emb[:, :1])], dim=-1)
    return emb


class SkipTransformer(nn.Module):
    """Encoder-only (self-attention) or decoder (self- + cross-attention) skip transformer.

    x: (B, S, D); padding_mask: (B, S) bool, True = padded (ignored as a key); memory: (B, M, D) for the
    decoder variant. `forward(..., return_layer=d)` also returns the hidden states after layer d (1-based,
    counted through in, middle, out blocks), which DASH reads (paper Sec. 3.4).
    """

    def __init__(self, n_layers: int, d_model: int, n_heads: int, ff_dim: int, dropout: float = 0.1,
                 cross_attention: bool = False):
        super().__init__()
        if n_layers < 1 or n_layers % 2 == 0:
            raise ValueError(f"SkipTransformer: n_layers must be odd and >= 1 (MLD uses 9), got {n_layers}")
        k = (n_layers - 1) // 2
        self.n_layers, self.cross_attention = n_layers, cross_attention

        def block() -> nn.Module:
            cls = nn.TransformerDecoderLayer if cross_attention else nn.TransformerEncoderLayer
            return cls(d_model, n_heads, ff_dim, dropout, activation="gelu", batch_first=True)

        self.input_blocks = nn.ModuleList(block() for _ in range(k))
        self.middle_block = block()
        self.output_blocks = nn.ModuleList(block() for _ in range(k))
        self.merges = nn.ModuleList(nn.Linear(2 * d_model, d_model) for _ in range(k))  # skip concat -> D
        self.norm = nn.LayerNorm(d_model)

    def _run(self, blk: nn.Module, x: Tensor, padding_mask: Tensor | None, memory: Tensor | None,
             memory_mask: Tensor | None) -> Tensor:
        if self.cross_attention:
            return blk(x, memory, tgt_key_padding_mask=padding_mask, memory_key_padding_mask=memory_mask)
        return blk(x, src_key_padding_mask=padding_mask)

    def forward(self, x: Tensor, padding_mask: Tensor | None = None, memory: Tensor | None = None,
                memory_mask: Tensor | None = None, return_layer: int | None = None):
        if self.cross_attention and memory is None:
            raise ValueError("SkipTransformer(cross_attention=True) needs memory (B, M, D)")
        if return_layer is not None and not 1 <= return_layer <= self.n_layers:
            raise ValueError(f"return_layer must be in 1..{self.n_layers}, got {return_layer}")
        hidden, layer = None, 0
        skips = []
        for blk in self.input_blocks:
            x = self._run(blk, x, padding_mask, memory, memory_mask)       # (B, S, D)
            skips.append(x)
            layer += 1
            hidden = x if layer == return_layer else hidden
        x = self._run(self.middle_block, x, padding_mask, memory, memory_mask)
        layer += 1
        hidden = x if layer == return_layer else hidden
        for blk, merge in zip(self.output_blocks, self.merges):
            x = merge(torch.cat([x, skips.pop()], dim=-1))                # U-Net skip: (B, S, 2D) -> (B, S, D)
            x = self._run(blk, x, padding_mask, memory, memory_mask)
            layer += 1
            hidden = x if layer == return_layer else hidden
        x = self.norm(x)
        return (x, hidden) if return_layer is not None else x
