"""MLD denoiser with a fusion module in front: epsilon-prediction over [latent tokens; time; condition tokens].

    H, info = den.encode_condition(text (B, Dt), video (B, Tv, Dv) | None)     # fusion, once per sample
    eps = den(z_t (B, n, d), t (B,), H)                                        # every denoising step
    eps, hidden = den(z_t, t, H, return_hidden=True)                           # hidden (B, D): layer d, for DASH

The fused condition H (paper Eq. 3 / Eq. 10) has N_h tokens (2 Tv for DUET). A condition head flattens H and maps
it to `cond_tokens` tokens, so the transformer's sequence (and its cost) is the baseline's plus cond_tokens - 1;
those tokens are all the condition the transformer sees (every layer's self-attention reads them beside the latent
and time tokens). Auto-guidance perturbs either H itself, before that head (the paper's place, Sec. 3.3), or the
condition tokens after it (guidance.py, `perturb_at`). Missing video = V = 0, with no change of structure.
DASH reads `dash_target(v)`: v itself in the paper's reading, else v centred (and whitened) with the training
bank's statistics stored as buffers (`set_dash_stats`; losses.py). Walkthrough: notebooks/05_duet.ipynb, 06_dash.ipynb.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from .checks import check_tensor
from .fusion import build_fusion
from .skip_transformer import SkipTransformer, sinusoidal_embedding


class Denoiser(nn.Module):
    """The latent denoiser. cfg: DenoiserConfig; latent_shape: (n, d) from the VAE."""

    def __init__(self, cfg, latent_shape: tuple[int, int]):
        super().__init__()
        self.cfg, self.latent_shape = cfg, tuple(latent_shape)
        n, d = self.latent_shape
        D = cfg.d_model
        if not 1 <= cfg.dash_layer <= cfg.n_layers:
            raise ValueError(f"denoiser.dash_layer must be in 1..{cfg.n_layers}, got {cfg.dash_layer}")
        self.latent_in, self.latent_out = nn.Linear(d, D), nn.Linear(D, d)
        self.time_mlp = nn.Sequential(nn.Linear(D, D), nn.SiLU(), nn.Linear(D, D))
        self.fusion = build_fusion(cfg.fusion, cfg.text_dim, cfg.video_dim, cfg.video_tokens, D,
                                   cfg.dmm_reading, cfg.n_heads)
        self.has_video = cfg.fusion != "none"
        self.n_cond = cfg.cond_tokens if self.has_video else 1
        # condition head: H (B, N_h, D) -> (B, n_cond, D); the baseline's single text token passes through
        self.cond_head = (nn.Linear(self.fusion.n_tokens * D, self.n_cond * D) if self.has_video else nn.Identity())
        self.pos = nn.Parameter(torch.randn(n + 1 + self.n_cond, D) * 0.02)    # learned positions
        self.transformer = SkipTransformer(cfg.n_layers, D, cfg.n_heads, cfg.ff_dim, cfg.dropout)
        # DASH projection head: denoiser width -> video feature width (widths differ: docs/paper_notes.md#dash-tokens)
        self.dash_head = nn.Sequential(nn.Linear(D, D), nn.GELU(), nn.Linear(D, cfg.video_dim))
        self.register_buffer("dash_center", torch.zeros(cfg.video_dim))     # DASH reading statistics
        self.register_buffer("dash_whiten", torch.eye(cfg.video_dim))
        self.register_buffer("dash_view_center", torch.zeros(0, cfg.video_dim))   # (cameras, Dv)
        self._register_load_state_dict_pre_hook(self._size_view_centres)

    def _size_view_centres(self, state, prefix, *args, **kwargs):
        """The per-camera centres have one row per camera of the training bank: take the saved number of rows."""
        saved = state.get(prefix + "dash_view_center")
        if saved is not None and saved.shape != self.dash_view_center.shape:
            self.dash_view_center = torch.zeros_like(saved)

    def set_dash_stats(self, center: Tensor, whiten: Tensor, view_center: Tensor | None = None) -> "Denoiser":
        """The centre (Dv,), whitening (Dv, Dv) and per-camera centres (V, Dv) of the DASH reading
        (losses.video_statistics)."""
        Dv = self.cfg.video_dim
        check_tensor("dash center", center, (Dv,))
        check_tensor("dash whitening", whiten, (Dv, Dv))
        self.dash_center.copy_(center)
        self.dash_whiten.copy_(whiten)
        if view_center is not None:
            self.dash_view_center = check_tensor("dash per-camera centres", view_center, (None, Dv)).clone().float()
        return self

    def dash_target(self, v: Tensor, view: Tensor | None = None) -> Tensor:
        """Clip-level video features (N, Dv) -> what DASH aligns with, in the configured reading.

        view: (N,) camera index of each feature, needed by the view_centred reading.
        """
        reading = self.cfg.dash_reading
        if reading == "paper":
            return v
        if reading == "view_centred":
            if view is None or self.dash_view_center.shape[0] == 0:
                raise ValueError("dash_reading 'view_centred' needs the camera index of each video (batch "
                                 "'video_view') and per-camera centres (set_dash_stats(..., view_center))")
            return v - self.dash_view_center[torch.as_tensor(view, device=v.device)]
        return (v - self.dash_center) @ self.dash_whiten

    @property
    def cond_shape(self) -> tuple[int, int]:
        """Shape of H per sample: (N_h, D)."""
        return self.fusion.n_tokens, self.cfg.d_model

    def encode_condition(self, text: Tensor, video: Tensor | None = None, video_mask: Tensor | None = None):
        """Fuse text (B, Dt) and video (B, Tv, Dv) into H (B, N_h, D). video None or video_mask False -> V = 0."""
        check_tensor("text features", text, (None, self.cfg.text_dim))
        B = text.shape[0]
        shape = (B, self.cfg.video_tokens, self.cfg.video_dim)
        if video is None:
            video = text.new_zeros(shape)                                     # missing video: V = 0
        else:
            check_tensor("video features", video, shape)
            if self.cfg.video_input == "centred":                             # the clip's still part removed
                video = video - video.mean(1, keepdim=True)
        if video_mask is not None:
            video = video * torch.as_tensor(video_mask, device=video.device).reshape(B, 1, 1).to(video.dtype)
        return self.fusion(text, video)

    def null_condition(self, batch_size: int, device=None) -> Tensor:
        """H of the dropped condition (T = 0, V = 0), the unconditional branch of CFG. (B, N_h, D)."""
        text = torch.zeros(batch_size, self.cfg.text_dim, device=device or self.pos.device)
        return self.encode_condition(text)[0]

    def condition_tokens(self, H: Tensor) -> Tensor:
        """The condition head: H (B, N_h, D) -> the transformer's condition tokens (B, n_cond, D).

        H does not depend on z_t or t, so a sampler computes this once per run, not once per step.
        """
        check_tensor("condition H", H, (None, *self.cond_shape))
        B = H.shape[0]
        return self.cond_head(H.reshape(B, -1)).reshape(B, self.n_cond, -1) if self.has_video else H

    def forward(self, z_t: Tensor, t: Tensor, H: Tensor | None = None, return_hidden: bool = False,
                cond: Tensor | None = None):
        """Predict the noise. z_t: (B, n, d); t: (B,) or scalar; H: (B, N_h, D) -> eps (B, n, d) [, hidden (B, D)].

        cond: (B, n_cond, D) from condition_tokens(H), instead of H (the samplers' fast path).
        """
        check_tensor("latent z_t", z_t, (None, *self.latent_shape))
        B = z_t.shape[0]
        if cond is None:
            if H is None:
                raise ValueError("Denoiser: pass the condition H (B, N_h, D) or its tokens cond (B, n_cond, D)")
            check_tensor("condition H", H, (B, *self.cond_shape))
            cond = self.condition_tokens(H)
        else:
            check_tensor("condition tokens cond", cond, (B, self.n_cond, self.cfg.d_model), finite=False)
        t = torch.as_tensor(t, device=z_t.device)
        t = t.expand(B) if t.dim() == 0 else t
        if t.shape != (B,):
            raise ValueError(f"timesteps t: expected shape ({B},) or a scalar, got {tuple(t.shape)}")
        n = self.latent_shape[0]
        time = self.time_mlp(sinusoidal_embedding(t, self.cfg.d_model).to(z_t.dtype))[:, None]   # (B, 1, D)
        x = torch.cat([self.latent_in(z_t), time, cond], dim=1) + self.pos[None]       # (B, n + 1 + n_cond, D)
        if return_hidden:
            x, hidden = self.transformer(x, return_layer=self.cfg.dash_layer)
            return self.latent_out(x[:, :n]), hidden[:, :n].mean(1)                      # (B, n, d), (B, D)
        return self.latent_out(self.transformer(x)[:, :n])                               # first n tokens out
