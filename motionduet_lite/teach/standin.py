"""Small conditioned data for notebooks 05-07: real where the project's caches have it, else a stated stand-in.

    data = teach.motion_text_video(cfg, n=64)  # dict: motion (N, T, 263) normalised, lengths, captions, labels,
                                               # text (N, Dt), video (N, Tv, Dv), mean, std, sources (what was used)
    cfg = teach.fit_config(cfg, data)          # denoiser widths follow the features found
Sources, in order of preference (each notebook prints `data["sources"]`):
    motion  the embedded dataset (synth.ensure_dataset)  | else four procedural actions (walk, run, wave, stand;
            teach.motions.procedural_joints) through features.joints_to_features, so the 263 features are real
            HumanML3D features
    text    encoders.text.load_text_encoder(cfg.text)    | else a deterministic random projection of word hashes
    video   the encoder's feature cache (encoders/)      | else a motion-derived proxy: the joints, pooled into Tv
            time bins and passed through a fixed random projection (paired with the motion, like real features)
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from .. import synth
from ..dataset import HumanML3D
from ..encoders.text import load_text_encoder
from ..features import features_to_joints, joints_to_features, mean_std
from ..paths import cache_root
from ..skeleton import rest_pose
from .motions import PROCEDURAL_ACTIONS, procedural_joints


def hash_text(captions: list[str], dim: int) -> Tensor:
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
        enc = load_text_encoder(cfg.text)
        return torch.as_tensor(enc.encode(captions).pooled).float(), f"encoders.text ({cfg.text.name})"
    except Exception as e:                                                        # noqa: BLE001 - say why
        return hash_text(captions, cfg.denoiser.text_dim), f"word-hash fallback ({type(e).__name__}: {e})"


def video_proxy(joints: list[np.ndarray], n_tokens: int, dim: int, seed: int = 0) -> Tensor:
    """Motion-derived stand-in for video features: joints pooled into n_tokens time bins, fixed projection.

    joints: list of (T_i, 22, 3). Root-relative positions, so the proxy sees pose like a camera that tracks the body.
    Returns (N, n_tokens, dim).
    """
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
    root = cache_root() / cfg.profile / "encoders"
    folders = sorted(root.rglob("features")) if root.is_dir() else []
    return sorted(folders, key=lambda f: 0 if "finetuned" in f.parent.name else 1)


def _cached_video(folder: Path, ids: list[str]) -> Tensor:
    """(N, Tv, Dv) features of the given clips from one cache folder, first camera view."""
    return torch.from_numpy(np.stack([np.load(folder / f"{i}.npy", allow_pickle=False)[0] for i in ids]).astype(np.float32))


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
    den = dataclasses.replace(cfg.denoiser, video_tokens=int(data["video"].shape[1]),
                              video_dim=int(data["video"].shape[2]), text_dim=int(data["text"].shape[1]))
    return dataclasses.replace(cfg, denoiser=den)


def motion_text_video(cfg, n: int = 64, n_frames: int = 60, seed: int = 0, use_dataset: bool = True,
                      stats: tuple | None = None, split: str = "train") -> dict:
    """N paired (motion, caption, text features, video features). See the module docstring for the sources.

    stats: (mean, std) to normalise with (a held-out set must reuse the training set's); default: these clips'.
    split: the dataset split to draw from (use "test" for a held-out set; procedural clips differ by seed).
    """
    rng = np.random.default_rng(seed)
    sources, motions, joints, captions, labels, ids, feature_folder = {}, [], [], [], [], None, None
    if use_dataset:
        try:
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
        names = list(PROCEDURAL_ACTIONS)
        for i in range(n):
            a = names[i % len(names)]
            j = procedural_joints(a, n_frames + 1, rng)
            motions.append(joints_to_features(j, uniform=False))
            joints.append(features_to_joints(motions[-1]))
            captions.append(PROCEDURAL_ACTIONS[a][0][rng.integers(len(PROCEDURAL_ACTIONS[a][0]))])
            labels.append(a)
        sources["motion"] = "procedural walk / run / wave / stand (teach.procedural_joints)"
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
        sources["video"] = "motion-derived proxy (teach.video_proxy): no encoder feature cache for these clips"
    return {"motion": motion, "lengths": torch.tensor([len(m) for m in motions]), "captions": captions,
            "labels": labels, "text": text, "video": video, "mean": mean, "std": std, "sources": sources}
