"""Saving and loading trained encoders with their architecture, so a checkpoint always rebuilds itself.

    save_encoder(folder, encoder, meta)   folder/model.safetensors + folder/config.json {"format_version", "arch",
                                          "meta", "sha256"}
    load_encoder(folder) -> VideoViT      (eval mode)

Stage folders under stage_dir(profile, "encoders"): pretrained/ (MAE only: "zero-shot"), finetuned/, distilled/.
"""
from __future__ import annotations

from pathlib import Path

from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from .. import io as mio
from .. import weights as W
from .video import VideoViT

STAGES = ("pretrained", "finetuned", "distilled")   # paper rows: ViT-G frozen / ViT-G fine-tuned / ViT-B distilled


def save_encoder(folder, encoder: VideoViT, meta: dict | None = None) -> Path:
    folder = Path(folder)
    data = st_save({k: v.contiguous() for k, v in encoder.state_dict().items()})
    mio.atomic_write_bytes(folder / "model.safetensors", data)
    # config.json is written last: its presence marks the stage as finished.
    mio.save_json(folder / "config.json", {"format_version": W.FORMAT_VERSION, "arch": encoder.arch, "meta": meta or {},
                                           "sha256": mio.sha256_bytes(data)})
    return folder


def is_done(folder) -> bool:
    return (Path(folder) / "config.json").is_file() and (Path(folder) / "model.safetensors").is_file()


def load_encoder(folder) -> VideoViT:
    folder = Path(folder)
    info = mio.load_json(folder / "config.json")
    W.check_format(folder / "config.json", info, folder)
    path = folder / "model.safetensors"
    if not path.is_file():
        raise FileNotFoundError(f"expected encoder weights {path}")
    data = path.read_bytes()
    if mio.sha256_bytes(data) != info["sha256"]:
        raise ValueError(f"{path} does not match the hash in its config.json; retrain this stage")
    enc = VideoViT(**info["arch"])
    enc.load_state_dict(st_load(data))
    return enc.eval()


def encoder_info(folder) -> dict:
    return mio.load_json(Path(folder) / "config.json")
