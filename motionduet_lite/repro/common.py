"""What every experiment stage shares: the dataset folder of a Config, its identity hash, torchrun helpers."""
from __future__ import annotations

import hashlib
from pathlib import Path

import torch

from .. import config as C
from .. import synth
from ..train import rank_and_world


def data_root(cfg: C.Config) -> Path:
    """The dataset folder: data.root when given (a real HumanML3D), else the embedded one (built if missing)."""
    return synth.ensure_dataset(cfg)


def root_hash(root: Path) -> str:
    """Identity of a dataset folder: its split lists and Mean/Std (the generator writes them last)."""
    h = hashlib.sha256()
    for name in ("train.txt", "test.txt", "Mean.npy", "Std.npy"):
        p = Path(root) / name
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def rank() -> int:
    return rank_and_world()[0]


def barrier() -> None:
    """Wait for every torchrun process (a no-op in a single process)."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        torch.distributed.barrier()


def threads(n: int = 1) -> None:
    torch.set_num_threads(n)


def base_id(item_id: str) -> str:
    """The clip an item comes from (sub-segment items are "ID#k")."""
    return item_id.split("#")[0]
