"""Small conditioned data for notebooks 05-07: real where the project's caches have it, else a stated stand-in.

    data = demo.motion_text_video(cfg, n=64)   # dict: motion (N, T, 263) normalised, lengths, captions, labels,
                                               # text (N, Dt), video (N, Tv, Dv), mean, std, sources (what was used)
    cfg = demo.fit_config(cfg, data)           # denoiser widths follow the features found
Sources, in order of preference (each notebook prints `data["sources"]`):
    motion  the embedded dataset (synth.ensure_dataset)  | else four procedural actions made here (walk, run,
            wave, stand) through features.joints_to_features, so the 263 features are real HumanML3D features
    text    encoders.text.load_text_encoder(cfg.text)    | else a deterministic random projection of word hashes
    video   the encoder's feature cache (encoders/)      | else a motion-derived proxy: the joints, pooled into Tv
            time bins and passed through a fixed random projection (paired with the motion, like real features)
Also the 2-D toy of notebook 07: a class-conditioned mixture of Gaussians and a tiny MLP denoiser.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

ACTIONS = {  # label -> (captions, forward speed m/frame, leg swing rad, arm swing rad, wave)
    "walk": (["a person walks forward", "someone walks straight ahead"], 0.06, 0.45, 0.35, False),
    "run": (["a person runs forward quickly", "someone jogs ahead"], 0.14, 0.85, 0.7, False),
    "wave": (["a person waves with the right hand", "someone stands and waves"], 0.0, 0.0, 0.05, True),
    "stand": (["a person stands still", "someone stays in place"], 0.0, 0.0, 0.03, False),
}
LEGS = {"right": (2, 5, 8, 11), "left": (1, 4, 7, 10)}
ARMS = {"right": (17, 19, 21), "left": (16, 18, 20)}


def _rot_x(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)  # (T, 3, 3)


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _swing(joints: np.ndarray, chain: tuple, R: np.ndarray) -> None:
    """Rotate the joints of a chain below its first joint by R (T, 3, 3), in place. joints: (T, 22, 3)."""
    pivot = joints[:, chain[0]:chain[0] + 1]                                      # (T, 1, 3)
    idx = list(chain[1:])
    joints[:, idx] = np.einsum("tij,tnj->tni", R, joints[:, idx] - pivot) + pivot


def procedural_joints(action: str, n_frames: int, rng: np.random.Generator) -> np.ndarray:
    """A simple action on the uniform skeleton: (T, 22, 3) metres, y up, walking along +z."""
    from .skeleton import rest_pose
    _, speed, leg, arm, wave = ACTIONS[action]
    speed, leg, arm = (x * rng.uniform(0.8, 1.2) for x in (speed, leg, arm))
    t = np.arange(n_frames, dtype=np.float64)
    freq = (0.16 if action == "run" else 0.1) * rng.uniform(0.9, 1.1)
    phase = 2 * np.pi * freq * t + rng.uniform(0, 2 * np.pi)
    joints = np.repeat(rest_pose()[None], n_frames, axis=0)                       # (T, 22, 3)
    for side, sign in (("right", 1.0), ("left", -1.0)):
        _swing(joints, LEGS[side], _rot_x(sign * leg * np.sin(phase)))
        _swing(joints, ARMS[side], _rot_x(-sign * arm * np.sin(phase)))
    if wave:                                                                      # right arm up, forearm waves
        _swing(joints, ARMS["right"], _rot_z(np.full(n_frames, 2.6)))
        _swing(joints, ARMS["right"][1:], _rot_z(0.5 * np.sin(2 * np.pi * 0.15 * t)))
    joints[:, :, 1] += 0.02 * (leg > 0) * np.abs(np.sin(phase))[:, None]          # a little bounce
    yaw = rng.uniform(-0.01, 0.01) * t                                            # a gentle turn, rad
    root = joints[:, :1].copy()
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    rel = joints - root
    joints[..., 0], joints[..., 2] = c * rel[..., 0] + s * rel[..., 2], -s * rel[..., 0] + c * rel[..., 2]
    joints[..., 0] += root[..., 0]
    joints[..., 2] += root[..., 2]
    step = speed * np.stack([np.sin(yaw), np.cos(yaw)], -1)                        # travel along the heading
    joints[:, :, [0, 2]] += np.cumsum(step, axis=0)[:, None]
    return joints.astype(np.float32)


def _hash_text(captions: list[str], dim: int) -> Tensor:
    """Fallback text features: mean of per-word random vectors seeded by the word's hash, normalised. (N, dim)."""
    out = np.zeros((len(captions), dim), np.float32)
    for i, c in enumerate(captions):
        for w in c.lower().split():
            seed = int.from_bytes(hashlib.sha256(w.encode()).digest()[:4], "little")
            out[i] += np.random.default_rng(seed).standard_normal(dim).astype(np.float32)
    out /= np.linalg.norm(out, axis=1, keepdims=True) + 1e-8
    return torch.from_numpy(out)


def text_features(cfg, captions: list[str]) -> tuple[Tensor, str]:
    """Pooled text features (N, Dt) from the project's text encoder, or the hash fallback. Returns (feats, source)."""
    try:
        from .encoders.text import load_text_encoder
        enc = load_text_encoder(cfg.text)
        return torch.as_tensor(enc.encode(captions).pooled).float(), f"encoders.text ({cfg.text.name})"
    except Exception as e:                                                        # noqa: BLE001 - say why
        return _hash_text(captions, cfg.denoiser.text_dim), f"word-hash fallback ({type(e).__name__}: {e})"


def video_proxy(joints: list[np.ndarray], n_tokens: int, dim: int, seed: int = 0) -> Tensor:
    """Motion-derived stand-in for video features: joints pooled into n_tokens time bins, fixed projection.

    joints: list of (T_i, 22, 3). Root-relative positions, so the proxy sees pose like a camera that tracks the body.
    Returns (N, n_tokens, dim).
    """
    from .skeleton import rest_pose
    W = np.random.default_rng(seed).standard_normal((22 * 3 + 3, dim)).astype(np.float32) / np.sqrt(69) * 4
    rest = rest_pose().astype(np.float32)
    out = []
    for j in joints:
        rel = j - j[:, :1] * np.array([1, 0, 1], np.float32) - rest                 # pose change from rest, no travel
        vel = np.diff(j[:, 0], axis=0, prepend=j[:1, 0]) * 10                       # root velocity
        x = np.concatenate([rel.reshape(len(j), -1), vel], axis=1)                  # (T, 69)
        bins = np.array_split(np.arange(len(j)), n_tokens)
        out.append(np.tanh(np.stack([x[b].mean(0) for b in bins]) @ W))
    return torch.from_numpy(np.stack(out).astype(np.float32))


def _feature_folders(cfg) -> list[Path]:
    """Video feature caches of this profile (<cache>/<profile>/encoders/**/features), fine-tuned encoder first."""
    from .paths import cache_root
    root = cache_root() / cfg.profile / "encoders"
    folders = sorted(root.rglob("features")) if root.is_dir() else []
    return sorted(folders, key=lambda f: 0 if "finetuned" in f.parent.name else 1)


def _cached_video(folder: Path, ids: list[str]) -> Tensor:
    """(N, Tv, Dv) features of the given clips from one cache folder, first camera view."""
    return torch.from_numpy(np.stack([np.load(folder / f"{i}.npy")[0] for i in ids]).astype(np.float32))


def split(data: dict, n_held: int, seed: int = 0) -> tuple[dict, dict]:
    """Split a motion_text_video dict into (train, held-out) by clip, same sources and normalisation."""
    N = len(data["captions"])
    if not 0 < n_held < N:
        raise ValueError(f"split: n_held must be in 1..{N - 1}, got {n_held}")
    perm = torch.randperm(N, generator=torch.Generator().manual_seed(seed))
    parts = []
    for idx in (perm[n_held:], perm[:n_held]):
        d = dict(data)
        for k in ("motion", "lengths", "text", "video"):
            d[k] = data[k][idx]
        for k in ("captions", "labels"):
            d[k] = [data[k][int(i)] for i in idx]
        parts.append(d)
    return parts[0], parts[1]


def fit_config(cfg, data: dict):
    """cfg with the denoiser's video_tokens / video_dim / text_dim set to the widths of `data`'s features."""
    import dataclasses
    den = dataclasses.replace(cfg.denoiser, video_tokens=int(data["video"].shape[1]),
                              video_dim=int(data["video"].shape[2]), text_dim=int(data["text"].shape[1]))
    return dataclasses.replace(cfg, denoiser=den)


def motion_text_video(cfg, n: int = 64, n_frames: int = 60, seed: int = 0, use_dataset: bool = True,
                      stats: tuple | None = None, split: str = "train") -> dict:
    """N paired (motion, caption, text features, video features). See the module docstring for the sources.

    stats: (mean, std) to normalise with (a held-out set must reuse the training set's); default: these clips'.
    split: the dataset split to draw from (use "test" for a held-out set; procedural clips differ by seed).
    """
    from .features import features_to_joints, joints_to_features, mean_std
    rng = np.random.default_rng(seed)
    sources, motions, joints, captions, labels, ids, feature_folder = {}, [], [], [], [], None, None
    if use_dataset:
        try:
            from . import synth
            from .dataset import HumanML3D
            root = synth.ensure_dataset(cfg)
            ds = HumanML3D(root, split, random_crop=False, normalize=False, seed=seed)
            order = rng.permutation(len(ds))
            base = lambda k: ds.items[int(k)][0].split("#")[0]
            for folder in _feature_folders(cfg):                  # prefer clips that have real video features
                have = [k for k in order if (folder / f"{base(k)}.npy").is_file()]
                if len(have) >= 8:
                    order, feature_folder = np.array(have), folder
                    break
            else:
                feature_folder = None
            picks = order[:n]
            items = [ds[int(i)] for i in picks]
            motions = [it["motion"][:n_frames] for it in items]
            captions = [it["caption"] for it in items]
            ids = [it["id"].split("#")[0] for it in items]
            meta = json.loads((Path(root) / "metadata.json").read_text())["clips"] if (Path(root) / "metadata.json").is_file() else {}
            labels = ["+".join(meta[i]["actions"]) if i in meta else "?" for i in ids]
            joints = [features_to_joints(m) for m in motions]
            sources["motion"] = f"embedded dataset {root}"
        except Exception as e:                                                    # noqa: BLE001
            sources["motion_dataset_error"] = f"{type(e).__name__}: {e}"
            motions = []
    if not motions:
        names = list(ACTIONS)
        for i in range(n):
            a = names[i % len(names)]
            j = procedural_joints(a, n_frames + 1, rng)
            motions.append(joints_to_features(j, uniform=False))
            joints.append(features_to_joints(motions[-1]))
            captions.append(ACTIONS[a][0][rng.integers(len(ACTIONS[a][0]))])
            labels.append(a)
        sources["motion"] = "procedural walk / run / wave / stand (demo.procedural_joints)"
    mean, std = mean_std(motions) if stats is None else (np.asarray(stats[0]), np.asarray(stats[1]))
    T = max(len(m) for m in motions)
    motion = torch.zeros(len(motions), T, 263)
    for k, m in enumerate(motions):
        motion[k, :len(m)] = torch.from_numpy((m - mean) / std)
    text, sources["text"] = text_features(cfg, captions)
    c = cfg.denoiser
    if ids and feature_folder is not None:
        video = _cached_video(feature_folder, ids)
        sources["video"] = f"encoder feature cache {feature_folder.parent} (first view)"
    else:
        video = video_proxy(joints, c.video_tokens, c.video_dim, seed)
        sources["video"] = "motion-derived proxy (demo.video_proxy): no encoder feature cache for these clips"
    return {"motion": motion, "lengths": torch.tensor([len(m) for m in motions]), "captions": captions,
            "labels": labels, "text": text, "video": video, "mean": mean, "std": std, "sources": sources}


# ---- notebook 07: a 2-D toy diffusion -------------------------------------------------------------------------
CLASS_CENTERS = np.array([[-1.0, 1.0], [1.0, 1.0], [0.0, -1.2]])                   # 3 classes, 4 modes each


def toy_mixture(n: int, rng: np.random.Generator) -> tuple[Tensor, Tensor]:
    """n points from a class-conditioned mixture: each class is a ring of 4 tight Gaussians. -> x (n, 2), y (n,)."""
    y = rng.integers(0, len(CLASS_CENTERS), n)
    angle = rng.integers(0, 4, n) * np.pi / 2 + np.pi / 4
    x = CLASS_CENTERS[y] + 0.45 * np.stack([np.cos(angle), np.sin(angle)], 1) + 0.06 * rng.standard_normal((n, 2))
    return torch.tensor(x, dtype=torch.float32), torch.tensor(y)


class ToyDenoiser(nn.Module):
    """Tiny MLP eps-predictor for 2-D points: model(x_t (B, 1, 2), t (B,), H (B, 1, D)) -> eps (B, 1, 2).

    H is a learned class embedding (plus a "null" class for CFG), the toy analogue of the fused condition.
    """

    def __init__(self, n_classes: int = 3, dim: int = 32, hidden: int = 128):
        super().__init__()
        self.embed = nn.Embedding(n_classes + 1, dim)                                 # last row = null
        self.null_class = n_classes
        self.net = nn.Sequential(nn.Linear(2 + dim + 16, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(),
                                 nn.Linear(hidden, hidden), nn.SiLU(), nn.Linear(hidden, 2))

    def condition(self, y: Tensor) -> Tensor:
        return self.embed(y)[:, None]                                                 # (B, 1, D)

    def forward(self, x_t: Tensor, t: Tensor, H: Tensor) -> Tensor:
        from .models.skip_transformer import sinusoidal_embedding
        h = torch.cat([x_t[:, 0], H[:, 0], sinusoidal_embedding(t, 16)], dim=-1)
        return self.net(h)[:, None]


# ---- tiny trained models, cached by config ------------------------------------------------------------------
def _data_key(data: dict) -> dict:
    """What a cached model depends on in `data`: a hash of every tensor it trains on."""
    h = hashlib.sha256()
    for k in ("motion", "lengths", "text", "video"):
        h.update(data[k].detach().contiguous().numpy().tobytes())
    return {"sources": data["sources"], "n": len(data["captions"]), "data_sha256": h.hexdigest()[:16]}


def tiny_vae(cfg, data: dict, steps: int, lr: float = 1e-3, batch_size: int = 16, cache: bool = True,
             progress: bool = False):
    """Train the motion VAE on `data` with train.train (or load it from <cache>/<profile>/runs/demo_vae/<hash>).

    Returns (vae in eval mode, history).
    """
    from safetensors.torch import load_file, save
    from . import io as mio
    from .models import MotionVAE, vae_training_step
    from .paths import stage_dir
    from .train import train

    key = mio.config_hash({"vae": cfg.vae, "steps": [steps, lr, batch_size], **_data_key(data)})
    folder = stage_dir(cfg.profile, "runs") / "demo_vae" / key
    vae = MotionVAE(cfg.vae)
    if cache and (folder / "history.json").is_file():
        vae.load_state_dict(load_file(folder / "vae.safetensors"))
        return vae.eval(), mio.load_json(folder / "history.json")
    N = len(data["captions"])
    g = torch.Generator().manual_seed(0)

    def step_loss(step):
        i = torch.randint(0, N, (min(batch_size, N),), generator=g)
        return vae_training_step(vae, {"motion": data["motion"][i], "lengths": data["lengths"][i]})

    history = train(vae, step_loss, steps, lr, progress=progress, desc="VAE")
    if cache:
        mio.atomic_write_bytes(folder / "vae.safetensors", save({k: v.contiguous() for k, v in vae.state_dict().items()}))
        mio.save_json(folder / "config.json", cfg.vae)
        mio.save_json(folder / "history.json", history)
    return vae.eval(), history


def tiny_pipeline(cfg, data: dict, vae, den_steps: int, lr: float = 1e-3, batch_size: int = 16,
                  cache: bool = True, progress: bool = False, tag: str = "demo"):
    """Train a denoiser (cfg.denoiser: fusion, DASH, ...) on the latents of a trained `vae`, or load it.

    Uses train.train with losses.denoiser_training_step; saved as a MotionDuetPipeline folder under
    <cache>/<profile>/runs/<tag>/<hash> with history.json. Returns (pipeline, history).
    """
    from . import io as mio
    from .diffusion import Diffusion
    from .losses import denoiser_training_step
    from .models import Denoiser
    from .paths import stage_dir
    from .pipeline import MotionDuetPipeline
    from .train import train

    vae_hash = hashlib.sha256(b"".join(v.detach().numpy().tobytes() for v in vae.state_dict().values())).hexdigest()
    key = mio.config_hash({"denoiser": cfg.denoiser, "diffusion": cfg.diffusion, "vae": vae_hash[:16],
                           "steps": [den_steps, lr, batch_size], **_data_key(data)})
    folder = stage_dir(cfg.profile, "runs") / tag / key
    if cache and (folder / "config.json").is_file() and (folder / "history.json").is_file():
        return MotionDuetPipeline.load(folder), mio.load_json(folder / "history.json")
    with torch.no_grad():
        latent = vae.eval().encode(data["motion"], data["lengths"], sample=False)[0]       # (N, n, d) = mu
    den = Denoiser(cfg.denoiser, vae.latent_shape)
    diffusion = Diffusion(cfg.diffusion)
    N = len(data["captions"])
    g = torch.Generator().manual_seed(0)

    def step_loss(step):
        i = torch.randint(0, N, (min(batch_size, N),), generator=g)
        return denoiser_training_step(den, diffusion, {"latent": latent[i], "text": data["text"][i],
                                                       "video": data["video"][i]})

    history = train(den, step_loss, den_steps, lr, progress=progress, desc="denoiser")
    pipe = MotionDuetPipeline(vae, den, cfg.diffusion, cfg.guidance, cfg.text, data["mean"], data["std"])
    if cache:
        pipe.save(folder)
        mio.save_json(folder / "history.json", history)
    return pipe, history


@torch.no_grad()
def denoising_error(pipe, data: dict, with_video: bool = True, n_t: int = 8, seed: int = 0) -> float:
    """Held-out epsilon MSE (Eq. 14) of a pipeline's denoiser on `data`, averaged over n_t fixed timesteps."""
    from .diffusion import Diffusion
    den, vae = pipe.denoiser.eval(), pipe.vae.eval()
    z0 = vae.encode(data["motion"], data["lengths"], sample=False)[0]
    H, _ = den.encode_condition(data["text"], data["video"] if with_video else None)
    diffusion = Diffusion(pipe.diffusion_cfg)
    g = torch.Generator().manual_seed(seed)
    errs = []
    for t in torch.linspace(0, diffusion.train_steps - 1, n_t).long():
        noise = torch.randn(z0.shape, generator=g)
        tt = torch.full((len(z0),), int(t))
        errs.append(float(((den(diffusion.add_noise(z0, noise, tt), tt, H) - noise) ** 2).mean()))
    return float(np.mean(errs))
