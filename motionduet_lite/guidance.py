"""Classifier-free guidance and auto-guidance over the fused condition H (paper Sec. 3.1.2 and 3.3, Eqs. 4, 5, 11-13),
and CFG with separate video and text weights (Eq. 2: dual_cfg, make_dual_fn at the end of this module).

Both combine a strong and a weak noise prediction the same way (Eq. 13; Karras et al. 2024; docs/paper_notes.md#guidance):
    eps = (1 + omega) eps_strong - omega eps_weak        (omega = 0 -> eps_strong)
    CFG:  weak = the dropped condition H_null (T = 0, V = 0), learnt through condition dropout in training
    auto: weak = the same network on a perturbed H~: feature dropout (Eq. 11) or Gaussian noise (Eq. 12)
Strong and weak go through the network as ONE batch of 2B, so auto-guidance costs what CFG costs.

Where the perturbation acts (`GuidanceConfig.perturb_at`). H (B, N_h, D), N_h = 2 Tv tokens for DUET, reaches the
denoiser only through its condition head: H is flattened (N_h x D = 16 x 128 = 2,048 lite entries) and one
Linear maps it to `cond_tokens` tokens of width D, which join [z_t; time] in every self-attention layer.
    "H"       the paper's place: dropout / noise on the entries of H, before the head. The head sums 2,048
              perturbed entries into each output, so independent zeroing largely averages out there.
    "tokens"  on the condition tokens after the head (what the transformer reads): the same dropout or noise
              acts on the D entries of each token directly.
A model without `condition_tokens` (the toy MLP of notebook 07) only has "H". `prediction_gap` measures how much
weaker the weak model is: mean ||eps_strong - eps_weak|| / ||eps_strong||.
The paper's CFG row omega = 6.5 in this form equals MLD's guidance scale 7.5 (uncond + 7.5 (cond - uncond)).
`model` is anything called model(z_t, t, H) -> eps (the Denoiser, or the toy MLP of notebook 07).
Walkthrough: notebooks/07_auto_guidance.ipynb.
"""
from __future__ import annotations

import torch
from torch import Tensor

MODES = ("none", "cfg", "auto")
PERTURBATIONS = ("dropout", "noise")
PERTURB_AT = ("H", "tokens")


def perturb(H: Tensor, kind: str, p: float, generator: torch.Generator | None = None) -> Tensor:
    """The weak condition H~ from H (B, N, D).

    dropout (Eq. 11): zero a fraction p of the feature entries, rescale the rest by 1 / (1 - p) (torch Dropout);
    noise (Eq. 12):   H + eps, eps ~ N(0, (p * scale)^2), scale = the per-sample std of H ("p x feature scale").
    p = 0 returns H unchanged.
    """
    if not 0.0 <= p < 1.0:
        raise ValueError(f"perturbation p must be in [0, 1), got {p}")
    if p == 0:
        return H
    if kind == "dropout":
        keep = torch.rand(H.shape, generator=generator, device=_draw_device(generator)).to(H.device) >= p
        return H * keep.to(H.dtype) / (1.0 - p)
    if kind == "noise":
        scale = H.flatten(1).std(dim=1).reshape(-1, *[1] * (H.dim() - 1))      # (B, 1, 1)
        return H + p * scale * torch.randn(H.shape, generator=generator, device=_draw_device(generator)).to(H)
    raise ValueError(f"perturbation must be one of {PERTURBATIONS}, got {kind!r}")


def _draw_device(generator: torch.Generator | None):
    """Random numbers are drawn (in float32) where the generator lives, then moved: the same draw for any dtype."""
    return generator.device if generator is not None else None


def combine(strong: Tensor, weak: Tensor, omega: float) -> Tensor:
    """Eq. 13 (and Eq. 4 with weak = the null condition): (1 + omega) strong - omega weak."""
    if omega == 0:
        return strong
    return (1.0 + omega) * strong - omega * weak


def guided_prediction(model, z_t: Tensor, t: Tensor, H: Tensor, mode: str = "auto", omega: float = 1.25,
               kind: str = "dropout", p: float = 0.05, H_null: Tensor | None = None,
               generator: torch.Generator | None = None, H_weak: Tensor | None = None) -> Tensor:
    """One guided noise prediction; strong and weak share one forward pass of batch 2B.

    z_t: (B, ...); t: (B,); H: (B, N, D); H_null: (B, N, D) for CFG; H_weak: a ready weak condition (else drawn).
    """
    if mode not in MODES:
        raise ValueError(f"guidance mode must be one of {MODES}, got {mode!r}")
    if mode == "none" or omega == 0:
        return model(z_t, t, H)                                        # omega = 0: the strong prediction
    if H_weak is None:
        H_weak = weak_condition(H, mode, kind, p, H_null, generator)
    B = z_t.shape[0]
    eps = model(torch.cat([z_t, z_t]), torch.cat([t, t]), torch.cat([H, H_weak]))   # (2B, ...) one pass
    return combine(eps[:B], eps[B:], omega)


def weak_condition(H: Tensor, mode: str, kind: str = "dropout", p: float = 0.05, H_null: Tensor | None = None,
                   generator: torch.Generator | None = None) -> Tensor:
    """The weak branch's condition: H_null for CFG, the perturbed H~ for auto-guidance. (B, N, D)."""
    if mode == "cfg":
        if H_null is None:
            raise ValueError("CFG needs H_null, the dropped condition (Denoiser.null_condition)")
        return H_null
    if mode == "auto":
        return perturb(H, kind, p, generator)
    raise ValueError(f"weak_condition: mode must be cfg | auto, got {mode!r}")


def _check_at(at: str, model) -> None:
    if at not in PERTURB_AT:
        raise ValueError(f"guidance perturb_at must be one of {PERTURB_AT}, got {at!r}")
    if at == "tokens" and not hasattr(model, "condition_tokens"):
        raise ValueError("perturb_at='tokens' needs a model with condition_tokens(H) (the Denoiser)")


def weak_tokens(model, H: Tensor, kind: str = "dropout", p: float = 0.05,
                generator: torch.Generator | None = None) -> Tensor:
    """Strong and weak condition tokens for perturb_at="tokens": cat([c, perturb(c)]) with c =
    model.condition_tokens(H). (2B, n_cond, D)."""
    _check_at("tokens", model)
    cond = model.condition_tokens(H)
    return torch.cat([cond, perturb(cond, kind, p, generator)])


@torch.no_grad()
def prediction_gap(model, z_t: Tensor, t: Tensor, H: Tensor, kind: str = "dropout", p: float = 0.05,
                   at: str = "H", H_null: Tensor | None = None, seed: int = 0) -> dict:
    """How much weaker the weak model is: mean over samples of ||pred_strong - pred_weak|| / ||pred_strong||.

    kind: dropout | noise (auto-guidance, perturbed at `at`) or "null" (CFG's weak model: H_null). Also returns
    the relative change the perturbation makes to H and to the condition tokens (what the transformer reads).
    z_t (B, n, d), t (B,), H (B, N_h, D).
    """
    g = torch.Generator().manual_seed(seed)
    _check_at(at, model)
    B = H.shape[0]
    fast = hasattr(model, "condition_tokens")
    if kind == "null":
        if H_null is None:
            raise ValueError("prediction_gap: kind='null' needs H_null (Denoiser.null_condition)")
        H_w = H_null
    elif at == "H":
        H_w = perturb(H, kind, p, g)
    else:
        H_w = None
    if H_w is not None:
        cond = model.condition_tokens(torch.cat([H, H_w])) if fast else None
        dH = float(((H_w - H).flatten(1).norm(dim=1) / H.flatten(1).norm(dim=1)).mean())
    else:
        cond = weak_tokens(model, H, kind, p, g)
        dH = 0.0
    zz, tt = torch.cat([z_t, z_t]), torch.cat([t, t])
    eps = model(zz, tt, cond=cond) if fast else model(zz, tt, torch.cat([H, H_w]))
    strong, weak = eps[:B].flatten(1), eps[B:].flatten(1)
    gap = float(((strong - weak).norm(dim=1) / strong.norm(dim=1)).mean())
    dc = float(((cond[B:] - cond[:B]).flatten(1).norm(dim=1) / cond[:B].flatten(1).norm(dim=1)).mean()) \
        if cond is not None else float("nan")
    return {"gap": gap, "H_change": dH, "token_change": dc, "kind": kind, "p": p, "at": at}


def make_prediction_fn(model, H: Tensor, gcfg, H_null: Tensor | None = None, generator: torch.Generator | None = None,
                mode: str | None = None, omega: float | None = None):
    """A closure prediction_fn(z_t, t) for Diffusion.sample, from a GuidanceConfig (mode, omega, perturb, p, cfg_scale).

    The weak condition is drawn once per run: one degraded model M_2 for the whole trajectory (Eq. 13).
    For a Denoiser, the condition tokens of [H; H_weak] are also computed once (they do not depend on z_t, t),
    so each step costs one transformer pass of batch B (no guidance) or 2B (CFG, auto).
    """
    mode = gcfg.mode if mode is None else mode
    if mode not in MODES:
        raise ValueError(f"guidance mode must be one of {MODES}, got {mode!r}")
    if omega is None:
        omega = gcfg.cfg_scale if mode == "cfg" else gcfg.omega
    at = gcfg.perturb_at
    guided = mode != "none" and omega != 0
    fast = hasattr(model, "condition_tokens")
    if guided and mode == "auto" and at == "tokens":
        cond = weak_tokens(model, H, gcfg.perturb, gcfg.p, generator)        # (2B, n_cond, D): strong, weak
        HH = None
    else:
        if at not in PERTURB_AT:
            raise ValueError(f"guidance perturb_at must be one of {PERTURB_AT}, got {at!r}")
        HH = torch.cat([H, weak_condition(H, mode, gcfg.perturb, gcfg.p, H_null, generator)]) if guided else H
        cond = model.condition_tokens(HH) if fast else None
    B = H.shape[0]

    def prediction_fn(z_t: Tensor, t: Tensor) -> Tensor:
        zz, tt = (torch.cat([z_t, z_t]), torch.cat([t, t])) if guided else (z_t, t)
        eps = model(zz, tt, cond=cond) if fast else model(zz, tt, HH)
        return combine(eps[:B], eps[B:], omega) if guided else eps

    return prediction_fn


# ---- Eq. 2: classifier-free guidance with separate weights for the video and the text --------------------------
DUAL_READINGS = ("nested", "independent")


def dual_conditions(denoiser, text: Tensor, video: Tensor | None, video_mask: Tensor | None = None) -> Tensor:
    """The four conditions Eq. 2 needs, as one batch (4B, N_h, D): [H(V, T); H(V, 0); H(0, T); H(0, 0)].

    text: (B, Dt); video: (B, Tv, Dv) or None. A dropped modality is zero, as the paper drops a missing video.
    """
    B = text.shape[0]
    zero = torch.zeros_like(text)
    H_joint = denoiser.encode_condition(text, video, video_mask)[0]
    H_video = denoiser.encode_condition(zero, video, video_mask)[0]
    H_text = denoiser.encode_condition(text, None)[0]
    H_null = denoiser.null_condition(B, device=text.device)
    return torch.cat([H_joint, H_video, H_text, H_null])


def dual_cfg(joint: Tensor, video: Tensor, text: Tensor, null: Tensor, omega_v: float, omega_t: float,
             reading: str = "nested") -> Tensor:
    """Eq. 2 as a guided prediction from the four single-pass predictions (each (B, ...)), weights in omega form.

    nested:      null + (1 + omega_v) (video - null) + (1 + omega_t) (joint - video)
                 the video step, then the text step on top of it; omega_v = omega_t = omega gives Eq. 4 exactly,
                 (1 + omega) joint - omega null.
    independent: null + (1 + omega_v) (video - null) + (1 + omega_t) (text - null)
                 the literal sum of Eq. 2 (each condition's step from the unconditional prediction); it equals
                 Eq. 4 only when the two steps add up to the joint one. `text` is unused by nested, `joint` by
                 independent. Why two readings: docs/paper_notes.md#eq2-reading
    """
    if reading == "nested":
        return null + (1.0 + omega_v) * (video - null) + (1.0 + omega_t) * (joint - video)
    if reading == "independent":
        return null + (1.0 + omega_v) * (video - null) + (1.0 + omega_t) * (text - null)
    raise ValueError(f"dual guidance reading must be one of {DUAL_READINGS}, got {reading!r}")


def make_dual_fn(model, conditions: Tensor, omega_v: float = 1.25, omega_t: float = 1.25, reading: str = "nested"):
    """A closure f(z_t, t) for Diffusion.sample that applies Eq. 2 with separate video and text weights.

    conditions: (4B, N_h, D) from dual_conditions. Each step is one forward pass of batch 4B; for a Denoiser the
    condition tokens are computed once per run. Walkthrough: notebooks/07_auto_guidance.ipynb.
    """
    if reading not in DUAL_READINGS:
        raise ValueError(f"dual guidance reading must be one of {DUAL_READINGS}, got {reading!r}")
    if conditions.shape[0] % 4:
        raise ValueError(f"dual guidance: conditions must stack 4 groups of B (dual_conditions), "
                         f"got a batch of {conditions.shape[0]}")
    fast = hasattr(model, "condition_tokens")
    cond = model.condition_tokens(conditions) if fast else None

    def predict(z_t: Tensor, t: Tensor) -> Tensor:
        zz, tt = torch.cat([z_t] * 4), torch.cat([t] * 4)
        out = model(zz, tt, cond=cond) if fast else model(zz, tt, conditions)
        joint, video, text, null = out.chunk(4)
        return dual_cfg(joint, video, text, null, omega_v, omega_t, reading)

    return predict
