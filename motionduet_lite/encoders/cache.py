"""The feature job: video features for every clip and view, cached on disk for the denoiser.

    tag = feature_tag(name, encoder, videos)            e.g. "finetuned-3f2a9c01b7de": stage name + hash
    build_features(encoder, videos, out_root, tag)      <out_root>/<tag>/features/<ID>.npy  (4, Tv, D) float32
    load_features(out_root, tag, ids) -> (N, 4, Tv, D)

The tag hashes the encoder's architecture and weights and the clips' content (render manifest sha256s), so
features from different encoders or renders never mix;
<tag>/config.json records both. Each clip is written atomically and clips already on disk are skipped, so an
interrupted job resumes. All views of a clip go through the encoder as one batch of 4, so a clip's bytes do
not depend on which other clips ran in the same call (a resumed run writes identical files).
The pooled vector of a view is V.mean(0) (equal-size tubelets make the two means agree).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .. import io as mio
from .video import VideoViT, preprocess


def weights_hash(encoder: VideoViT) -> str:
    h = []
    for k, v in sorted(encoder.state_dict().items()):
        h.append(k + mio.sha256_bytes(v.detach().cpu().contiguous().numpy().tobytes()))
    return mio.sha256_bytes("".join(h).encode())


def feature_tag(name: str, encoder: VideoViT, videos=None) -> str:
    """<name>-<hash of architecture, weights and (when given) the clips' content fingerprint>."""
    key = {"arch": encoder.arch, "weights": weights_hash(encoder)}
    if videos is not None:
        key["videos"] = videos.fingerprint()          # re-rendered clips get a fresh folder, never stale features
    return f"{name}-{mio.config_hash(key)}"


@torch.no_grad()
def clip_features(encoder: VideoViT, clip: np.ndarray) -> np.ndarray:
    """One clip's views (V, F, H, W, 3) uint8 -> V tokens (V, Tv, D) float32."""
    pixels = preprocess(np.asarray(clip), encoder.image_size, encoder.num_frames)  # (V, F, 3, H, W)
    return encoder.encode(pixels).tokens.numpy().astype(np.float32)


def build_features(encoder: VideoViT, videos, out_root, tag: str, limit: int | None = None,
                   progress: bool = True) -> dict:
    """Write <out_root>/<tag>/features/<ID>.npy for every clip not yet there; returns counts and timing.

    limit: stop after this many new clips (used to test interruption). Peak memory is one clip's batch.
    """
    folder = Path(out_root) / tag
    info = {"tag": tag, "arch": encoder.arch, "weights_sha256": weights_hash(encoder),
            "shape": [videos.shape[0], encoder.grid[0], encoder.hidden_size]}
    meta = folder / "config.json"
    if meta.is_file():
        old = mio.load_json(meta)
        if old.get("weights_sha256") != info["weights_sha256"]:
            raise ValueError(f"{folder} holds features of another encoder; use its own tag or delete the folder")
    else:
        mio.save_json(meta, info)
    encoder.eval()
    done = written = 0
    t0 = time.perf_counter()
    for i in tqdm(range(len(videos)), desc=f"features {tag}", disable=not progress, leave=False):
        path = folder / "features" / f"{videos.ids[i]}.npy"
        if path.is_file():
            done += 1
            continue
        if limit is not None and written >= limit:
            break
        mio.save_npy(path, clip_features(encoder, videos.get(i)))
        written += 1
    return {"written": written, "skipped": done, "seconds": time.perf_counter() - t0, "folder": str(folder)}


def load_features(out_root, tag: str, ids: list[str]) -> np.ndarray:
    """Cached features of the given clips: (N, V, Tv, D) float32 (a clear error names a missing clip)."""
    folder = Path(out_root) / tag / "features"
    return np.stack([mio.load_npy(folder / f"{i}.npy") for i in ids])
