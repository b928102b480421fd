"""MotionDuetPipeline: text (and optional video features) in, 263-dim motion features and joints out.

    pipe = MotionDuetPipeline.from_config(cfg)            # fresh (untrained) models, or
    pipe = MotionDuetPipeline.load("runs/lite/duet")       # a saved folder: *.safetensors + config.json, no pickle
    out = pipe(["a person walks forward"], lengths=[60], video=None, seed=0)
    out["features"]  (B, T, 263) denormalised, zero past each length;  out["joints"] (B, T, 22, 3)

CLI: motionduet-lite generate --weights DIR --text "a person walks" --length 80 --out motion.npz

Steps: text encoder -> DUET (H, once) -> DDIM over the latent with CFG / auto-guidance -> VAE decode ->
denormalise -> forward kinematics. Walkthrough: notebooks/07_auto_guidance.ipynb.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from . import config as config_mod
from .diffusion import Diffusion
from .guidance import make_eps_fn
from .io import atomic_write_bytes, save_json
from .models import Denoiser, MotionVAE

FORMAT_VERSION = 1
SECTIONS = {"vae": config_mod.VAEConfig, "denoiser": config_mod.DenoiserConfig,
            "diffusion": config_mod.DiffusionConfig, "guidance": config_mod.GuidanceConfig,
            "text": config_mod.TextEncoderConfig}


def _section(cls, values: dict):
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(values) - names
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown field(s) {sorted(unknown)} in the saved config")
    return cls(**values)


class MotionDuetPipeline:
    """VAE + denoiser (with its fusion module) + DDIM + guidance, batched with per-sample lengths."""

    def __init__(self, vae: MotionVAE, denoiser: Denoiser, diffusion_cfg, guidance_cfg, text_cfg=None,
                 mean: np.ndarray | None = None, std: np.ndarray | None = None):
        self.vae, self.denoiser = vae.eval(), denoiser.eval()
        self.diffusion_cfg, self.guidance_cfg, self.text_cfg = diffusion_cfg, guidance_cfg, text_cfg
        self.diffusion = Diffusion(diffusion_cfg)
        n = vae.n_feats
        self.mean = np.zeros(n, np.float32) if mean is None else np.asarray(mean, np.float32).reshape(n)
        self.std = np.ones(n, np.float32) if std is None else np.asarray(std, np.float32).reshape(n)
        self._text_encoder = None

    @classmethod
    def from_config(cls, cfg, mean=None, std=None) -> "MotionDuetPipeline":
        vae = MotionVAE(cfg.vae)
        return cls(vae, Denoiser(cfg.denoiser, vae.latent_shape), cfg.diffusion, cfg.guidance, cfg.text, mean, std)

    # ---- conditions -----------------------------------------------------------------------------------
    def encode_text(self, text) -> Tensor:
        """list[str] -> pooled text features (B, Dt) through encoders.text; a (B, Dt) tensor passes through."""
        if isinstance(text, Tensor):
            return text.float()
        if isinstance(text, str):
            text = [text]
        if not text or any(not isinstance(s, str) or not s.strip() for s in text):
            raise ValueError("text: expected a non-empty list of non-empty strings (or a (B, Dt) feature tensor)")
        if self._text_encoder is None:
            from .encoders.text import load_text_encoder       # lazy: heavy, and only needed for strings
            self._text_encoder = load_text_encoder(self.text_cfg or config_mod.TextEncoderConfig())
        return torch.as_tensor(self._text_encoder.encode(list(text)).pooled).float()

    # ---- sampling -------------------------------------------------------------------------------------
    @torch.no_grad()
    def __call__(self, text, lengths, video: Tensor | None = None, video_mask=None, mode: str | None = None,
                 omega: float | None = None, seed: int | None = 0, generator: torch.Generator | None = None,
                 n_steps: int | None = None, progress: bool = True, return_joints: bool = True,
                 decode: bool = True, guidance=None) -> dict:
        """Generate motions. text: list[str] or (B, Dt); lengths: int or (B,) frames; video: (B, Tv, Dv) or None.

        mode: none | cfg | auto (default from the GuidanceConfig); omega overrides its weight; guidance: a
        GuidanceConfig for this call only (default: the pipeline's own, which is never changed).
        Returns features (B, T, 263) denormalised, features_norm, lengths (B,), joints (B, T, 22, 3) or None,
        latent (B, n, d); decode=False stops after the latent (for timing the denoising loop alone).
        """
        text_feats = self.encode_text(text)
        B = text_feats.shape[0]
        lengths = torch.as_tensor(lengths, dtype=torch.long).reshape(-1)
        lengths = lengths.expand(B).clone() if lengths.numel() == 1 else lengths
        if lengths.shape != (B,):
            raise ValueError(f"lengths: expected one per text ({B}), got {tuple(lengths.shape)}")
        if generator is None:
            generator = torch.Generator().manual_seed(seed if seed is not None else torch.seed() % 2 ** 31)
        H, _ = self.denoiser.encode_condition(text_feats, video, video_mask)        # (B, N_h, D) once
        guidance = guidance or self.guidance_cfg
        mode = mode or guidance.mode
        z_T = torch.randn((B, *self.vae.latent_shape), generator=generator)         # drawn first: same start for any
        H_null = self.denoiser.null_condition(B) if mode == "cfg" else None        # guidance setting and seed
        eps_fn = make_eps_fn(self.denoiser, H, guidance, H_null, generator, mode, omega)
        z = self.diffusion.sample(eps_fn, z_T.shape, generator, n_steps, z_T=z_T, progress=progress)
        if not decode:
            return {"latent": z, "lengths": lengths}
        feats_norm = self.vae.decode(z, lengths)                                      # (B, T, 263)
        valid = (torch.arange(feats_norm.shape[1])[None] < lengths[:, None])[..., None]
        feats = (feats_norm * torch.from_numpy(self.std) + torch.from_numpy(self.mean)) * valid
        joints = None
        if return_joints:
            from .features import features_to_joints                                 # lazy (lead's module)
            joints = features_to_joints(feats) * valid[..., None]
        return {"features": feats, "features_norm": feats_norm, "lengths": lengths, "joints": joints, "latent": z}

    # ---- save / load ----------------------------------------------------------------------------------
    def config_dict(self) -> dict:
        return {"format_version": FORMAT_VERSION, "vae": dataclasses.asdict(self.vae.cfg),
                "denoiser": dataclasses.asdict(self.denoiser.cfg),
                "diffusion": dataclasses.asdict(self.diffusion_cfg),
                "guidance": dataclasses.asdict(self.guidance_cfg),
                "text": dataclasses.asdict(self.text_cfg or config_mod.TextEncoderConfig())}

    def save(self, folder) -> Path:
        """Write vae.safetensors, denoiser.safetensors, stats.safetensors (mean, std) and config.json."""
        from safetensors.torch import save
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for name, module in (("vae", self.vae), ("denoiser", self.denoiser)):
            state = {k: v.detach().contiguous() for k, v in module.state_dict().items()}
            atomic_write_bytes(folder / f"{name}.safetensors", save(state))
        stats = {"mean": torch.from_numpy(self.mean.copy()), "std": torch.from_numpy(self.std.copy())}
        atomic_write_bytes(folder / "stats.safetensors", save(stats))
        save_json(folder / "config.json", self.config_dict())        # written last: marks the folder complete
        return folder

    @classmethod
    def load(cls, folder) -> "MotionDuetPipeline":
        from safetensors.torch import load_file
        folder = Path(folder)
        if not (folder / "config.json").is_file():
            raise FileNotFoundError(f"{folder}: no config.json (expected a folder written by MotionDuetPipeline.save)")
        d = json.loads((folder / "config.json").read_text())
        if d.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{folder}: format_version {d.get('format_version')!r}, expected {FORMAT_VERSION}")
        c = {name: _section(cls_, d[name]) for name, cls_ in SECTIONS.items()}
        vae = MotionVAE(c["vae"])
        den = Denoiser(c["denoiser"], vae.latent_shape)
        for name, module in (("vae", vae), ("denoiser", den)):
            path = folder / f"{name}.safetensors"
            if not path.is_file():
                raise FileNotFoundError(f"{path}: missing weights")
            module.load_state_dict(load_file(path), strict=True)
        stats = load_file(folder / "stats.safetensors")
        return cls(vae, den, c["diffusion"], c["guidance"], c["text"], stats["mean"].numpy(), stats["std"].numpy())


# ---- CLI: motionduet-lite generate ----------------------------------------------------------------------------
def add_arguments(parser) -> None:
    parser.add_argument("--weights", required=True, help="a folder written by MotionDuetPipeline.save")
    parser.add_argument("--text", action="append", required=True, help="a caption (repeat for a batch)")
    parser.add_argument("--length", type=int, nargs="+", default=[120], help="frames, one or one per text")
    parser.add_argument("--video", default="", help=".npy video features (B, Tv, Dv) or (B, V, Tv, Dv) (first view)")
    parser.add_argument("--mode", choices=["none", "cfg", "auto"], default=None, help="default: the saved config")
    parser.add_argument("--omega", type=float, default=None)
    parser.add_argument("--steps", type=int, default=None, help="DDIM steps (default: the saved config)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help=".npz with features (B, T, 263), joints (B, T, 22, 3), lengths")


def run(args) -> int:
    import io as _io
    pipe = MotionDuetPipeline.load(args.weights)
    video = None
    if args.video:
        if not Path(args.video).is_file():
            raise FileNotFoundError(f"--video {args.video}: no such file")
        v = np.load(args.video)
        video = torch.from_numpy((v[:, 0] if v.ndim == 4 else v).astype(np.float32))
    lengths = args.length if len(args.length) > 1 else args.length * len(args.text)
    out = pipe(args.text, lengths, video=video, mode=args.mode, omega=args.omega, seed=args.seed, n_steps=args.steps)
    buf = _io.BytesIO()
    np.savez(buf, features=out["features"].numpy(), joints=out["joints"].numpy(), lengths=out["lengths"].numpy())
    atomic_write_bytes(args.out, buf.getvalue())
    print(f"wrote {args.out}: {len(args.text)} motion(s), {max(lengths)} frames max")
    return 0
