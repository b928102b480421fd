"""MLD motion VAE: 263-dim motion features <-> a latent of n tokens x d (MLD: 1 x 256).

Encoder: learned distribution tokens (n for mu, n for log-variance) are prepended to the embedded frames and
read out after a skip transformer. Decoder: one positional query per frame cross-attends to the latent.
Loss: SmoothL1 on valid frames + KL x 1e-4 (MLD, REFERENCE §3). Walkthrough: notebooks/05_duet.ipynb (tiny run).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .checks import check_tensor, lengths_to_mask
from .skip_transformer import SkipTransformer, sinusoidal_embedding

N_FEATS = 263  # HumanML3D feature width


class MotionVAE(nn.Module):
    """Transformer VAE with skip connections and padding masks.

    encode(x (B, T, 263), lengths (B,)) -> z (B, n, d), mu, logvar;  decode(z (B, n, d), lengths) -> (B, T, 263).
    """

    def __init__(self, cfg, n_feats: int = N_FEATS):
        super().__init__()
        self.cfg, self.n_feats = cfg, n_feats
        D, n = cfg.d_model, cfg.latent_tokens
        self.embed = nn.Linear(n_feats, D)
        self.dist_tokens = nn.Parameter(torch.randn(2 * n, D) * 0.02)    # learned mu / logvar query tokens
        self.encoder = SkipTransformer(cfg.n_layers, D, cfg.n_heads, cfg.ff_dim, cfg.dropout)
        self.to_latent = nn.Linear(D, cfg.latent_dim)
        self.from_latent = nn.Linear(cfg.latent_dim, D)
        self.decoder = SkipTransformer(cfg.n_layers, D, cfg.n_heads, cfg.ff_dim, cfg.dropout, cross_attention=True)
        self.out = nn.Linear(D, n_feats)

    @property
    def latent_shape(self) -> tuple[int, int]:
        return self.cfg.latent_tokens, self.cfg.latent_dim

    def encode(self, x: Tensor, lengths: Tensor, sample: bool = True, generator: torch.Generator | None = None):
        """Motion features -> latent. x: (B, T, 263) normalised; lengths: (B,). Returns z, mu, logvar (B, n, d)."""
        check_tensor("motion", x, (None, None, self.n_feats))
        B, T, _ = x.shape
        valid = lengths_to_mask(lengths.to(x.device), T)                          # (B, T)
        n = self.cfg.latent_tokens
        pos = sinusoidal_embedding(torch.arange(T, device=x.device), self.cfg.d_model).to(x.dtype)   # (T, D)
        h = self.embed(x) + pos[None]                                              # (B, T, D)
        h = torch.cat([self.dist_tokens[None].expand(B, -1, -1), h], dim=1)       # (B, 2n + T, D)
        pad = torch.cat([torch.zeros(B, 2 * n, dtype=torch.bool, device=x.device), ~valid], dim=1)
        h = self.encoder(h, padding_mask=pad)
        mu, logvar = self.to_latent(h[:, :n]), self.to_latent(h[:, n:2 * n]).clamp(-20, 10)  # (B, n, d) each
        if not sample:
            return mu, mu, logvar
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        return mu + torch.exp(0.5 * logvar) * eps, mu, logvar                   # reparameterisation

    def decode(self, z: Tensor, lengths: Tensor, max_len: int | None = None) -> Tensor:
        """Latent -> motion features. z: (B, n, d); lengths: (B,) -> (B, T, 263), zero on padded frames."""
        check_tensor("latent z", z, (None, *self.latent_shape))
        lengths = torch.as_tensor(lengths, device=z.device)
        T = int(max_len or lengths.max())
        valid = lengths_to_mask(lengths, T)                                        # (B, T)
        pos = sinusoidal_embedding(torch.arange(T, device=z.device), self.cfg.d_model).to(z.dtype)
        queries = pos[None].expand(z.shape[0], -1, -1)                             # (B, T, D)
        h = self.decoder(queries, padding_mask=~valid, memory=self.from_latent(z))
        return self.out(h) * valid[..., None]                                      # (B, T, 263)

    def forward(self, x: Tensor, lengths: Tensor, generator: torch.Generator | None = None):
        z, mu, logvar = self.encode(x, lengths, generator=generator)
        return self.decode(z, lengths, max_len=x.shape[1]), mu, logvar


def vae_loss(recon: Tensor, x: Tensor, lengths: Tensor, mu: Tensor, logvar: Tensor, kl_weight: float) -> dict:
    """SmoothL1 reconstruction on valid frames + kl_weight x KL(q(z|x) || N(0, I)) (MLD)."""
    valid = lengths_to_mask(lengths.to(x.device), x.shape[1])[..., None].float()   # (B, T, 1)
    rec = (F.smooth_l1_loss(recon, x, reduction="none") * valid).sum() / (valid.sum() * x.shape[-1])
    kl = 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar).sum(dim=(1, 2)).mean()
    return {"loss": rec + kl_weight * kl, "rec": rec.detach(), "kl": kl.detach()}


def vae_training_step(vae: MotionVAE, batch: dict, generator: torch.Generator | None = None) -> dict:
    """One VAE loss from a batch {"motion": (B, T, 263), "lengths" (or dataset.collate's "length"): (B,)}.

    Call .backward() on out["loss"].
    """
    if "lengths" not in batch and "length" not in batch:
        raise ValueError("vae_training_step: the batch needs 'motion' (B, T, 263) and 'lengths' (B,)")
    x, lengths = batch["motion"], torch.as_tensor(batch["lengths"] if "lengths" in batch else batch["length"])
    recon, mu, logvar = vae(x, lengths, generator=generator)
    return vae_loss(recon, x, lengths, mu, logvar, vae.cfg.kl_weight)
