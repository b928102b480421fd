"""DUET: Dual-stream Unified Encoding and Transformation (paper Sec. 3.2, Eqs. 6-10).

The text stream T (B, Dt) and the video stream V (B, Tv, Dv) are projected to a shared width D:
    R_o = W_t T + b_t   broadcast over the Tv video tokens     # motion-text ("original") branch (B, Tv, D)
    R_b = W_v V         no bias, so V = 0 gives R_b = 0        # video ("base") branch           (B, Tv, D)
    R   = R_o + R_b                                            # element-wise-add fusion
Parallel branches on R make R_fusion:
    FFT      F = irfft(|W| . rfft(R))  over the Tv axis        # Eq. 6: magnitude filter, phase untouched
    conv     a 1-D convolution over the Tv axis                # local refinement
    identity R itself                                          # residual
DMM, per token (Eqs. 7-9): d_o = ||R - R_o||, d_b = ||R - R_b||; keep R_o or R_b.
    H = [R_DMM; R_fusion]  (tokens, (B, 2 Tv, D))               # Eq. 10

DMM reading (docs/paper_notes.md#dmm): the text says the mask keeps the branch *closer* to the fused feature; the equation
(Mask = 1 if d_o > d_b, then Mask * R_o) keeps the *farther* one. "closer" (default) gives the promised fallback:
with V = 0, R = R_o exactly, so d_o = 0 and the text branch is kept; "literal" would keep the all-zero video.
Walkthrough: notebooks/05_duet.ipynb.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

DMM_READINGS = ("closer", "literal")


class FFTBranch(nn.Module):
    """Eq. 6: F = IFFT(W . FFT(R)) along the token (time) axis, W a learnable magnitude filter.

    R: (B, N, D) -> (B, N, D). W: (N // 2 + 1, D), used as |W| (real, non-negative) so only magnitudes change;
    initialised to 1, where the branch is exactly the identity (up to float rounding).
    """

    def __init__(self, n_tokens: int, dim: int):
        super().__init__()
        self.n_tokens = n_tokens
        self.magnitude = nn.Parameter(torch.ones(n_tokens // 2 + 1, dim))

    def forward(self, r: Tensor) -> Tensor:
        spec = torch.fft.rfft(r, dim=1)                                   # (B, N // 2 + 1, D) complex
        spec = spec * self.magnitude.abs()[None]                          # scale magnitudes; phase untouched
        return torch.fft.irfft(spec, n=r.shape[1], dim=1)                 # (B, N, D)

    def response(self) -> Tensor:
        """The filter's magnitude response |W| (N // 2 + 1, D), for plotting."""
        return self.magnitude.detach().abs()


class ConvBranch(nn.Module):
    """Local refinement: a depthwise-then-pointwise 1-D convolution over tokens. (B, N, D) -> (B, N, D)."""

    def __init__(self, dim: int, kernel_size: int = 3):
        super().__init__()
        self.depthwise = nn.Conv1d(dim, dim, kernel_size, padding=kernel_size // 2, groups=dim)
        self.pointwise = nn.Conv1d(dim, dim, 1)

    def forward(self, r: Tensor) -> Tensor:
        return self.pointwise(F.gelu(self.depthwise(r.transpose(1, 2)))).transpose(1, 2)


def dmm(r_fused: Tensor, r_o: Tensor, r_b: Tensor, reading: str = "closer") -> tuple[Tensor, Tensor]:
    """Dynamic Mask Mechanism, per token (Eqs. 7-9).

    r_fused, r_o, r_b: (B, N, D). Returns R_DMM (B, N, D) and keep_text (B, N) bool (True = R_o was kept).
    """
    d_o = (r_fused - r_o).norm(dim=-1)                                  # Eq. 7: (B, N)
    d_b = (r_fused - r_b).norm(dim=-1)
    if reading == "closer":            # the text: keep the feature closer to R_fusion (ties -> text)
        keep_text = d_o <= d_b
    elif reading == "literal":         # Eq. 8 as printed: Mask = 1 if d_o > d_b, R_DMM = Mask R_o + (1-Mask) R_b
        keep_text = d_o > d_b
    else:
        raise ValueError(f"dmm reading must be one of {DMM_READINGS}, got {reading!r}")
    mask = keep_text[..., None].to(r_o.dtype)
    return mask * r_o + (1 - mask) * r_b, keep_text                      # Eq. 9


class StreamProjections(nn.Module):
    """Project text (B, Dt) and video (B, Tv, Dv) to R_o, R_b (B, Tv, D). The video map has no bias (V = 0 -> 0)."""

    def __init__(self, text_dim: int, video_dim: int, dim: int):
        super().__init__()
        self.text = nn.Linear(text_dim, dim)
        self.video = nn.Linear(video_dim, dim, bias=False)

    def forward(self, text: Tensor, video: Tensor) -> tuple[Tensor, Tensor]:
        r_b = self.video(video)                                          # (B, Tv, D)
        r_o = self.text(text)[:, None].expand_as(r_b)                    # (B, Tv, D)
        return r_o, r_b


class FusionModule(nn.Module):
    """One fusion recipe: combine op + optional mixer + parallel branches + optional DMM (models/fusion.py names them).

    combine: "add" | "hadamard" | "concat" (feature concat then a linear map); mixer: None | "cross_attn"
    (R attends to the video tokens) | "self_attn"; branches: subset of {"fft", "conv", "identity"} summed into
    R_fusion (none = R itself); dmm: prepend R_DMM tokens. forward(text, video) -> H (B, N_h, D), info dict.
    """

    def __init__(self, text_dim: int, video_dim: int, video_tokens: int, dim: int, combine: str = "add",
                 mixer: str | None = None, branches: tuple[str, ...] = (), use_dmm: bool = False,
                 dmm_reading: str = "closer", n_heads: int = 4):
        super().__init__()
        if combine not in ("add", "hadamard", "concat"):
            raise ValueError(f"combine must be add | hadamard | concat, got {combine!r}")
        if mixer not in (None, "cross_attn", "self_attn"):
            raise ValueError(f"mixer must be None | cross_attn | self_attn, got {mixer!r}")
        if set(branches) - {"fft", "conv", "identity"}:
            raise ValueError(f"branches must be among fft, conv, identity, got {branches}")
        if dmm_reading not in DMM_READINGS:
            raise ValueError(f"dmm_reading must be one of {DMM_READINGS}, got {dmm_reading!r}")
        self.combine, self.mixer_kind, self.branches = combine, mixer, tuple(branches)
        self.use_dmm, self.dmm_reading = use_dmm, dmm_reading
        self.video_tokens, self.video_dim, self.text_dim, self.dim = video_tokens, video_dim, text_dim, dim
        self.proj = StreamProjections(text_dim, video_dim, dim)
        self.concat = nn.Linear(2 * dim, dim) if combine == "concat" else None
        if mixer is not None:
            self.attn = nn.MultiheadAttention(dim, n_heads, batch_first=True)
            self.attn_norm = nn.LayerNorm(dim)
        self.fft = FFTBranch(video_tokens, dim) if "fft" in branches else None
        self.conv = ConvBranch(dim) if "conv" in branches else None

    @property
    def n_tokens(self) -> int:
        return self.video_tokens * (2 if self.use_dmm else 1)

    def forward(self, text: Tensor, video: Tensor) -> tuple[Tensor, dict]:
        r_o, r_b = self.proj(text, video)                                # (B, Tv, D) each
        if self.combine == "add":
            r = r_o + r_b                                                 # element-wise add
        elif self.combine == "hadamard":
            r = r_o * r_b                                                 # Hadamard product
        else:
            r = self.concat(torch.cat([r_o, r_b], dim=-1))               # concat -> (B, Tv, D)
        if self.mixer_kind == "cross_attn":
            r = self.attn_norm(r + self.attn(r, r_b, r_b, need_weights=False)[0])
        elif self.mixer_kind == "self_attn":
            r = self.attn_norm(r + self.attn(r, r, r, need_weights=False)[0])
        info = {"r_o": r_o, "r_b": r_b, "r": r}
        if self.branches:                                                 # parallel branches, summed
            parts = []
            if self.fft is not None:
                parts.append(self.fft(r))
            if self.conv is not None:
                parts.append(self.conv(r))
            if "identity" in self.branches:
                parts.append(r)
            r_fusion = torch.stack(parts).sum(0)
        else:
            r_fusion = r
        info["r_fusion"] = r_fusion
        if not self.use_dmm:
            return r_fusion, info
        r_dmm, keep_text = dmm(r, r_o, r_b, self.dmm_reading)           # DMM against the joint feature R
        info.update(r_dmm=r_dmm, keep_text=keep_text)
        return torch.cat([r_dmm, r_fusion], dim=1), info                 # Eq. 10: H (B, 2 Tv, D)


def DUET(text_dim: int, video_dim: int, video_tokens: int, dim: int, dmm_reading: str = "closer",
         n_heads: int = 4) -> FusionModule:
    """The paper's module: add fusion, FFT + conv + identity branches, DMM (the last row of App. Tab. D.4)."""
    return FusionModule(text_dim, video_dim, video_tokens, dim, "add", None, ("fft", "conv", "identity"),
                        True, dmm_reading, n_heads)
