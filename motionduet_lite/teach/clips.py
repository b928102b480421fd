"""Video clips for the encoder notebook (04), from the best source available:

    1. "cache"   the profile's rendered dataset (stage_dir(profile, "renders") + its HumanML3D-layout data)
    2. "render"  hand-made swing/walk motions (teach.motions) rendered now with the real skinned body and cameras
    3. "toy"     coloured blobs (teach.blobs) when rendering is unavailable (no EGL)

    d = notebook_data(cfg)      {"videos": VideoSet, "targets": (N, Tv, D), "labels": [...], "train": idx,
                                 "test": idx, "source": "cache" | "render" | "toy"}
Targets are normalised HumanML3D 263-features at the token times (toy: the blob's own motion features).
"""
from __future__ import annotations

import numpy as np

from .. import features, paths
from ..encoders.data import VideoSet, clip_actions, motion_targets, read_split, render_frames, resample_to_tokens
from ..render import job
from .blobs import toy_clips
from .motions import swing_motion

DEMO_KINDS = ("in place", "walk", "turn", "walk + turn")


def _from_cache(cfg) -> dict | None:
    root = paths.cache_root() / cfg.profile / "renders"
    data_root = paths.cache_root() / cfg.profile / "data"
    if not (root / "manifest.json").is_file() or not (data_root / "train.txt").is_file():
        return None
    videos = VideoSet.from_render_root(root)
    if videos.shape[1:4] != (cfg.video.num_frames, cfg.video.image_size, cfg.video.image_size):
        return None
    index = {c: i for i, c in enumerate(videos.ids)}
    train = [index[i] for i in read_split(data_root, "train") if i in index]
    test = [index[i] for i in read_split(data_root, "test") if i in index]
    if len(train) < 5 or len(test) < 2:
        return None
    y = motion_targets(data_root, videos.ids, cfg.video.num_frames, cfg.video.tubelet_size, render_frames(root))
    return dict(videos=videos, targets=y, labels=clip_actions(data_root, videos.ids), train=np.array(train),
                test=np.array(test), source="cache")


def _from_render(cfg, n: int, seed: int) -> dict | None:
    try:
        job.init_worker(dict(vars(cfg.render), n_frames=cfg.video.num_frames, resolution=cfg.video.image_size),
                        ".", ".")
    except Exception as e:   # no EGL / render module not ready: fall back to the toy clips
        print(f"[teach.clips] rendering unavailable ({type(e).__name__}: {e}); using toy clips")
        return None
    rng = np.random.default_rng(seed)
    vids, feats, frames, labels = [], [], [], []
    for i in range(n):
        kind = DEMO_KINDS[i % len(DEMO_KINDS)]
        speed = rng.uniform(0.02, 0.05) if "walk" in kind else 0.0
        turn = rng.choice([-1, 1]) * rng.uniform(1.0, 2.5) if "turn" in kind else 0.0
        joints = swing_motion(T=int(rng.integers(40, 80)), amplitude=rng.uniform(0.2, 0.8), speed=speed,
                             turn=turn, seed=seed * 1000 + i)
        video, idx = job.render_motion(joints)
        vids.append(video)
        feats.append(features.joints_to_features(joints))
        frames.append(idx)
        labels.append(kind)
    mean, std = features.mean_std(feats)
    y = np.stack([resample_to_tokens(features.normalize(f, mean, std), cfg.video.num_frames,
                                     cfg.video.tubelet_size, fr) for f, fr in zip(feats, frames)])
    n_test = max(2, n // 4)
    return dict(videos=VideoSet(np.stack(vids)), targets=y, labels=labels, train=np.arange(n - n_test),
                test=np.arange(n - n_test, n), source="render")


def _from_toy(cfg, n: int, seed: int) -> dict:
    videos, motion, actions = toy_clips(n, cfg.video.num_frames, cfg.video.image_size, seed)
    y = np.stack([resample_to_tokens(m, cfg.video.num_frames, cfg.video.tubelet_size) for m in motion])
    n_test = max(2, n // 4)
    return dict(videos=VideoSet(videos), targets=y, labels=actions, train=np.arange(n - n_test),
                test=np.arange(n - n_test, n), source="toy")


def notebook_data(cfg, n: int = 48, seed: int = 0, sources=("cache", "render", "toy")) -> dict:
    for s in sources:
        d = _from_cache(cfg) if s == "cache" else _from_render(cfg, n, seed) if s == "render" else \
            _from_toy(cfg, n, seed)
        if d is not None:
            return d
    raise ValueError(f"no clip source among {sources} is available")
