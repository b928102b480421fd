"""Read any folder in HumanML3D layout: the embedded generated data, or a user's own real HumanML3D.

    root/new_joint_vecs/ID.npy  (T, 263) float32     root/texts/ID.txt   caption#word/POS ...#start#end
    root/Mean.npy, Std.npy      (263,)               root/{train,val,test,train_val,all}.txt

Loading follows the T2M / MLD text-motion loader: clips of 40..196 frames (longer ones cut to 196), every
caption with a sub-segment (start/end in seconds, not both 0) becomes its own item cropped to that segment,
motions are normalised with Mean/Std, lengths are cut to a multiple of `unit_length` (4) with a random crop
start, one random caption per draw, and batches are zero-padded with their lengths.
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from .features import N_FEATURES

SPLITS = ("train", "val", "test", "train_val", "all")
FPS = 20


@dataclass
class Caption:
    text: str
    tokens: list[str]        # ["a/DET", "man/NOUN", ...]
    start: float = 0.0       # seconds; start == end == 0 means the whole clip
    end: float = 0.0


def parse_caption_line(line: str, where: str = "") -> Caption:
    """One line of a HumanML3D texts file: `caption#word/POS word/POS ...#start#end`."""
    parts = line.rstrip("\n").split("#")
    if len(parts) != 4:
        raise ValueError(f"{where}: expected 'caption#tokens#start#end' (4 fields separated by '#'), got {line!r}")
    text, toks, start, end = parts
    if not text.strip():
        raise ValueError(f"{where}: empty caption in line {line!r}")
    tokens = toks.split()
    for t in tokens:
        if "/" not in t:
            raise ValueError(f"{where}: token {t!r} is not in word/POS form")
    try:
        s, e = float(start), float(end)
    except ValueError:
        raise ValueError(f"{where}: start/end must be numbers (seconds), got {start!r}, {end!r}") from None
    s, e = (0.0, 0.0) if np.isnan(s) or np.isnan(e) else (s, e)
    return Caption(text.strip(), tokens, s, e)


def read_captions(path: Path) -> list[Caption]:
    if not path.is_file():
        raise FileNotFoundError(f"missing captions file {path} (HumanML3D layout: texts/ID.txt)")
    lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    if not lines:
        raise ValueError(f"{path}: no captions")
    return [parse_caption_line(ln, f"{path}:{i + 1}") for i, ln in enumerate(lines)]


def check_layout(root: str | Path) -> Path:
    """Raise a clear error unless `root` looks like a HumanML3D folder; return it as a Path."""
    root = Path(root).expanduser()
    if not root.is_dir():
        raise FileNotFoundError(f"dataset folder {root} does not exist (expected a HumanML3D-layout folder)")
    missing = [n for n in ("new_joint_vecs", "texts", "Mean.npy", "Std.npy", "all.txt") if not (root / n).exists()]
    if missing:
        raise FileNotFoundError(f"{root} is not in HumanML3D layout: missing {', '.join(missing)} "
                                "(expected new_joint_vecs/, texts/, Mean.npy, Std.npy and split files)")
    return root


def read_split(root: str | Path, split: str | Path) -> list[str]:
    """IDs of a split name ('train', ...) or of an ID-list file (e.g. the cleaning job's filtered split)."""
    root = Path(root)
    path = Path(split) if str(split) not in SPLITS else root / f"{split}.txt"
    if not path.is_file():
        raise FileNotFoundError(f"split file {path} not found; expected one of {SPLITS} in {root} or a path")
    ids = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    if not ids:
        raise ValueError(f"split file {path} is empty")
    return ids


def load_mean_std(root: str | Path) -> tuple[np.ndarray, np.ndarray]:
    root = Path(root)
    mean, std = np.load(root / "Mean.npy"), np.load(root / "Std.npy")
    if mean.shape != (N_FEATURES,) or std.shape != (N_FEATURES,):
        raise ValueError(f"{root}: Mean/Std must have shape ({N_FEATURES},), got {mean.shape} and {std.shape}")
    return mean.astype(np.float32), std.astype(np.float32)


class HumanML3D(Dataset):
    """Text-motion pairs from a HumanML3D-layout folder.

    Each item: dict(motion (T, 263) normalised float32, length int, caption str, tokens list[str], id str).
    `split` is a split name or a path to an ID list. `ids` restricts further (e.g. a cleaning filter).
    """

    def __init__(self, root: str | Path, split: str | Path = "train", min_frames: int = 40, max_frames: int = 196,
                 unit_length: int = 4, normalize: bool = True, random_crop: bool = True,
                 ids: list[str] | None = None, seed: int | None = None):
        self.root = check_layout(root)
        self.mean, self.std = load_mean_std(self.root)
        self.min_frames, self.max_frames, self.unit_length = min_frames, max_frames, unit_length
        self.normalize, self.random_crop = normalize, random_crop
        self.rng = random.Random(seed)
        wanted = read_split(self.root, split)
        if ids is not None:
            keep = set(ids)
            wanted = [i for i in wanted if i in keep]
        self.items: list[tuple[str, np.ndarray, list[Caption]]] = []
        for cid in wanted:
            path = self.root / "new_joint_vecs" / f"{cid}.npy"
            if not path.is_file():
                raise FileNotFoundError(f"{path} listed in split {split!r} but missing")
            motion = np.load(path)
            if motion.ndim != 2 or motion.shape[1] != N_FEATURES:
                raise ValueError(f"{path}: expected shape (T, {N_FEATURES}), got {motion.shape}")
            if not np.isfinite(motion).all():
                raise ValueError(f"{path}: contains NaN or infinite values")
            whole, segments = [], []
            for cap in read_captions(self.root / "texts" / f"{cid}.txt"):
                (whole if cap.start == 0.0 and cap.end == 0.0 else segments).append(cap)
            if whole and min_frames <= len(motion):
                self.items.append((cid, motion[:max_frames], whole))
            for k, cap in enumerate(segments):       # T2M: a sub-segment caption is its own cropped item
                crop = motion[int(cap.start * FPS):int(cap.end * FPS)]
                if min_frames <= len(crop):
                    self.items.append((f"{cid}#{k}", crop[:max_frames], [cap]))
        if not self.items:
            raise ValueError(f"{self.root}: split {split!r} has no clips of {min_frames}..{max_frames} frames")

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict:
        cid, motion, caps = self.items[i]
        cap = caps[self.rng.randrange(len(caps))]
        length = len(motion)
        if self.unit_length > 1:
            # T2M: sometimes drop one more unit, so lengths vary a little between epochs
            coin = self.rng.choice(["single", "single", "double"]) if self.random_crop else "single"
            length = (length // self.unit_length - (1 if coin == "double" and length // self.unit_length > 1 else 0)) * self.unit_length
        start = self.rng.randint(0, len(motion) - length) if self.random_crop else 0
        m = motion[start:start + length]
        if self.normalize:
            m = (m - self.mean) / self.std
        return dict(motion=m.astype(np.float32), length=length, caption=cap.text, tokens=cap.tokens, id=cid)


def collate(batch: list[dict]) -> dict:
    """Pad motions to the longest in the batch. Returns motion (B, T, 263), length (B,), mask (B, T) bool, lists."""
    if not batch:
        raise ValueError("collate: empty batch")
    T = max(b["length"] for b in batch)
    motion = torch.zeros(len(batch), T, N_FEATURES)
    for k, b in enumerate(batch):
        motion[k, :b["length"]] = torch.from_numpy(b["motion"])
    length = torch.tensor([b["length"] for b in batch])
    return dict(motion=motion, length=length, mask=torch.arange(T)[None] < length[:, None],
                caption=[b["caption"] for b in batch], tokens=[b["tokens"] for b in batch],
                id=[b["id"] for b in batch])


def dataloader(ds: HumanML3D, batch_size: int, shuffle: bool = True, seed: int = 0, drop_last: bool = False):
    g = torch.Generator().manual_seed(seed)
    return torch.utils.data.DataLoader(ds, batch_size=batch_size, shuffle=shuffle, collate_fn=collate,
                                       generator=g, drop_last=drop_last)
