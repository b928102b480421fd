"""DASH and the comparison losses (paper Sec. 3.4, Eqs. 14-18), and the denoiser's full training loss.

z: (N, D) projected hidden states of denoiser layer d; v: (N, D) the paired video features. With MLD's one-token
latent the index i runs over the samples of a batch (REFERENCE §6).
    Eq. 15  L_token = 1/N   sum_i   ReLU(1 - m_cos - cos(z_i, v_i))
    Eq. 16  L_pair  = 1/N^2 sum_ij  ReLU(|cos(z_i, z_j) - cos(v_i, v_j)| - m_pair)
    Eq. 17  L_DASH  = L_token + L_pair
    Eq. 18  L = L_MLD + lambda_DASH L_DASH           (paper best lambda = 0.1)
Walkthrough: notebooks/06_dash.ipynb.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from .guidance import drop_conditions

DASH_LOSSES = ("dash", "token", "infonce", "none")


def _check_pair(z: Tensor, v: Tensor) -> None:
    if z.dim() != 2 or v.dim() != 2 or z.shape != v.shape:
        raise ValueError(f"z and v must both be (N, D) with the same shape, got {tuple(z.shape)} and {tuple(v.shape)}")


def token_loss(z: Tensor, v: Tensor, m_cos: float) -> Tensor:
    """Eq. 15: token-wise margin loss; 0 once cos(z_i, v_i) >= 1 - m_cos."""
    _check_pair(z, v)
    return F.relu(1.0 - m_cos - F.cosine_similarity(z, v, dim=-1)).mean()


def pair_loss(z: Tensor, v: Tensor, m_pair: float) -> Tensor:
    """Eq. 16: pairwise structure loss; the cosine-similarity matrices of z and v agree within m_pair."""
    _check_pair(z, v)
    zn, vn = F.normalize(z, dim=-1), F.normalize(v, dim=-1)
    return F.relu((zn @ zn.T - vn @ vn.T).abs() - m_pair).mean()       # mean over N^2 pairs


def dash_loss(z: Tensor, v: Tensor, m_cos: float = 0.2, m_pair: float = 0.1) -> dict:
    """DASH (Eq. 17): pull motion tokens toward their video tokens and copy the video's pairwise structure."""
    tok, pair = token_loss(z, v, m_cos), pair_loss(z, v, m_pair)
    return {"loss": tok + pair, "token": tok, "pair": pair}


def infonce_loss(z: Tensor, v: Tensor, temperature: float = 0.07) -> Tensor:
    """Symmetric InfoNCE (CLIP-style), the paper's comparison loss: matching pairs against the batch."""
    _check_pair(z, v)
    logits = F.normalize(z, dim=-1) @ F.normalize(v, dim=-1).T / temperature   # (N, N)
    target = torch.arange(z.shape[0], device=z.device)
    return 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))


def alignment_loss(kind: str, z: Tensor, v: Tensor, m_cos: float, m_pair: float) -> Tensor:
    """The alignment term selected by name: dash | token | infonce | none (0)."""
    if kind == "dash":
        return dash_loss(z, v, m_cos, m_pair)["loss"]
    if kind == "token":
        return token_loss(z, v, m_cos)
    if kind == "infonce":
        return infonce_loss(z, v)
    if kind == "none":
        return z.sum() * 0.0
    raise ValueError(f"dash_loss must be one of {DASH_LOSSES}, got {kind!r}")


def denoiser_training_step(denoiser, diffusion, batch: dict, generator: torch.Generator | None = None) -> dict:
    """One denoiser loss (Eq. 18) from a batch; call .backward() on out["loss"].

    batch: "latent" (B, n, d) from the frozen VAE, "text" (B, Dt), optional "video" (B, Tv, Dv) and
    "video_mask" (B,) bool (absent = every sample has video when "video" is given).
    Condition dropout (for CFG and text-only inference) -> noise at a random t -> epsilon MSE (Eq. 14);
    DASH on the samples that own a real video (seen or dropped), so text-only denoising is pulled toward
    video statistics too.
    """
    cfg = denoiser.cfg
    z0, text = batch["latent"], batch["text"]
    B = z0.shape[0]
    video = batch.get("video")
    has_video = (torch.as_tensor(batch["video_mask"], dtype=torch.bool) if batch.get("video_mask") is not None
                 else torch.full((B,), video is not None, dtype=torch.bool))
    text_in, mask_in = drop_conditions(text, has_video, cfg.cond_drop, cfg.video_drop, generator)
    H, _ = denoiser.encode_condition(text_in, video, mask_in)
    t = diffusion.sample_timesteps(B, generator).to(z0.device)
    noise = torch.randn(z0.shape, generator=generator).to(z0.device)
    out_, hidden = denoiser(diffusion.add_noise(z0, noise, t), t, H, return_hidden=True)
    mld = F.mse_loss(out_, diffusion.target(z0, noise))                       # Eq. 14 (or its x0 form)
    out = {"mld": mld.detach()}
    use = has_video.to(z0.device)
    # the MLD baseline (fusion "none") has no video path, hence no DASH
    if (video is not None and denoiser.has_video and cfg.dash_loss != "none" and cfg.dash_weight > 0
            and int(use.sum()) >= 2):
        z = denoiser.dash_head(hidden[use])                                   # (N, Dv) projected layer-d states
        v = video[use].mean(dim=1)                                            # (N, Dv) clip-level video tokens
        align = alignment_loss(cfg.dash_loss, z, v, cfg.m_cos, cfg.m_pair)
        out["dash"] = align.detach()
        out["loss"] = mld + cfg.dash_weight * align                           # Eq. 18
    else:
        out["dash"] = torch.zeros(())
        out["loss"] = mld
    return out
