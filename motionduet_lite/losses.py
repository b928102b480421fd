"""DASH and the comparison losses (paper Sec. 3.4, Eqs. 14-18), and the denoiser's full training loss.

z: (N, D) projected hidden states of denoiser layer d; v: (N, D) the paired video features. With MLD's one-token
latent the index i runs over the samples of a batch (docs/paper_notes.md#dash-tokens).
    Eq. 15  L_token = 1/N   sum_i   ReLU(1 - m_cos - cos(z_i, v_i))
    Eq. 16  L_pair  = 1/N^2 sum_ij  ReLU(|cos(z_i, z_j) - cos(v_i, v_j)| - m_pair)
    Eq. 17  L_DASH  = L_token + L_pair
    Eq. 18  L = L_MLD + lambda_DASH L_DASH           (paper best lambda = 0.1)

Readings of v (`DenoiserConfig.dash_reading`):
    paper     v = the clip-mean video features as they are; margins m_cos, m_pair from the config; DASH on every
              sample that owns a video, also when its whole condition was dropped.
    centred   v - c, c = the mean clip feature of the training bank. Clip-mean video features are nearly
              collinear (one shared direction holds most of their energy), so in the paper's reading a head that
              outputs that shared direction meets the token margin for every clip and the term dies out;
              centring removes it, so the token term asks for the clip's own offset.
    view_centred  v - c_k, c_k = the mean clip feature of camera k in the training bank. The lite encoder's
              features tell the camera apart better than the motion (on the 12 shipped test clips, two clips seen
              by one camera agree at cosine 0.97, two cameras on one clip at 0.93; after a global centring 0.57
              and 0.11); removing each camera's mean leaves the motion: two views of one clip then agree at 0.80,
              two clips at -0.07 (results/lite/probe_guidance_dash.json, video_statistics_heldout). Needs the
              camera index of each video (batch "video_view").
    whitened  W (v - c), W the training bank's (regularised, ZCA) whitening: every direction of variation counts
              alike, so the pair term sees the structure of all of them, not of the largest few.
    In both new readings the margins come from the features' own spread (`video_statistics`): m_cos = 1 - the
    median cosine between two camera views of one clip (a head cannot beat the agreement of two views of the
    same motion), m_pair = the median gap between the pairwise-cosine matrices of two views; and samples whose
    whole condition was dropped get no DASH (their hidden states carry no condition to align).
Walkthrough: notebooks/06_dash.ipynb.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

DASH_LOSSES = ("dash", "token", "infonce", "none")
DASH_READINGS = ("paper", "centred", "view_centred", "whitened")


def drop_conditions(text: Tensor, video_mask: Tensor, cond_drop: float, video_drop: float,
                    generator: torch.Generator | None = None, return_dropped: bool = False):
    """Training-time condition dropout (MLD: p = 0.1): drop everything -> T = 0, V = 0; or the video alone.

    text: (B, Dt); video_mask: (B,) bool, True where the sample has video. Returns text, video_mask after drops
    (and, with return_dropped, the (B,) bool mask of the samples whose whole condition was dropped).
    """
    B = text.shape[0]
    u = torch.rand(B, generator=generator).to(text.device)
    w = torch.rand(B, generator=generator).to(text.device)
    drop_all = u < cond_drop
    text = text * (~drop_all)[:, None].to(text.dtype)
    video_mask = video_mask.to(text.device) & ~drop_all & ~(w < video_drop)
    return (text, video_mask, drop_all) if return_dropped else (text, video_mask)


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


def _cos_matrix(x: Tensor) -> Tensor:
    xn = F.normalize(x, dim=-1)
    return xn @ xn.transpose(-1, -2)


@torch.no_grad()
def video_statistics(views: Tensor, reading: str = "centred", eps: float = 0.01, max_clips: int = 512,
                     max_m_cos: float = 0.9) -> dict:
    """Centre, whitening and margins of a DASH reading, from the training bank's clip-level video features.

    views: (N, V, D), clip-mean features of N training clips seen by V >= 2 cameras. Returns center (D,),
    whiten (D, D) (identity unless reading is "whitened"; eigenvalues floored at eps x their mean), m_cos,
    m_pair (margins from the spread between views, module docstring; m_cos capped at max_m_cos, since views that
    hardly agree would otherwise give a margin that never binds), view_cos (the median cosine between two views
    of one clip, in the reading's space), other_clip_cos (the mean cosine between two clips seen by one camera,
    in that space), view_center (V, D) (each camera's mean), and diagnostics of the raw features:
    raw_pairwise_cos (mean cosine between different clips), mean_energy (share of the energy in the mean vector).
    """
    if reading not in DASH_READINGS:
        raise ValueError(f"dash_reading must be one of {DASH_READINGS}, got {reading!r}")
    if views.dim() != 3 or views.shape[1] < 2 or views.shape[0] < 3:
        raise ValueError(f"video_statistics: expected (N >= 3 clips, V >= 2 views, D) features, got {tuple(views.shape)}")
    views = views.double()
    N, V, D = views.shape
    flat = views.reshape(N * V, D)
    center = flat.mean(0)
    whiten = torch.eye(D, dtype=views.dtype)
    if reading == "whitened":
        evals, evecs = torch.linalg.eigh(torch.cov(flat.T))
        evals = evals.clamp_min(eps * float(evals.mean()))
        whiten = evecs @ torch.diag(evals.rsqrt()) @ evecs.T                      # ZCA
    if reading == "paper":
        center = torch.zeros_like(center)
    view_center = views.mean(0)                                                    # (V, D)
    f = views - view_center if reading == "view_centred" else (views - center) @ whiten   # (N, V, D)
    a, b = f[:, 0], f[:, 1:]
    view_cos = float(F.cosine_similarity(a[:, None], b, dim=-1).median())
    m_cos = min(max_m_cos, max(0.0, 1.0 - view_cos))                 # m_cos >= 1 would switch the term off
    sub = f[torch.linspace(0, N - 1, min(N, max_clips)).long()]                   # a fixed subset of clips
    gaps = [(_cos_matrix(sub[:, 0]) - _cos_matrix(sub[:, j])).abs() for j in range(1, V)]
    off = ~torch.eye(sub.shape[0], dtype=torch.bool)
    m_pair = float(torch.stack([g[off] for g in gaps]).median())
    eye = torch.eye(N, dtype=torch.bool)
    other_clip_cos = float(torch.stack([_cos_matrix(f[:, k])[~eye].mean() for k in range(V)]).mean())
    raw = _cos_matrix(views[:, 0])
    mean_vec = views[:, 0].mean(0)
    energy = float((views[:, 0] @ F.normalize(mean_vec, dim=0)).pow(2).sum() / views[:, 0].pow(2).sum())
    return {"center": center.float(), "whiten": whiten.float(), "view_center": view_center.float(), "m_cos": m_cos, "m_pair": m_pair, "view_cos": view_cos,
            "other_clip_cos": other_clip_cos,
            "raw_pairwise_cos": float(raw[~torch.eye(N, dtype=torch.bool)].mean()), "mean_energy": energy}


def dash_acts(denoiser) -> bool:
    """Whether training adds the alignment term at all: only a denoiser with a video path (the MLD baseline, fusion
    "none", has none) and a DASH loss of positive weight."""
    cfg = denoiser.cfg
    return denoiser.has_video and cfg.dash_loss != "none" and cfg.dash_weight > 0


def denoiser_training_step(denoiser, diffusion, batch: dict, generator: torch.Generator | None = None) -> dict:
    """One denoiser loss (Eq. 18) from a batch; call .backward() on out["loss"].

    batch: "latent" (B, n, d) from the frozen VAE, "text" (B, Dt), optional "video" (B, Tv, Dv),
    "video_mask" (B,) bool (absent = every sample has video when "video" is given) and "video_view" (B,) long,
    each video's camera (needed by the view_centred reading).
    Condition dropout (for CFG and text-only inference) -> noise at a random t -> epsilon MSE (Eq. 14);
    DASH on the samples that own a real video (seen or dropped), so text-only denoising is pulled toward
    video statistics too; in the centred / whitened readings not on samples whose whole condition was dropped.
    Returns loss, mld, dash (the unweighted term) and dash_share (lambda x dash / loss, what DASH weighs in the
    step), all but loss detached.
    """
    cfg = denoiser.cfg
    reading = cfg.dash_reading
    if reading not in DASH_READINGS:
        raise ValueError(f"dash_reading must be one of {DASH_READINGS}, got {reading!r}")
    z0, text = batch["latent"], batch["text"]
    B = z0.shape[0]
    video = batch.get("video")
    has_video = (torch.as_tensor(batch["video_mask"], dtype=torch.bool) if batch.get("video_mask") is not None
                 else torch.full((B,), video is not None, dtype=torch.bool))
    text_in, mask_in, dropped = drop_conditions(text, has_video, cfg.cond_drop, cfg.video_drop, generator,
                                                return_dropped=True)
    H, _ = denoiser.encode_condition(text_in, video, mask_in)
    t = diffusion.sample_timesteps(B, generator).to(z0.device)
    noise = torch.randn(z0.shape, generator=generator).to(z0.device)
    out_, hidden = denoiser(diffusion.add_noise(z0, noise, t), t, H, return_hidden=True)
    mld = F.mse_loss(out_, diffusion.target(z0, noise))                       # Eq. 14 (or its x0 form)
    out = {"mld": mld.detach()}
    use = has_video.to(z0.device)
    if reading != "paper":
        use = use & ~dropped.to(z0.device)                                    # nothing to align when all dropped
    if video is not None and dash_acts(denoiser) and int(use.sum()) >= 2:
        z = denoiser.dash_head(hidden[use])                                   # (N, Dv) projected layer-d states
        view = batch.get("video_view")
        view = torch.as_tensor(view)[use.cpu()] if view is not None else None
        v = denoiser.dash_target(video[use].mean(dim=1), view)               # (N, Dv) clip-level video tokens
        align = alignment_loss(cfg.dash_loss, z, v, cfg.m_cos, cfg.m_pair)
        out["dash"] = align.detach()
        out["loss"] = mld + cfg.dash_weight * align                           # Eq. 18
        out["dash_share"] = (cfg.dash_weight * align / out["loss"]).detach()
    else:
        out["dash"] = torch.zeros(())
        out["loss"] = mld
        out["dash_share"] = torch.zeros(())
    return out


@torch.no_grad()
def dash_report(denoiser, diffusion, latent: Tensor, text: Tensor, video: Tensor,
                timesteps: tuple[int, ...] = (100, 300, 500, 700, 900), seed: int = 0,
                view: Tensor | None = None) -> dict:
    """DASH's token and pair terms on held-out clips (no condition dropout), in the denoiser's own reading.

    latent (N, n, d), text (N, Dt), video (N, Tv, Dv) of held-out clips; view (N,) their cameras. Averages over `timesteps` (one noise
    draw each). Also reports what a constant head (one output for every clip: the mean target) would score,
    the trivial solution the paper's reading admits, and the mean cosine between the head's outputs.
    """
    cfg = denoiser.cfg
    was = denoiser.training
    denoiser.eval()
    g = torch.Generator().manual_seed(seed)
    H, _ = denoiser.encode_condition(text, video)
    v = denoiser.dash_target(video.mean(dim=1), view)
    const = v.mean(0, keepdim=True).expand_as(v)
    rows = []
    for step in timesteps:
        t = torch.full((latent.shape[0],), int(step), dtype=torch.long)
        noise = torch.randn(latent.shape, generator=g)
        _, hidden = denoiser(diffusion.add_noise(latent, noise, t), t, H, return_hidden=True)
        z = denoiser.dash_head(hidden)
        d = dash_loss(z, v, cfg.m_cos, cfg.m_pair)
        off = ~torch.eye(z.shape[0], dtype=torch.bool)
        rows.append([float(d["token"]), float(d["pair"]), float(_cos_matrix(z)[off].mean())])
    tok, pair, zcos = (float(x) for x in torch.tensor(rows).mean(0))
    c = dash_loss(const + 1e-6 * torch.randn(const.shape, generator=g), v, cfg.m_cos, cfg.m_pair)
    denoiser.train(was)
    return {"token": tok, "pair": pair, "head_pairwise_cos": zcos,
            "constant_head_token": float(c["token"]), "constant_head_pair": float(c["pair"]),
            "reading": cfg.dash_reading, "m_cos": cfg.m_cos, "m_pair": cfg.m_pair,
            "n": int(latent.shape[0]), "timesteps": list(timesteps)}
