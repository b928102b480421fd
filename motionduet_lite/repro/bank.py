"""The feature bank every denoiser run trains on: VAE latents and text features of the training split, built
once per (VAE, text encoder, dataset), and the cached video features of the three encoders."""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save
from tqdm.auto import tqdm

from .. import config as C
from .. import io as mio
from .. import paths
from ..dataset import HumanML3D
from ..encoders.text import load_text_encoder
from .common import barrier, data_root, rank, root_hash


def view_of(item_id: str, n_views: int) -> int:
    """The camera a test item's video comes from: fixed per item (a hash), so every camera is tested."""
    return int(hashlib.sha256(item_id.encode()).hexdigest()[:8], 16) % n_views


class Bank:
    """Training latents and text features, built once from the frozen VAE and text encoder.

    latent (N, n, d): VAE mu of every training item (whole clips and sub-segments, no crop);
    item_ids / lengths (N,); captions: item k's caption texts are texts[cap_index[cap_off[k]:cap_off[k+1]]];
    text (U, Dt): pooled features of every unique caption of the train and test splits (`text_for`).
    """

    FILES = ("bank.safetensors", "bank.json")

    def __init__(self, tensors: dict, meta: dict, folder: Path):
        self.latent, self.cap_off, self.cap_index, self.text = (tensors[k] for k in ("latent", "cap_off",
                                                                                      "cap_index", "text"))
        self.item_ids, self.lengths, self.texts = meta["item_ids"], meta["lengths"], meta["texts"]
        self.mean, self.std = np.asarray(meta["mean"], np.float32), np.asarray(meta["std"], np.float32)
        self.meta, self.folder = meta, folder
        self._row = {t: i for i, t in enumerate(self.texts)}

    def text_for(self, captions: list[str]) -> torch.Tensor:
        missing = [c for c in captions if c not in self._row]
        if missing:
            raise KeyError(f"bank {self.folder}: no text feature for caption(s) {missing[:3]} (rebuild the bank)")
        return self.text[[self._row[c] for c in captions]]

    @classmethod
    def load(cls, folder: Path) -> "Bank":
        return cls(load_file(str(folder / "bank.safetensors")), mio.load_json(folder / "bank.json"), folder)


@torch.no_grad()
def build_bank(cfg: C.Config, vae, vae_folder: Path, progress: bool = True) -> Bank:
    """Encode every training item with the VAE (mu) and every caption with the text encoder; cached by hash."""
    root = data_root(cfg)
    key = mio.config_hash({"vae": vae_folder.name, "text": cfg.text, "data": root_hash(root),
                           "frames": [cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length]})
    folder = paths.stage_dir(cfg.profile, "runs") / "bank" / key
    if rank() > 0 or all((folder / f).is_file() for f in Bank.FILES):   # torchrun: rank 0 builds, others load
        barrier()
        bank = Bank.load(folder)
        vae.latent_scale.fill_(bank.meta.get("latent_scale", 1.0))    # the scale the bank's latents carry
        return bank
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                   random_crop=False)
    test = HumanML3D(root, "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                     random_crop=False)
    u = cfg.data.unit_length
    lengths = [len(m) // u * u for _, m, _ in ds.items]
    latent = torch.zeros(len(ds.items), *vae.latent_shape)
    order = np.argsort(lengths)
    for s in tqdm(range(0, len(order), 64), desc="bank: VAE latents", disable=not progress, leave=False):
        idx = order[s:s + 64]
        T = max(lengths[i] for i in idx)
        x = torch.zeros(len(idx), T, vae.n_feats)
        for k, i in enumerate(idx):
            m = ds.items[i][1][:lengths[i]]
            x[k, :len(m)] = torch.from_numpy((m - ds.mean) / ds.std)
        latent[torch.as_tensor(idx)] = vae.encode(x, torch.as_tensor([lengths[i] for i in idx]), sample=False)[0]
    raw_std = float(latent.std())
    scale = vae.set_latent_scale(latent) if vae.cfg.scale_latents else 1.0
    latent = vae.to_diffusion(latent)                                 # what the denoiser trains on
    texts = sorted({c.text for d in (ds, test) for _, _, caps in d.items for c in caps})
    row = {t: i for i, t in enumerate(texts)}
    cap_off, cap_index = [0], []
    for _, _, caps in ds.items:
        cap_index += [row[c.text] for c in caps]
        cap_off.append(len(cap_index))
    text = torch.as_tensor(load_text_encoder(cfg.text).encode(texts).pooled).float()
    tensors = {"latent": latent.contiguous(), "cap_off": torch.tensor(cap_off), "cap_index": torch.tensor(cap_index),
               "text": text.contiguous()}
    meta = {"item_ids": [cid for cid, _, _ in ds.items], "lengths": lengths, "texts": texts,
            "mean": ds.mean.tolist(), "std": ds.std.tolist(), "vae": str(vae_folder), "data": str(root),
            "latent_std": float(latent.std()), "latent_mean": float(latent.mean()),
            "latent_scale": scale, "latent_std_unscaled": raw_std}
    mio.atomic_write_bytes(folder / "bank.safetensors", save(tensors))
    mio.save_json(folder / "bank.json", meta, indent=None)            # last: marks the bank complete
    barrier()
    return Bank(tensors, meta, folder)


def video_features(cfg: C.Config, encoder: str) -> tuple[dict[str, int], torch.Tensor, str]:
    """The cached features of one video encoder: ({clip id: row}, (N_clips, V, Tv, D) float32, tag)."""
    root = paths.stage_dir(cfg.profile, "encoders")
    index = mio.load_json(root / "features.json") if (root / "features.json").is_file() else {}
    if encoder not in index:
        raise FileNotFoundError(f"no {encoder!r} video features in {root}/features.json (run `motionduet-lite "
                                f"encoders all --profile {cfg.profile}` first); found {sorted(index)}")
    rows, feats = _read_features(str(root / index[encoder] / "features"))
    return rows, feats, index[encoder]


@functools.lru_cache(maxsize=4)
def _read_features(folder: str) -> tuple[dict[str, int], torch.Tensor]:
    """Every clip's feature file of a cache folder, read once per process (a grid worker runs many tasks).
    The folder name carries the encoder's and the renders' hashes, so its content never changes."""
    files = sorted(Path(folder).glob("*.npy"))
    if not files:
        raise FileNotFoundError(f"{folder}: no feature files")
    feats = torch.from_numpy(np.stack([np.load(f, allow_pickle=False) for f in files]).astype(np.float32))
    return {f.stem: i for i, f in enumerate(files)}, feats


def video_rows(vid_rows: dict[str, int], item_ids) -> np.ndarray:
    """Row of each item's clip in a feature bank, -1 for none (sub-segment items "ID#k" have no video)."""
    return np.array([vid_rows.get(i, -1) if "#" not in i else -1 for i in item_ids])
