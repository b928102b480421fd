"""MotionDuetPipeline: text (and optional video features) in, 263-dim motion features and joints out.

Shaped like a diffusers pipeline:

    pipe = MotionDuetPipeline.from_pretrained("weights/lite/ours_filtered")   # safetensors + config.json, no pickle
    pipe = pipe.to("cuda")                      # or .to(torch.float64), .to("cuda", torch.float16): every module
    out = pipe(["a person walks forward"], lengths=[60], seed=0)          # noise drawn on pipe.device
    out.features (B, T, 263) de-normalised, zero past each length;  out.joints (B, T, 22, 3);  out.lengths, out.texts
    pipe.save_pretrained("my_model")            # the same files, plus a model card (README.md)

`MotionDuetPipeline.from_config(cfg)` builds fresh (untrained) models. A folder of an older weights format
(config.json's format_version, weights.FORMAT_VERSION) stops with the command that converts it
(docs/weights_format.md). Guidance settings come from the saved GuidanceConfig unless the call passes `guidance=`
(a GuidanceConfig) or `mode=` / `omega=`; nothing on the pipeline is changed by a call.

CLI: motionduet-lite generate --weights DIR --text "a person walks" --length 80 --out motion.bvh (generate.py)

Steps: text encoder -> DUET (H, once) -> DDIM over the latent with CFG / auto-guidance -> VAE decode ->
de-normalise -> forward kinematics. Walkthrough: notebooks/00_quickstart.ipynb, 07_auto_guidance.ipynb.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save
from torch import Tensor

from . import config as config_mod
from . import weights as W
from .diffusion import Diffusion
from .encoders.text import load_text_encoder
from .features import features_to_joints
from .guidance import MODES, make_prediction_fn
from .io import atomic_write_bytes, atomic_write_text, save_json, sha256_bytes, sha256_file
from .losses import dash_acts
from .models import Denoiser, MotionVAE

FORMAT_VERSION = W.FORMAT_VERSION
SECTIONS = {"vae": config_mod.VAEConfig, "denoiser": config_mod.DenoiserConfig,
            "diffusion": config_mod.DiffusionConfig, "guidance": config_mod.GuidanceConfig,
            "text": config_mod.TextEncoderConfig}
FILES = ("vae.safetensors", "denoiser.safetensors", "stats.safetensors", "config.json")   # config.json last
TRAINED_MAX_FRAMES = config_mod.DataConfig.max_frames    # HumanML3D clips: 40..196 frames


@dataclasses.dataclass
class MotionDuetOutput:
    """What a pipeline call returns. `out["features"]` works as well as `out.features` (older code used a dict)."""
    features: Tensor | None            # (B, T, 263) de-normalised, zero past each length (None when decode=False)
    joints: Tensor | None              # (B, T, 22, 3), or None (return_joints=False)
    lengths: Tensor                    # (B,) frames, long
    texts: list[str] | None            # the captions (None when text features were passed in)
    features_norm: Tensor | None = None  # (B, T, 263) as the VAE decodes them (normalised)
    latent: Tensor | None = None       # (B, n, d) the DDIM result

    def __getitem__(self, key: str):
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def keys(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self)]


class MotionDuetPipeline:
    """VAE + denoiser (with its fusion module and DASH head) + DDIM + guidance, batched with per-sample lengths."""

    def __init__(self, vae: MotionVAE, denoiser: Denoiser, diffusion_cfg, guidance_cfg, text_cfg=None,
                 mean: np.ndarray | None = None, std: np.ndarray | None = None, profile: str | None = None,
                 max_frames: int = TRAINED_MAX_FRAMES, card: dict | None = None):
        self.vae, self.denoiser = vae.eval(), denoiser.eval()
        self.diffusion_cfg, self.guidance_cfg = diffusion_cfg, guidance_cfg
        self.text_cfg = text_cfg or config_mod.TextEncoderConfig()
        self.diffusion = Diffusion(diffusion_cfg)
        n = vae.n_feats
        self.mean = np.zeros(n, np.float32) if mean is None else np.asarray(mean, np.float32).reshape(n)
        self.std = np.ones(n, np.float32) if std is None else np.asarray(std, np.float32).reshape(n)
        self.profile, self.max_frames, self.card = profile, int(max_frames), dict(card or {})
        self.source: Path | None = None          # the folder it was loaded from
        self._text_encoder = None

    @classmethod
    def from_config(cls, cfg, mean=None, std=None) -> "MotionDuetPipeline":
        vae = MotionVAE(cfg.vae)
        return cls(vae, Denoiser(cfg.denoiser, vae.latent_shape), cfg.diffusion, cfg.guidance, cfg.text, mean, std,
                   profile=cfg.profile, max_frames=cfg.data.max_frames)

    # ---- device and dtype ------------------------------------------------------------------------------
    @property
    def device(self) -> torch.device:
        return next(self.denoiser.parameters()).device

    @property
    def dtype(self) -> torch.dtype:
        return next(self.denoiser.parameters()).dtype

    def to(self, *args, **kwargs) -> "MotionDuetPipeline":
        """Move every module (VAE, denoiser with its fusion and DASH heads, the text encoder) like nn.Module.to:
        .to("cuda"), .to(torch.float64), .to("cuda", torch.float16), .to(device=..., dtype=...). Returns self."""
        device, dtype = _parse_to(args, kwargs)
        if dtype is not None and not dtype.is_floating_point:
            raise ValueError(f"MotionDuetPipeline.to: dtype must be a floating type, got {dtype}")
        for module in (self.vae, self.denoiser):
            module.to(device=device, dtype=dtype)
        if self._text_encoder is not None and device is not None and hasattr(self._text_encoder, "model"):
            self._text_encoder.model.to(device)       # the frozen encoder keeps its own dtype (features are cast)
        return self

    # ---- conditions -----------------------------------------------------------------------------------
    def encode_text(self, text) -> Tensor:
        """list[str] -> pooled text features (B, Dt) through encoders.text; a (B, Dt) tensor passes through.
        Warns when a caption is longer than text.max_tokens (the encoder reads only its first tokens)."""
        if isinstance(text, Tensor):
            return text.to(self.device, self.dtype)
        if isinstance(text, str):
            text = [text]
        if not text or any(not isinstance(s, str) or not s.strip() for s in text):
            raise ValueError("text: expected a non-empty list of non-empty strings (or a (B, Dt) feature tensor)")
        enc = self.text_encoder()
        for i, n in enumerate(enc.count_tokens(list(text))):
            if n > enc.max_tokens:
                warnings.warn(f"text {i} has {n} tokens; the text encoder reads only the first {enc.max_tokens} "
                              f"(text.max_tokens), so the rest is ignored: {text[i][:60]!r}...", stacklevel=3)
        return torch.as_tensor(enc.encode(list(text)).pooled).to(self.device, self.dtype)

    def text_encoder(self):
        """The frozen text encoder named by the saved TextEncoderConfig, loaded on first use."""
        if self._text_encoder is None:
            self._text_encoder = load_text_encoder(self.text_cfg)
            if hasattr(self._text_encoder, "model"):
                self._text_encoder.model.to(self.device)
        return self._text_encoder

    def check_lengths(self, lengths, batch: int) -> Tensor:
        """(B,) long lengths from an int or a sequence: whole numbers >= 1 (a warning above the trained maximum)."""
        values = np.asarray(lengths.tolist() if isinstance(lengths, Tensor) else lengths, dtype=object).reshape(-1)
        if values.size == 1:
            values = np.repeat(values, batch)
        if values.shape != (batch,):
            raise ValueError(f"lengths: expected one per text ({batch}), got {values.size}")
        out = []
        for i, v in enumerate(values):
            ok = isinstance(v, (int, np.integer)) and not isinstance(v, bool)
            if isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
                ok = True
            if not ok:
                raise ValueError(f"lengths[{i}]: expected a whole number of frames, got {v!r}")
            if int(v) < 1:
                raise ValueError(f"lengths[{i}]: expected at least 1 frame, got {int(v)}")
            out.append(int(v))
        if max(out) > self.max_frames:
            warnings.warn(f"lengths {[n for n in out if n > self.max_frames]} exceed the trained maximum of "
                          f"{self.max_frames} frames ({self.max_frames / 20:.1f} s at 20 fps); the model never saw "
                          "such lengths, expect poor motion past it", stacklevel=3)
        return torch.tensor(out, dtype=torch.long)

    def resolve_guidance(self, guidance=None, mode: str | None = None, omega: float | None = None):
        """(GuidanceConfig, mode, omega) for a call: `guidance` (default: self.guidance_cfg), then mode / omega."""
        g = self.guidance_cfg if guidance is None else guidance
        if not isinstance(g, config_mod.GuidanceConfig):
            raise ValueError(f"guidance: expected a config.GuidanceConfig, got {type(g).__name__}")
        mode = g.mode if mode is None else mode
        if mode not in MODES:
            raise ValueError(f"guidance mode must be one of {', '.join(MODES)}, got {mode!r}")
        if omega is None:
            omega = g.cfg_scale if mode == "cfg" else g.omega
        if not (isinstance(omega, (int, float)) and math.isfinite(omega) and omega >= 0):
            raise ValueError(f"omega: expected a finite number >= 0 (0 = no guidance), got {omega!r}")
        if not 0.0 <= g.p < 1.0:
            raise ValueError(f"guidance.p: expected a perturbation in [0, 1), got {g.p!r}")
        return g, mode, float(omega)

    # ---- sampling -------------------------------------------------------------------------------------
    @torch.no_grad()
    def __call__(self, text, lengths, video: Tensor | None = None, video_mask=None, mode: str | None = None,
                 omega: float | None = None, seed: int | None = 0, generator: torch.Generator | None = None,
                 n_steps: int | None = None, progress: bool = True, return_joints: bool = True,
                 decode: bool = True, guidance=None) -> MotionDuetOutput:
        """Generate motions. text: list[str] or (B, Dt); lengths: int or (B,) frames; video: (B, Tv, Dv) or None.

        guidance: a GuidanceConfig for this call (default: the saved one); mode (none | cfg | auto) and omega
        override it. generator: a torch.Generator on pipe.device (default: one seeded with `seed` there).
        decode=False stops after the latent (for timing the denoising loop alone; features and joints None).
        """
        if not isinstance(text, (str, list, tuple, Tensor)):
            raise ValueError(f"text: expected a caption (str), a non-empty list of captions or a (B, Dt) text "
                             f"feature tensor, got {type(text).__name__}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or not -2 ** 63 <= int(seed) < 2 ** 64):
            raise ValueError(f"seed: expected None or a whole number that fits in 64 bits, got {seed!r}")
        texts = [text] if isinstance(text, str) else (None if isinstance(text, Tensor) else list(text))
        gcfg, mode, omega = self.resolve_guidance(guidance, mode, omega)
        text_feats = self.encode_text(text)
        B = text_feats.shape[0]
        lengths = self.check_lengths(lengths, B)
        device, dtype = self.device, self.dtype
        if generator is None:
            generator = torch.Generator(device=device).manual_seed(seed if seed is not None else torch.seed() % 2 ** 31)
        if video is not None:
            video = torch.as_tensor(video).to(device, dtype)
        H, _ = self.denoiser.encode_condition(text_feats, video, video_mask)        # (B, N_h, D) once
        # drawn first, in float32 on the generator's device: the same start for any guidance setting and dtype
        z_T = torch.randn((B, *self.vae.latent_shape), generator=generator, device=generator.device)
        z_T = z_T.to(device, dtype)
        H_null = None
        if mode == "cfg":                                                          # T = 0, V = 0
            H_null = self.denoiser.encode_condition(text_feats.new_zeros(B, self.denoiser.cfg.text_dim))[0]
        prediction_fn = make_prediction_fn(self.denoiser, H, gcfg, H_null, generator, mode, omega)
        z = self.diffusion.sample(prediction_fn, z_T.shape, generator, n_steps, z_T=z_T, progress=progress)
        lengths = lengths.to(device)
        if not decode:
            return MotionDuetOutput(None, None, lengths, texts, latent=z)
        feats_norm = self.vae.decode(self.vae.from_diffusion(z), lengths)         # (B, T, 263)
        valid = (torch.arange(feats_norm.shape[1], device=device)[None] < lengths[:, None])[..., None]
        std, mean = (torch.from_numpy(a).to(device, dtype) for a in (self.std, self.mean))
        feats = (feats_norm * std + mean) * valid
        joints = None
        if return_joints:
            joints = features_to_joints(feats) * valid[..., None]
        return MotionDuetOutput(feats, joints, lengths, texts, feats_norm, z)

    # ---- save / load ----------------------------------------------------------------------------------
    def config_dict(self) -> dict:
        d = {"format_version": FORMAT_VERSION, "vae": dataclasses.asdict(self.vae.cfg),
             "denoiser": dataclasses.asdict(self.denoiser.cfg),
             "diffusion": dataclasses.asdict(self.diffusion_cfg),
             "guidance": dataclasses.asdict(self.guidance_cfg),
             "text": dataclasses.asdict(self.text_cfg), "max_frames": self.max_frames}
        if self.profile:
            d["profile"] = self.profile
        if self.card:
            d["card"] = self.card
        return d

    def save_pretrained(self, folder, card: dict | None = None) -> Path:
        """Write vae.safetensors, denoiser.safetensors, stats.safetensors (mean, std), config.json (last: it
        marks the folder complete) and README.md, a model card. card: {"data": str, "quality": {metric: value},
        "quality_source": path, "quality_note": str, "notes": str}, merged over the card this pipeline was loaded with."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.card.update(card or {})
        for name, module in (("vae", self.vae), ("denoiser", self.denoiser)):     # saved as float32 on the CPU
            state = {k: v.detach().to("cpu", torch.float32 if v.is_floating_point() else v.dtype).contiguous()
                     for k, v in module.state_dict().items()}
            atomic_write_bytes(folder / f"{name}.safetensors", save(state))
        stats = {"mean": torch.from_numpy(self.mean.copy()), "std": torch.from_numpy(self.std.copy())}
        atomic_write_bytes(folder / "stats.safetensors", save(stats))
        save_json(folder / "config.json", self.config_dict())
        write_model_card(folder, self)
        return folder

    @classmethod
    def from_pretrained(cls, folder, device=None, dtype=None) -> "MotionDuetPipeline":
        """Load a folder written by save_pretrained. Every file is checked before use: a truncated safetensors,
        a missing section or tensor, a shape that does not match the saved config, or a JSON value of the
        wrong type stops with one line naming the file and the field."""
        folder = Path(folder)
        cpath = folder / "config.json"
        if not cpath.is_file():
            raise FileNotFoundError(f"{folder}: no config.json (expected a folder written by "
                                    "MotionDuetPipeline.save_pretrained)")
        d = W.read_json(cpath)
        W.check_format(cpath, d, folder)
        profile = W.field(cpath, d, "profile", str) if "profile" in d else None
        if profile is not None and profile not in config_mod.PROFILE_NAMES:
            raise W.WeightsError(f"{cpath}: field 'profile' is {profile!r}, expected one of "
                                 f"{', '.join(config_mod.PROFILE_NAMES)}")
        max_frames = W.field(cpath, d, "max_frames", int) if "max_frames" in d else TRAINED_MAX_FRAMES
        if max_frames < 1:
            raise W.WeightsError(f"{cpath}: field 'max_frames' must be >= 1, got {max_frames}")
        card = W.field(cpath, d, "card", dict) if "card" in d else None
        c = W.config_sections(cpath, d, SECTIONS, profile or "lite")
        try:
            vae = MotionVAE(c["vae"])
            den = Denoiser(c["denoiser"], vae.latent_shape)
        except (ValueError, AssertionError, RuntimeError) as e:
            raise W.WeightsError(f"{cpath}: the saved vae / denoiser sections do not build a model "
                                 f"({W._short(e)})") from None
        W.load_module(vae, folder / "vae.safetensors", "vae section")
        W.load_module(den, folder / "denoiser.safetensors", "denoiser section")
        spath = folder / "stats.safetensors"
        stats = W.read_safetensors(spath)
        W.check_state(spath, stats, {"mean": torch.zeros(vae.n_feats), "std": torch.zeros(vae.n_feats)},
                      f"{vae.n_feats} features")
        if not (stats["std"] > 0).all():
            raise W.WeightsError(f"{spath}: tensor 'std' has zero or negative entries (expected > 0 everywhere)")
        pipe = cls(vae, den, c["diffusion"], c["guidance"], c["text"], stats["mean"].numpy(), stats["std"].numpy(),
                   profile=profile, max_frames=max_frames, card=card)
        pipe.source = folder
        if device is not None or dtype is not None:
            pipe.to(device=device, dtype=dtype)
        return pipe


def _parse_to(args: tuple, kwargs: dict):
    """(device, dtype) from .to()'s arguments, in any order, as nn.Module.to takes them."""
    device, dtype = kwargs.pop("device", None), kwargs.pop("dtype", None)
    if kwargs:
        raise TypeError(f"MotionDuetPipeline.to: unexpected argument(s) {sorted(kwargs)}")
    for a in args:
        if isinstance(a, torch.dtype):
            dtype = a
        elif isinstance(a, (str, torch.device)):
            device = a
        else:
            raise TypeError(f"MotionDuetPipeline.to: expected a device or a dtype, got {a!r}")
    return (torch.device(device) if device is not None else None), dtype


def weights_hash(folder) -> str:
    """SHA-256 over a pipeline folder's weight and config files (README.md excluded), in a fixed order."""
    folder = Path(folder)
    return sha256_bytes("".join(f"{name}:{sha256_file(folder / name)}\n" for name in FILES).encode())


LICENCE = ("Code: MIT (pyproject.toml). Weights trained on the project's own generated data (the default) are MIT "
           "too; weights trained on a HumanML3D folder (data.root) fall under AMASS's licence, which forbids "
           "redistributing them.")


def model_card(pipe: MotionDuetPipeline) -> str:
    """The README.md of a saved pipeline folder: what the model is, its data, profile, quality row, licence."""
    card, den, vae = pipe.card, pipe.denoiser.cfg, pipe.vae.cfg
    n_params = sum(p.numel() for m in (pipe.vae, pipe.denoiser) for p in m.parameters())
    g = pipe.guidance_cfg
    if dash_acts(pipe.denoiser):                   # a text-only model had no DASH, whatever its config says
        align = f"DASH loss `{den.dash_loss}` with weight {den.dash_weight}"
    else:
        align = "no DASH loss" + ("" if pipe.denoiser.has_video else ": text only, no video")
    lines = ["---", "license: mit", "library_name: motionduet_lite", "tags: [text-to-motion, humanml3d, diffusion]",
             "---", "", "# MotionDuet (lite reproduction) pipeline", "",
             "A latent-diffusion text-to-motion model in the MotionDuet layout (MLD VAE + denoiser, fusion "
             f"`{den.fusion}`, {align}). Outputs HumanML3D's 263 features per frame and 22 joints.", "",
             "| | |", "|---|---|",
             f"| profile | `{pipe.profile or 'not recorded'}` |",
             f"| data | {card.get('data', 'not recorded')} |",
             f"| VAE | {vae.n_layers} layers, width {vae.d_model}, latent {vae.latent_tokens} x {vae.latent_dim} |",
             f"| denoiser | {den.n_layers} layers, width {den.d_model}, text {den.text_dim}-d "
             f"({pipe.text_cfg.name}), video {den.video_tokens} x {den.video_dim} |",
             f"| parameters | {n_params:,} (VAE + denoiser) |",
             f"| sampling | DDIM {pipe.diffusion_cfg.sample_steps} steps, prediction `{pipe.diffusion_cfg.prediction}`, "
             f"guidance `{g.mode}` (omega {g.omega}, {g.perturb} {g.p}; CFG scale {g.cfg_scale}) |",
             f"| lengths | 1..{pipe.max_frames} frames at 20 fps (the trained maximum) |", ""]
    quality = card.get("quality")
    lines += ["## Quality", ""]
    if quality:
        keys = list(quality)
        lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys),
                  "| " + " | ".join(_fmt(quality[k]) for k in keys) + " |", ""]
        if card.get("quality_source"):
            note = f" ({card['quality_note']})" if card.get("quality_note") else ""
            lines += [f"From `{card['quality_source']}`{note}: mean ± interval as stored there, measured with the "
                      "project's T2M-style evaluator trained on the same kind of data (not the official one).", ""]
    else:
        lines += ["No evaluation recorded for these weights.", ""]
    if card.get("notes"):
        lines += [str(card["notes"]), ""]
    lines += ["## Use", "", "```python", "from motionduet_lite.pipeline import MotionDuetPipeline",
              "pipe = MotionDuetPipeline.from_pretrained(\"<this folder>\")",
              "out = pipe([\"a person walks forward\"], lengths=[120], seed=0)   # out.features, out.joints", "```",
              "", "## Licence", "", LICENCE, ""]
    return "\n".join(lines)


def _fmt(v) -> str:
    if isinstance(v, dict) and "mean" in v:
        return f"{v['mean']:.3f} ± {v['interval']:.3f}" if "interval" in v else f"{v['mean']:.3f}"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def write_model_card(folder, pipe: MotionDuetPipeline) -> Path:
    return atomic_write_text(Path(folder) / "README.md", model_card(pipe))


def quality_from_result(path) -> dict:
    """The card's quality row from a result JSON of the evaluation (metrics: {name: {mean, interval}})."""
    d = W.read_json(path)
    metrics = W.field(path, d, "metrics", dict)
    keep = ("R_precision_top1", "R_precision_top3", "FID", "MM_Dist", "Diversity", "MultiModality")
    return {k: {"mean": metrics[k]["mean"], "interval": metrics[k].get("interval", 0.0)} for k in keep if k in metrics}
