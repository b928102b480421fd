"""Every fusion strategy of the paper's fusion ablation (Tab. 2 / App. Tab. D.4), selectable by name.

    build_fusion("duet", text_dim=384, video_dim=192, video_tokens=8, dim=128)(text, video) -> H, info

Names follow the table's indentation (each indented row adds a module downstream):
    none                      MLD baseline: the text embedding alone, one token, no video path
    concat                    [R_o, R_b] concatenated on features, then linear
    concat+cross_attn         ... then R attends to the video tokens
    concat+fft | concat+dmm
    concat+self_attn | concat+self_attn+dmm
    hadamard | hadamard+fft | hadamard+fft+dmm
    add | add+fft | add+dmm | add+dmm+fft | add+dmm+fft+identity | duet (= add+dmm+fft+identity+conv)
Walkthrough: notebooks/05_duet.ipynb.
"""
from __future__ import annotations

from torch import Tensor, nn

from ..config_checks import FUSION_NAMES
from .duet import FusionModule

# name -> (combine, mixer, branches, dmm); the names and their order are config_checks.FUSION_NAMES
_SPECS: dict[str, tuple | None] = {
    "none": None,
    "concat": ("concat", None, (), False),
    "concat+cross_attn": ("concat", "cross_attn", (), False),
    "concat+fft": ("concat", None, ("fft",), False),
    "concat+dmm": ("concat", None, (), True),
    "concat+self_attn": ("concat", "self_attn", (), False),
    "concat+self_attn+dmm": ("concat", "self_attn", (), True),
    "hadamard": ("hadamard", None, (), False),
    "hadamard+fft": ("hadamard", None, ("fft",), False),
    "hadamard+fft+dmm": ("hadamard", None, ("fft",), True),
    "add": ("add", None, (), False),
    "add+fft": ("add", None, ("fft",), False),
    "add+dmm": ("add", None, (), True),
    "add+dmm+fft": ("add", None, ("fft",), True),
    "add+dmm+fft+identity": ("add", None, ("fft", "identity"), True),
    "duet": ("add", None, ("fft", "conv", "identity"), True),
}
if set(_SPECS) != set(FUSION_NAMES):
    raise ImportError(f"models.fusion: the modules {sorted(set(_SPECS) ^ set(FUSION_NAMES))} are named in only one "
                      "of config_checks.FUSION_NAMES and models.fusion")
FUSIONS: dict[str, tuple | None] = {name: _SPECS[name] for name in FUSION_NAMES}


class TextOnly(nn.Module):
    """The MLD baseline condition: one token from the pooled text embedding; video is ignored. (B, Dt) -> (B, 1, D)."""

    def __init__(self, text_dim: int, dim: int):
        super().__init__()
        self.text = nn.Linear(text_dim, dim)
        self.n_tokens = 1

    def forward(self, text: Tensor, video: Tensor | None = None) -> tuple[Tensor, dict]:
        h = self.text(text)[:, None]                                      # (B, 1, D)
        return h, {"r_o": h}


def build_fusion(name: str, text_dim: int, video_dim: int, video_tokens: int, dim: int,
                 dmm_reading: str = "closer", n_heads: int = 4) -> nn.Module:
    """The fusion module called `name` (see FUSIONS). forward(text (B, Dt), video (B, Tv, Dv)) -> H (B, N_h, D), info."""
    if name not in FUSIONS:
        raise ValueError(f"unknown fusion {name!r}; expected one of: {', '.join(FUSIONS)}")
    spec = FUSIONS[name]
    if spec is None:
        return TextOnly(text_dim, dim)
    combine, mixer, branches, use_dmm = spec
    return FusionModule(text_dim, video_dim, video_tokens, dim, combine, mixer, branches, use_dmm,
                        dmm_reading, n_heads)
