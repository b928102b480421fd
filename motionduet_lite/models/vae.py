"""MLD motion VAE: 263-dim motion features <-> a latent of n tokens x d (MLD: 1 x 256).

Encoder: learned distribution tokens (n for mu, n for log-variance) are prepended to the embedded frames and
read out after a skip transformer. Decoder (`decoder_arch`): one positional query per frame, and either
  - "cross_attention": the queries cross-attend to the latent tokens in every layer (with one token the
    attention weight is 1, so each layer adds the same latent-dependent vector to every frame), or
  - "all_encoder": the latent tokens are prepended to the queries and take part in self-attention, so they
    are updated layer by layer with the frames (MLD's default `arch`), or
  - "film" (not MLD's): as "cross_attention", but each query's positional encoding is first scaled and shifted
    by the latent, PE(t) (1 + g(z)) + b(z), with g and b one linear map of z that starts at zero. A step's phase
    is then a product of the latent and sin/cos of t, which the other two must build from attention and ReLUs.

Loss (MLD's `losses/mld.py` with its `base.yaml` weights; docs/paper_notes.md#mld):
    L = SmoothL1(recon, x) + kl_weight KL + joint_weight SmoothL1(joints(recon), joints(x))
  - KL(q(z|x) || N(0, I)) is averaged over every latent element (`kl_reduction="mean"`, what MLD's KL term
    does); `"sum"` sums it over the n x d latent elements of a sample, which multiplies the weight by n x d.
  - joints(.) rebuilds joint positions from the de-normalised features (features.features_to_joints, torch and
    differentiable); the VAE keeps the feature Mean/Std it was trained with as buffers (`set_feature_stats`).
  - contact_weight > 0 (not MLD's; MDM's foot-contact term, Tevet et al. 2023): + contact_weight x SmoothL1 of the
    reconstruction's ankle and toe velocities (m/s, from joints(recon)) on the frames whose SOURCE labels that
    joint as in ground contact (features [259:263]), pulling planted feet to rest (contact_loss).

Latent scale: the denoiser works on `to_diffusion(mu) = mu x latent_scale`, where latent_scale = 1 / std of
the training latents (`set_latent_scale`, latent diffusion's scale_factor), and `from_diffusion` undoes it
before `decode`. Both are stored with the weights. Walkthrough: notebooks/05_duet.ipynb (tiny run).
"""
from __future__ import annotations

import warnings

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..features import features_to_joints
from .checks import check_tensor, lengths_to_mask
from .skip_transformer import SkipTransformer, sinusoidal_embedding

N_FEATS = 263  # HumanML3D feature width
KL_REDUCTIONS = ("mean", "sum")
DECODER_ARCHS = ("cross_attention", "all_encoder", "film")
PRECISIONS = ("fp32", "bf16")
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
        self.decoder_arch = cfg.decoder_arch
        if self.decoder_arch not in DECODER_ARCHS:
            raise ValueError(f"vae.decoder_arch must be one of {DECODER_ARCHS}, got {self.decoder_arch!r}")
        self.decoder = SkipTransformer(cfg.n_layers, D, cfg.n_heads, cfg.ff_dim, cfg.dropout,
                                       cross_attention=self.decoder_arch in ("cross_attention", "film"))
        if self.decoder_arch == "film":       # the latent scales and shifts every positional channel of the queries
            self.film = nn.Linear(n * cfg.latent_dim, 2 * D)
            nn.init.zeros_(self.film.weight)  # starts as cross_attention: queries = PE(t)
            nn.init.zeros_(self.film.bias)
        self.out = nn.Linear(D, n_feats)
        self.register_buffer("feature_mean", torch.zeros(n_feats))        # de-normalisation for the joint loss
        self.register_buffer("feature_std", torch.ones(n_feats))
        self.register_buffer("latent_scale", torch.ones(()))              # z_diffusion = mu x latent_scale
        self.register_buffer("has_feature_stats", torch.zeros((), dtype=torch.bool))

    def set_feature_stats(self, mean, std) -> "MotionVAE":
        """Store the feature Mean/Std (263,) the VAE is trained on (used to rebuild joints for the joint loss)."""
        mean, std = torch.as_tensor(mean, dtype=torch.float32), torch.as_tensor(std, dtype=torch.float32)
        if mean.shape != (self.n_feats,) or std.shape != (self.n_feats,) or not bool((std > 0).all()):
            raise ValueError(f"set_feature_stats: expected mean and std of shape ({self.n_feats},) with std > 0, "
                             f"got {tuple(mean.shape)} and {tuple(std.shape)}")
        self.feature_mean.copy_(mean)
        self.feature_std.copy_(std)
        self.has_feature_stats.fill_(True)
        return self

    @torch.no_grad()
    def set_latent_scale(self, latents: Tensor) -> float:
        """latent_scale = 1 / std of `latents` (posterior means of the training set), so to_diffusion gives unit
        variance; returns the scale. latents: (N, n, d)."""
        std = float(latents.float().std())
        if not std > 0:
            raise ValueError(f"set_latent_scale: the latents have std {std}; expected a positive spread")
        self.latent_scale.fill_(1.0 / std)
        return 1.0 / std

    def to_diffusion(self, z: Tensor) -> Tensor:
        """VAE latent -> the denoiser's latent (unit variance over the training set)."""
        return z * self.latent_scale

    def from_diffusion(self, z: Tensor) -> Tensor:
        """The denoiser's latent -> VAE latent, for decode."""
        return z / self.latent_scale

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
        eps = eps * self.cfg.posterior_noise                # 1: a VAE, 0: the posterior mean
        return mu + torch.exp(0.5 * logvar) * eps, mu, logvar                   # reparameterisation

    def decode(self, z: Tensor, lengths: Tensor, max_len: int | None = None) -> Tensor:
        """Latent -> motion features. z: (B, n, d); lengths: (B,) -> (B, T, 263), zero on padded frames."""
        check_tensor("latent z", z, (None, *self.latent_shape))
        lengths = torch.as_tensor(lengths, device=z.device)
        T = int(max_len or lengths.max())
        valid = lengths_to_mask(lengths, T)                                        # (B, T)
        pos = sinusoidal_embedding(torch.arange(T, device=z.device), self.cfg.d_model).to(z.dtype)
        queries = pos[None].expand(z.shape[0], -1, -1)                             # (B, T, D)
        if self.decoder_arch == "film":                    # PE(t) (1 + g(z)) + b(z): phase shifts are products
            g, b = self.film(z.flatten(1)).chunk(2, dim=-1)                        # (B, D) each
            queries = queries * (1 + g[:, None]) + b[:, None]
        memory = self.from_latent(z)                                               # (B, n, D)
        if self.decoder_arch in ("cross_attention", "film"):
            h = self.decoder(queries, padding_mask=~valid, memory=memory)
        else:                                                                       # all_encoder
            n = memory.shape[1]
            pad = torch.cat([torch.zeros(z.shape[0], n, dtype=torch.bool, device=z.device), ~valid], dim=1)
            h = self.decoder(torch.cat([memory, queries], dim=1), padding_mask=pad)[:, n:]   # (B, T, D)
        return self.out(h) * valid[..., None]                                      # (B, T, 263)

    def forward(self, x: Tensor, lengths: Tensor, generator: torch.Generator | None = None):
        z, mu, logvar = self.encode(x, lengths, generator=generator)
        return self.decode(z, lengths, max_len=x.shape[1]), mu, logvar


def joint_loss(recon: Tensor, x: Tensor, lengths: Tensor, mean: Tensor, std: Tensor) -> Tensor:
    """MLD's joint term: SmoothL1 between joints rebuilt from the de-normalised recon and x, on valid frames.

    recon, x: (B, T, 263) normalised; mean, std: (263,). Joint positions in metres (features_to_joints).
    """
    valid = lengths_to_mask(lengths.to(x.device), x.shape[1])                     # (B, T)
    j_rec = features_to_joints((recon * std + mean).float(), check=False)          # (B, T, 22, 3)
    j_ref = features_to_joints((x * std + mean).float(), check=False)
    err = F.smooth_l1_loss(j_rec, j_ref, reduction="none").mean(dim=(-1, -2))     # (B, T)
    return (err * valid).sum() / valid.sum()


CONTACT_FEET = (7, 10, 8, 11)     # features [259:263]: left ankle, left toe, right ankle, right toe
FPS = 20


def contact_loss(j_rec: Tensor, x_raw: Tensor, lengths: Tensor) -> Tensor:
    """SmoothL1 (beta 1) of the reconstructed feet's velocity (m/s), on the frames where the source's contact
    label is on: the label at frame t says the joint does not move from t to t + 1 (features.foot_contacts).
    j_rec (B, T, 22, 3) joints of the reconstruction; x_raw (B, T, 263) de-normalised source features."""
    vel = (j_rec[:, 1:, list(CONTACT_FEET)] - j_rec[:, :-1, list(CONTACT_FEET)]) * FPS        # (B, T-1, 4, 3)
    on = (x_raw[:, :-1, 259:263] > 0.5) & lengths_to_mask(lengths.to(x_raw.device) - 1, x_raw.shape[1] - 1)[..., None]
    err = F.smooth_l1_loss(vel, torch.zeros_like(vel), reduction="none").sum(-1)                # (B, T-1, 4)
    return (err * on).sum() / on.sum().clamp(min=1)


def kl_divergence(mu: Tensor, logvar: Tensor, reduction: str = "mean") -> Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)): mean over every element (MLD) or sum over a sample's elements, mean
    over samples ("sum"). mu, logvar: (B, n, d)."""
    kl = 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)
    if reduction == "mean":
        return kl.mean()
    if reduction == "sum":
        return kl.sum(dim=tuple(range(1, kl.dim()))).mean()
    raise ValueError(f"vae.kl_reduction must be one of {KL_REDUCTIONS}, got {reduction!r}")


def vae_loss(recon: Tensor, x: Tensor, lengths: Tensor, mu: Tensor, logvar: Tensor, kl_weight: float,
             kl_reduction: str = "mean", joint_weight: float = 0.0, mean: Tensor | None = None,
             std: Tensor | None = None, contact_weight: float = 0.0) -> dict:
    """SmoothL1 reconstruction on valid frames + kl_weight x KL + joint_weight x joint SmoothL1 (MLD)
    + contact_weight x the planted feet's velocity (contact_loss).

    Returns loss (optimised) and its parts rec, kl, joint (detached; joint is 0 when joint_weight is 0) and,
    with contact_weight > 0, contact.
    """
    valid = lengths_to_mask(lengths.to(x.device), x.shape[1])[..., None].float()   # (B, T, 1)
    recon = recon.float()
    rec = (F.smooth_l1_loss(recon, x, reduction="none") * valid).sum() / (valid.sum() * x.shape[-1])
    kl = kl_divergence(mu.float(), logvar.float(), kl_reduction)
    loss = rec + kl_weight * kl
    joint = torch.zeros((), device=x.device)
    out = {}
    if joint_weight > 0 or contact_weight > 0:
        if mean is None or std is None:
            raise ValueError("vae_loss: joint_weight > 0 or contact_weight > 0 needs the feature mean and std (263,) "
                             "to rebuild joints")
        mean, std = mean.to(x.device), std.to(x.device)
    if joint_weight > 0:
        joint = joint_loss(recon, x, lengths, mean, std)
        loss = loss + joint_weight * joint
    if contact_weight > 0:
        x_raw = x * std + mean
        j_rec = features_to_joints((recon * std + mean).float(), check=False)
        contact = contact_loss(j_rec, x_raw, lengths)
        loss = loss + contact_weight * contact
        out["contact"] = contact.detach()
    return {"loss": loss, "rec": rec.detach(), "kl": kl.detach(), "joint": joint.detach(), **out}


def vae_training_step(vae: MotionVAE, batch: dict, generator: torch.Generator | None = None,
                      contact_weight: float | None = None) -> dict:
    """One VAE loss from a batch {"motion": (B, T, 263), "lengths" (or dataset.collate's "length"): (B,)}.

    The joint term de-normalises with the VAE's stored feature stats (set_feature_stats; batch "mean"/"std"
    override them); without either it is off, with a warning. cfg.precision "bf16" runs the forward pass under CPU/GPU bf16 autocast (losses in fp32).
    contact_weight: the foot-contact term's weight for this step (a vae.restarts cycle's own); None: cfg's.
    Call .backward() on out["loss"].
    """
    if "lengths" not in batch and "length" not in batch:
        raise ValueError("vae_training_step: the batch needs 'motion' (B, T, 263) and 'lengths' (B,)")
    x, lengths = batch["motion"], torch.as_tensor(batch["lengths"] if "lengths" in batch else batch["length"])
    cfg = vae.cfg
    precision = cfg.precision
    if precision not in PRECISIONS:
        raise ValueError(f"vae.precision must be one of {PRECISIONS}, got {precision!r}")
    with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
        recon, mu, logvar = vae(x, lengths, generator=generator)
    joint_weight = cfg.joint_weight
    if "mean" in batch and "std" in batch:
        mean, std = (torch.as_tensor(batch[k], dtype=torch.float32) for k in ("mean", "std"))
    elif bool(vae.has_feature_stats):
        mean, std = vae.feature_mean, vae.feature_std
    else:
        mean = std = None
        if joint_weight > 0:
            warnings.warn("vae_training_step: joint term off, the VAE has no feature stats (call "
                          "vae.set_feature_stats(mean, std) or pass batch 'mean'/'std')", stacklevel=2)
            joint_weight = 0.0
    return vae_loss(recon, x, lengths, mu, logvar, cfg.kl_weight, cfg.kl_reduction,
                    joint_weight, mean, std,
                    (cfg.contact_weight if contact_weight is None else contact_weight) if mean is not None else 0.0)
