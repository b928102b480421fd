"""Masked video pretraining (VideoMAE): hide 90% of the tubes, reconstruct their pixels with a narrow decoder.

    mae = MaskedAutoencoder(encoder, decoder_dim, decoder_layers, decoder_heads)
    loss = mae.loss(pixels (B, F, 3, H, W), mask (B, N))        MSE on per-patch normalised pixels of hidden tokens
    recon = mae.reconstruct(pixels, mask)                       (B, F, H, W, 3) in [0, 1], for pictures
    pretrain(encoder, videos, cfg.video, ckpt=...)              the training run

The encoder sees only visible tokens; the decoder gets them (projected to its width) plus one shared mask token
at every hidden position, each with its fixed sine-cosine position, and predicts the hidden patches. With
norm_pix_loss each target patch is standardised per channel over its tubelet x P x P pixels (VideoMAE).
Layout and loss match transformers' VideoMAEForPreTraining (tests check it). notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from . import trainer
from .masking import tube_mask
from .video import IMAGENET_MEAN, IMAGENET_STD, Block, VideoViT, preprocess, sinusoid_table


def patchify(frames: Tensor, tubelet: int, patch: int) -> Tensor:
    """(B, F, C, H, W) -> (B, N, tubelet*P*P, C), tokens ordered (t, h, w) like the Conv3d embedding."""
    B, Fr, C, H, W = frames.shape
    x = frames.view(B, Fr // tubelet, tubelet, C, H // patch, patch, W // patch, patch)
    x = x.permute(0, 1, 4, 6, 2, 5, 7, 3)                                    # (B, t, h, w, ts, P, P, C)
    return x.reshape(B, -1, tubelet * patch * patch, C)


def unpatchify(patches: Tensor, grid: tuple[int, int, int], tubelet: int, patch: int) -> Tensor:
    """Inverse of patchify: (B, N, tubelet*P*P, C) -> (B, F, C, H, W)."""
    B, _, _, C = patches.shape
    t, h, w = grid
    x = patches.view(B, t, h, w, tubelet, patch, patch, C).permute(0, 1, 4, 7, 2, 5, 3, 6)
    return x.reshape(B, t * tubelet, C, h * patch, w * patch)


def to_unit(pixels: Tensor) -> Tensor:
    """Undo the ImageNet normalisation: (B, F, 3, H, W) -> pixels in [0, 1]."""
    mean = torch.tensor(IMAGENET_MEAN, dtype=pixels.dtype)[None, None, :, None, None]
    std = torch.tensor(IMAGENET_STD, dtype=pixels.dtype)[None, None, :, None, None]
    return pixels * std + mean


class MaskedAutoencoder(nn.Module):
    """Encoder (any VideoViT) + narrow decoder for masked pretraining."""

    def __init__(self, encoder: VideoViT, decoder_dim: int = 96, decoder_layers: int = 2, decoder_heads: int = 3,
                 decoder_mlp_dim: int | None = None, norm_pix_loss: bool = True, layer_norm_eps: float | None = None):
        super().__init__()
        self.encoder = encoder
        self.norm_pix_loss = norm_pix_loss
        eps = encoder.arch["layer_norm_eps"] if layer_norm_eps is None else layer_norm_eps
        self.encoder_to_decoder = nn.Linear(encoder.hidden_size, decoder_dim, bias=False)
        self.mask_token = nn.Parameter(torch.zeros(1, 1, decoder_dim))
        nn.init.trunc_normal_(self.mask_token, std=0.02)
        self.register_buffer("dec_pos", sinusoid_table(encoder.num_patches, decoder_dim), persistent=False)
        self.decoder_blocks = nn.ModuleList(Block(decoder_dim, decoder_heads, decoder_mlp_dim or 4 * decoder_dim,
                                                  True, eps) for _ in range(decoder_layers))
        self.decoder_norm = nn.LayerNorm(decoder_dim)        # VideoMAE's decoder norm (default eps 1e-5)
        self.patch_dim = encoder.tubelet_size * encoder.patch_size ** 2 * encoder.in_channels
        self.head = nn.Linear(decoder_dim, self.patch_dim)

    def forward(self, pixels: Tensor, mask: Tensor) -> Tensor:
        """Predicted pixels of the hidden tokens, in token order: (B, N_hidden, tubelet*P*P*C)."""
        B = pixels.shape[0]
        x = self.encoder_to_decoder(self.encoder(pixels, mask))              # (B, N_visible, Dd)
        pos = self.dec_pos.expand(B, -1, -1)                                 # (B, N, Dd)
        d = pos.shape[-1]
        vis = x + pos[~mask].reshape(B, -1, d)
        hid = self.mask_token + pos[mask].reshape(B, -1, d)                  # (B, N_hidden, Dd)
        x = torch.cat([vis, hid], dim=1)       # order inside does not matter: attention is permutation-equivariant
        for blk in self.decoder_blocks:
            x = blk(x)
        return self.head(self.decoder_norm(x[:, -hid.shape[1]:]))           # (B, N_hidden, patch_dim)

    def seen(self, pixels: Tensor) -> Tensor:
        """The frames the encoder reads, in [0, 1]: the pixels as rendered, or for an encoder of frame differences
        (frames="delta") each frame minus the clip's mean frame, centred on mid-grey; the reconstruction target."""
        if self.encoder.frames == "delta":
            return (to_unit(self.encoder.inputs(pixels)) - to_unit(torch.zeros_like(pixels[:, :1]))) / 2 + 0.5
        return to_unit(pixels)

    def targets(self, pixels: Tensor) -> Tensor:
        """Per-token pixel targets (B, N, tubelet*P*P*C); standardised per patch and channel if norm_pix_loss."""
        e = self.encoder
        p = patchify(self.seen(pixels), e.tubelet_size, e.patch_size)        # (B, N, ts*P*P, C)
        if self.norm_pix_loss:
            p = (p - p.mean(dim=-2, keepdim=True)) / (p.var(dim=-2, unbiased=True, keepdim=True).sqrt() + 1e-6)
        return p.flatten(2)

    def loss(self, pixels: Tensor, mask: Tensor) -> Tensor:
        """MSE between predicted and target pixels over the hidden tokens only (VideoMAE)."""
        B = pixels.shape[0]
        with torch.no_grad():
            target = self.targets(pixels)[mask].reshape(B, -1, self.patch_dim)
        return F.mse_loss(self(pixels, mask), target)

    @torch.no_grad()
    def reconstruct(self, pixels: Tensor, mask: Tensor) -> Tensor:
        """Visible patches from the input, hidden ones from the decoder (un-standardised with the true patch
        statistics, as in the VideoMAE figures): (B, F, H, W, 3) in [0, 1]."""
        e = self.encoder
        B = pixels.shape[0]
        unit = patchify(self.seen(pixels), e.tubelet_size, e.patch_size)     # (B, N, ts*P*P, C)
        pred = self(pixels, mask).view(B, -1, *unit.shape[2:])               # (B, N_hidden, ts*P*P, C)
        if self.norm_pix_loss:
            hidden = unit[mask].view(B, -1, *unit.shape[2:])
            pred = pred * (hidden.var(dim=-2, unbiased=True, keepdim=True).sqrt() + 1e-6) \
                + hidden.mean(dim=-2, keepdim=True)
        out = unit.clone()
        out[mask] = pred.reshape(-1, *unit.shape[2:])
        return unpatchify(out, e.grid, e.tubelet_size, e.patch_size).movedim(2, -1).clamp(0, 1)


def build_mae(c, encoder: VideoViT | None = None) -> MaskedAutoencoder:
    """The MAE for a VideoEncoderConfig (a fresh teacher-sized encoder unless one is given)."""
    encoder = encoder if encoder is not None else VideoViT.from_config(c)
    return MaskedAutoencoder(encoder, c.decoder_hidden_size, c.decoder_num_layers, c.decoder_num_heads,
                             int(c.mlp_ratio * c.decoder_hidden_size), c.norm_pix_loss)


def pretrain(mae: MaskedAutoencoder, videos, c, steps: int | None = None, ckpt=None, seed: int = 0,
             clips: np.ndarray | None = None, on_log=None, save_every: int = 200) -> dict:
    """Masked pretraining on single views drawn from a VideoSet; returns the loss history.

    c: VideoEncoderConfig (batch_size, lr, mask_ratio, pretrain_steps). Batch k is drawn with seed (seed, k).
    """
    steps = c.pretrain_steps if steps is None else steps
    grid = mae.encoder.grid

    def step_loss(step: int) -> Tensor:
        rng = np.random.default_rng((seed, step))
        frames, _, _ = videos.sample(c.batch_size, rng, clips)
        pixels = preprocess(frames, c.image_size, c.num_frames)              # (B, F, 3, H, W)
        mask = tube_mask(len(frames), grid, c.mask_ratio, torch.Generator().manual_seed(seed * 1_000_003 + step))
        return mae.loss(pixels, mask)

    return trainer.train(mae, step_loss, steps, c.lr, ckpt=ckpt, desc="pretrain", on_log=on_log,
                         save_every=save_every)
