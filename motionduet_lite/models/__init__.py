"""MLD motion VAE, the latent denoiser, DUET and every fusion variant of the paper's ablation.

    from motionduet_lite.models import MotionVAE, Denoiser, build_fusion, FUSIONS, parameter_table
Walkthrough: notebooks/05_duet.ipynb (DUET), 06_dash.ipynb (DASH), 07_auto_guidance.ipynb (sampling).
"""
from __future__ import annotations

from torch import nn

from .denoiser import Denoiser
from .duet import DUET, FusionModule, dmm
from .fusion import FUSIONS, build_fusion
from .vae import MotionVAE, vae_loss, vae_training_step

__all__ = ["MotionVAE", "Denoiser", "DUET", "FusionModule", "dmm", "FUSIONS", "build_fusion", "vae_loss",
           "vae_training_step", "parameter_table", "format_parameter_table"]


def count_parameters(module: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)


def parameter_table(modules: dict[str, nn.Module], frozen: tuple[str, ...] = ()) -> list[dict]:
    """Rows like the paper's App. Tab. D.8: module name, component class, parameter count, trainable.

    modules: {"vae": vae, "denoiser": den, ...}. A denoiser also gets one row per part (fusion, transformer, ...).
    """
    rows = []
    for name, module in modules.items():
        rows.append({"module": name, "component": type(module).__name__, "params": count_parameters(module),
                     "trainable": name not in frozen})
        if isinstance(module, Denoiser):
            for part in ("fusion", "cond_head", "transformer", "dash_head"):
                sub = getattr(module, part)
                rows.append({"module": f"{name}.{part}", "component": type(sub).__name__,
                             "params": count_parameters(sub), "trainable": name not in frozen})
    return rows


def format_parameter_table(rows: list[dict]) -> str:
    """Markdown table of parameter_table rows, counts in millions (M) or thousands (K)."""
    def fmt(n: int) -> str:
        return f"{n / 1e6:.2f} M" if n >= 1e6 else f"{n / 1e3:.1f} K"
    lines = ["| Module name | Component | Param. count | Trainable |", "|---|---|---:|:---:|"]
    lines += [f"| {r['module']} | {r['component']} | {fmt(r['params'])} | {'yes' if r['trainable'] else 'no'} |"
              for r in rows]
    return "\n".join(lines)
