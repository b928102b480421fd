"""Motion files: the formats `generate` writes and `show` reads back, their names and companions.

    FORMATS                  .npy (joints), .bvh, .gif, .mp4 (with a .npz of the motion beside), .npz (a batch)
    output_paths(out, n)     the files written for n motions
    read_motion(path, i)     (joints (T, 22, 3), caption) from any of them, or from a dataset .npy of features
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from . import bvh, features
from . import io as mio

FORMATS = (".npy", ".bvh", ".gif", ".mp4", ".npz")


def output_paths(out: str | os.PathLike, n_texts: int) -> list[Path]:
    """The files written for `n_texts` motions: [out] for one text or a .npz, else out-0.ext, out-1.ext, ..."""
    out = Path(out)
    if out.suffix.lower() == ".npz" or n_texts == 1:
        return [out]
    return [out.with_name(f"{out.stem}-{k}{out.suffix}") for k in range(n_texts)]


def companions(path: Path) -> list[Path]:
    """Files written beside `path`: the JSON sidecar, and for animations the motion (.npz)."""
    extra = [Path(f"{path}.npz")] if path.suffix.lower() in (".gif", ".mp4") else []
    return extra + [Path(f"{path}.json")]


def check_writable(path: Path, flag: str = "--out") -> None:
    """An error now (before any sampling) if `path` cannot be written: its folder is a file, is read-only,
    or `path` is a folder. A folder that does not exist yet is fine when its nearest existing parent is writable."""
    if path.is_dir():
        raise ValueError(f"{flag} {path}: is a folder; expected a file name")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: cannot write there ({parent} is a file, not a folder)")
    try:
        with tempfile.TemporaryFile(dir=parent, prefix=".write-check-"):
            pass
    except OSError as e:
        raise ValueError(f"{flag} {path}: cannot write in {parent} ({e.strerror or e})") from None


def read_motion(path: str | os.PathLike, index: int = 0) -> tuple[np.ndarray, str]:
    """(joints (T, 22, 3), caption) of clip `index` from any file `generate` writes (or a dataset .npy)."""
    path = Path(path)
    kind = path.suffix.lower()
    side = Path(f"{path}.json")
    meta = mio.load_json(side) if side.is_file() else {}
    if kind in (".gif", ".mp4"):
        if not meta.get("motion"):
            raise ValueError(f"{path}: an animation holds pixels, not a motion, and it has no sidecar {side.name} "
                             "naming its motion file (generate writes both)")
        return read_motion(path.parent / meta["motion"], 0)
    caption = ""
    if kind == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                joints, lengths = z["joints"], z["lengths"]
                texts = [str(t) for t in z["texts"]] if "texts" in z else []
        except (OSError, ValueError, KeyError, EOFError) as e:
            raise ValueError(f"{path}: not a motion .npz written by generate ({' '.join(str(e).split())})") from None
        if not 0 <= index < len(joints):
            raise ValueError(f"--index {index}: {path} holds {len(joints)} clip(s) (0..{len(joints) - 1})")
        joints, caption = joints[index, :int(lengths[index])], (texts[index] if texts else "")
    elif kind == ".npy":
        a = mio.load_npy(path)
        if a.ndim == 2 and a.shape[1] == features.N_FEATURES:
            joints = features.features_to_joints(a.astype(np.float32))
        elif a.ndim == 3 and a.shape[1:] == (22, 3):
            joints = a
        else:
            raise ValueError(f"{path}: expected (T, 263) features or (T, 22, 3) joints, got shape {a.shape}")
    elif kind == ".bvh":
        joints = bvh.read_bvh(path)
    else:
        raise ValueError(f"{path}: cannot read motion from {kind or 'a file without extension'}; expected "
                         f"{', '.join(FORMATS)}")
    if not caption and meta.get("texts"):
        caption = meta["texts"][0]
    return np.asarray(joints, np.float64), caption
