"""The video encoder: a VideoMAE-style ViT over tubelets, read out as one token per time step.

A clip of F frames (H x W, RGB) is cut into tubelets of `tubelet` frames x P x P pixels by one Conv3d, a fixed
sine-cosine position table is added, and pre-norm transformer blocks mix the tokens. VideoMAE's attention layout
is kept exactly (query and value carry a bias, the key does not), so public VideoMAE weights load (see hf.py).

    pixels (B, F, 3, H, W)  ->  tokens (B, N, D),  N = (F / tubelet) * (H / P) * (W / P), ordered (t, h, w)
    encode(pixels).tokens   (B, Tv, D)   Tv = F / tubelet: tokens averaged over space, one per time step
    encode(pixels).pooled   (B, D)       mean of all tokens (VideoMAE mean pooling) = tokens.mean(1)

frames="delta" (config video.frames) makes the encoder read each frame minus the clip's mean frame, pixel by
pixel, instead of the frames as rendered: what stays still over the clip (the background, the floor, most of a
body's colouring) cancels, and what moves remains. VideoMAE reads RGB; this is the lite option for renders of
many appearances (docs/findings.md).

Paper Eq. 1: V = E_Vim(I), the visual feature sequence. Walkthrough: notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

# ImageNet statistics: VideoMAE normalises pixels with them, so public weights expect them too.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
FRAMES = ("rgb", "delta")          # what the encoder reads (VideoViT.inputs); = config_checks CHOICES["video.frames"]


def sinusoid_table(n_positions: int, dim: int) -> Tensor:
    """Fixed sine-cosine position table (Vaswani et al.), as VideoMAE uses over its flattened tokens.

    Returns (n_positions, dim): entry (p, j) = sin or cos of p / 10000^(2 floor(j/2) / dim), sin on even j.
    """
    pos = torch.arange(n_positions, dtype=torch.float64)[:, None]            # (N, 1)
    j = torch.arange(dim, dtype=torch.float64)[None, :]                      # (1, D)
    angle = pos / torch.pow(10000.0, 2 * torch.div(j, 2, rounding_mode="floor") / dim)
    table = torch.where(j.long() % 2 == 0, torch.sin(angle), torch.cos(angle))
    return table.float()                                                     # (N, D)


def preprocess(video, image_size: int | None = None, num_frames: int | None = None) -> Tensor:
    """Turn uint8 frames into the normalised float layout the encoder reads.

    video: (..., F, H, W, 3) uint8 (numpy or torch), e.g. one clip's (4, F, H, W, 3) views.
    Returns (..., F, 3, H, W) float32, ImageNet-normalised. Checks frame count and size when given.
    """
    if not isinstance(video, Tensor):
        arr = np.asarray(video)
        x = torch.from_numpy(arr if arr.flags.writeable else arr.copy())   # memory-mapped clips are read-only
    else:
        x = video
    if x.ndim < 4 or x.shape[-1] != 3:
        raise ValueError(f"expected video frames shaped (..., F, H, W, 3), got {tuple(x.shape)}")
    if num_frames is not None and x.shape[-4] != num_frames:
        raise ValueError(f"expected {num_frames} frames per clip, got {x.shape[-4]} (shape {tuple(x.shape)})")
    if image_size is not None and (x.shape[-3] != image_size or x.shape[-2] != image_size):
        raise ValueError(f"expected {image_size}x{image_size} frames, got {x.shape[-3]}x{x.shape[-2]}")
    if x.dtype == torch.uint8:
        x = x.float() / 255.0
    else:
        x = x.float()
        if not torch.isfinite(x).all():
            raise ValueError("video contains NaN or inf values")
        if x.min() < 0 or x.max() > 1:
            raise ValueError("float video frames must lie in [0, 1] (or pass uint8 0..255)")
    mean = torch.tensor(IMAGENET_MEAN)
    std = torch.tensor(IMAGENET_STD)
    x = (x - mean) / std                                                     # (..., F, H, W, 3)
    return x.movedim(-1, -3).contiguous()                                    # (..., F, 3, H, W)


def unpreprocess(pixels: Tensor) -> Tensor:
    """Inverse of `preprocess`: (..., F, 3, H, W) normalised -> (..., F, H, W, 3) in [0, 1] (for plots)."""
    x = pixels.movedim(-3, -1) * torch.tensor(IMAGENET_STD) + torch.tensor(IMAGENET_MEAN)
    return x.clamp(0, 1)


class Attention(nn.Module):
    """Multi-head self-attention with VideoMAE's biases: query and value have one, the key has none."""

    def __init__(self, dim: int, n_heads: int, qv_bias: bool = True):
        super().__init__()
        if dim % n_heads:
            raise ValueError(f"width {dim} is not divisible by {n_heads} heads")
        self.n_heads = n_heads
        self.q = nn.Linear(dim, dim, bias=qv_bias)
        self.k = nn.Linear(dim, dim, bias=False)   # VideoMAE: no key bias (it would cancel in the softmax anyway)
        self.v = nn.Linear(dim, dim, bias=qv_bias)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: Tensor) -> Tensor:                                  # x (B, N, D)
        B, N, D = x.shape
        split = lambda t: t.view(B, N, self.n_heads, D // self.n_heads).transpose(1, 2)  # (B, heads, N, D/h)
        out = F.scaled_dot_product_attention(split(self.q(x)), split(self.k(x)), split(self.v(x)))
        return self.proj(out.transpose(1, 2).reshape(B, N, D))               # (B, N, D)


class Block(nn.Module):
    """Pre-norm transformer block: x + Attn(LN(x)), then x + MLP(LN(x)); exact GELU as in VideoMAE."""

    def __init__(self, dim: int, n_heads: int, mlp_dim: int, qv_bias: bool = True, eps: float = 1e-6):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=eps)
        self.attn = Attention(dim, n_heads, qv_bias)
        self.norm2 = nn.LayerNorm(dim, eps=eps)
        self.fc1 = nn.Linear(dim, mlp_dim)
        self.fc2 = nn.Linear(mlp_dim, dim)

    def forward(self, x: Tensor) -> Tensor:                                  # (B, N, D)
        x = x + self.attn(self.norm1(x))
        return x + self.fc2(F.gelu(self.fc1(self.norm2(x))))


@dataclass
class VideoFeatures:
    """What the encoder hands downstream: V (one token per tubelet time step) and the pooled clip vector."""
    tokens: Tensor   # (B, Tv, D)
    pooled: Tensor   # (B, D)


class VideoViT(nn.Module):
    """VideoMAE-style ViT encoder. Build from a config with `VideoViT.from_config(cfg.video)`.

    forward(pixels (B, F, 3, H, W), mask (B, N) bool or None) -> tokens (B, N_visible, D) (masked ones dropped,
    order kept). encode(pixels) -> VideoFeatures. Paper Eq. 1; notebooks/04_video_encoder.ipynb.
    """

    def __init__(self, image_size: int = 64, patch_size: int = 16, num_frames: int = 16, tubelet_size: int = 2,
                 hidden_size: int = 192, num_layers: int = 6, num_heads: int = 3, mlp_dim: int | None = None,
                 qv_bias: bool = True, layer_norm_eps: float = 1e-6, final_norm: bool = False, in_channels: int = 3,
                 frames: str = "rgb"):
        super().__init__()
        if frames not in FRAMES:
            raise ValueError(f"video encoder frames must be one of {FRAMES}, got {frames!r}")
        if image_size % patch_size or num_frames % tubelet_size:
            raise ValueError(f"image_size {image_size} must be a multiple of patch_size {patch_size} and "
                             f"num_frames {num_frames} a multiple of tubelet_size {tubelet_size}")
        self.image_size, self.patch_size = image_size, patch_size
        self.num_frames, self.tubelet_size = num_frames, tubelet_size
        self.hidden_size, self.in_channels, self.frames = hidden_size, in_channels, frames
        self.grid = (num_frames // tubelet_size, image_size // patch_size, image_size // patch_size)  # (Tv, h, w)
        self.num_patches = math.prod(self.grid)
        mlp_dim = mlp_dim or 4 * hidden_size
        self.arch = dict(image_size=image_size, patch_size=patch_size, num_frames=num_frames,
                         tubelet_size=tubelet_size, hidden_size=hidden_size, num_layers=num_layers,
                         num_heads=num_heads, mlp_dim=mlp_dim, qv_bias=qv_bias, layer_norm_eps=layer_norm_eps,
                         final_norm=final_norm, in_channels=in_channels)
        if frames != "rgb":                      # left out at the default, so encoders saved before it load as they were
            self.arch["frames"] = frames
        # Tubelet embedding: one Conv3d whose kernel = stride = (tubelet, P, P).
        self.patch_embed = nn.Conv3d(in_channels, hidden_size, kernel_size=(tubelet_size, patch_size, patch_size),
                                     stride=(tubelet_size, patch_size, patch_size))
        self.register_buffer("pos_embed", sinusoid_table(self.num_patches, hidden_size), persistent=False)
        self.blocks = nn.ModuleList(Block(hidden_size, num_heads, mlp_dim, qv_bias, layer_norm_eps)
                                    for _ in range(num_layers))
        # HF VideoMAEModel with use_mean_pooling=False ends with a LayerNorm over tokens; with mean pooling none.
        self.norm = nn.LayerNorm(hidden_size, eps=layer_norm_eps) if final_norm else None
        self.apply(_init_weights)

    @classmethod
    def from_config(cls, c, student: bool = False) -> "VideoViT":
        """Teacher (or, with student=True, the small distilled student) from a VideoEncoderConfig."""
        width = c.student_hidden_size if student else c.hidden_size
        return cls(image_size=c.image_size, patch_size=c.patch_size, num_frames=c.num_frames,
                   tubelet_size=c.tubelet_size, hidden_size=width,
                   num_layers=c.student_num_layers if student else c.num_layers,
                   num_heads=c.student_num_heads if student else c.num_heads, mlp_dim=int(c.mlp_ratio * width),
                   frames=c.frames)

    def check_input(self, pixels: Tensor) -> None:
        want = (self.num_frames, self.in_channels, self.image_size, self.image_size)
        if pixels.ndim != 5 or tuple(pixels.shape[1:]) != want:
            raise ValueError(f"expected pixels shaped (B, {', '.join(map(str, want))}) = (B, F, C, H, W), "
                             f"got {tuple(pixels.shape)}; uint8 clips go through encoders.video.preprocess first")
        if not torch.isfinite(pixels).all():
            raise ValueError("pixels contain NaN or inf values")

    def inputs(self, pixels: Tensor) -> Tensor:
        """What the tubelet embedding reads: the pixels themselves ("rgb"), or each frame minus the clip's mean
        frame ("delta"). (B, F, C, H, W) -> the same shape."""
        return pixels - pixels.mean(1, keepdim=True) if self.frames == "delta" else pixels

    def embed(self, pixels: Tensor) -> Tensor:
        """Tubelet embedding plus positions: (B, F, C, H, W) -> (B, N, D), tokens ordered (t, h, w)."""
        self.check_input(pixels)
        x = self.patch_embed(self.inputs(pixels).transpose(1, 2))            # (B, D, Tv, h, w)
        return x.flatten(2).transpose(1, 2) + self.pos_embed                 # (B, N, D)

    def forward(self, pixels: Tensor, mask: Tensor | None = None) -> Tensor:
        x = self.embed(pixels)                                               # (B, N, D)
        if mask is not None:                                                 # keep visible tokens (mask True = hidden)
            if mask.shape != x.shape[:2]:
                raise ValueError(f"mask must be (B, N) = {tuple(x.shape[:2])}, got {tuple(mask.shape)}")
            x = x[~mask].reshape(x.shape[0], -1, x.shape[2])                 # (B, N_visible, D)
        for blk in self.blocks:
            x = blk(x)
        return self.norm(x) if self.norm is not None else x

    def encode(self, pixels: Tensor) -> VideoFeatures:
        """V: the per-time-step token sequence (space-averaged) and the pooled vector. (B, Tv, D), (B, D)."""
        x = self.forward(pixels)                                             # (B, N, D)
        tv, h, w = self.grid
        tokens = x.view(x.shape[0], tv, h * w, x.shape[2]).mean(2)           # (B, Tv, D): pool over space
        return VideoFeatures(tokens=tokens, pooled=x.mean(1))                # VideoMAE mean pooling


def _init_weights(m: nn.Module) -> None:
    # ViT/MAE recipe: xavier-uniform linears, zero biases, unit LayerNorms.
    if isinstance(m, nn.Linear):
        nn.init.xavier_uniform_(m.weight)
        if m.bias is not None:
            nn.init.zeros_(m.bias)
    elif isinstance(m, nn.LayerNorm):
        nn.init.ones_(m.weight)
        nn.init.zeros_(m.bias)
    elif isinstance(m, nn.Conv3d):
        nn.init.xavier_uniform_(m.weight.view(m.weight.shape[0], -1))
        nn.init.zeros_(m.bias)


def n_params(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
