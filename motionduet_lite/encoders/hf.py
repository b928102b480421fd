"""Load Hugging Face VideoMAE weights (VideoMAEModel, VideoMAEForPreTraining) into our VideoViT / MAE.

    enc = encoder_from_hf(config, state_dict)      config: a VideoMAEConfig or its config.json as a dict
    mae = mae_from_hf(config, state_dict)          needs a VideoMAEForPreTraining state dict (with the decoder)
    model = load_pretrained(folder)                config.json + model.safetensors | pytorch_model.bin on disk

Both spellings of the attention biases are read: transformers 4.x stores them as `attention.attention.q_bias` /
`v_bias` (and calls the config flag `qkv_bias`); 5.x renames them on load to `query.bias` / `value.bias`
(flag `qv_bias`). A `videomae.` prefix (ForPreTraining / ForVideoClassification) is stripped; classifier heads
are reported as unused. Public checkpoints expect ImageNet-normalised 224 px input, like encoders.video.preprocess.
transformers itself is not needed here (only in the equivalence test). notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import torch
from safetensors.torch import load_file

from .pretrain import MaskedAutoencoder
from .video import VideoViT

# HF sub-module names inside one transformer layer -> ours.
_LAYER = {
    "attention.attention.query.weight": "attn.q.weight", "attention.attention.query.bias": "attn.q.bias",
    "attention.attention.q_bias": "attn.q.bias",                             # transformers 4.x
    "attention.attention.key.weight": "attn.k.weight",
    "attention.attention.value.weight": "attn.v.weight", "attention.attention.value.bias": "attn.v.bias",
    "attention.attention.v_bias": "attn.v.bias",                             # transformers 4.x
    "attention.output.dense.weight": "attn.proj.weight", "attention.output.dense.bias": "attn.proj.bias",
    "intermediate.dense.weight": "fc1.weight", "intermediate.dense.bias": "fc1.bias",
    "output.dense.weight": "fc2.weight", "output.dense.bias": "fc2.bias",
    "layernorm_before.weight": "norm1.weight", "layernorm_before.bias": "norm1.bias",
    "layernorm_after.weight": "norm2.weight", "layernorm_after.bias": "norm2.bias",
}
_TOP = {
    "embeddings.patch_embeddings.projection.weight": "encoder.patch_embed.weight",
    "embeddings.patch_embeddings.projection.bias": "encoder.patch_embed.bias",
    "layernorm.weight": "encoder.norm.weight", "layernorm.bias": "encoder.norm.bias",
    "encoder_to_decoder.weight": "encoder_to_decoder.weight", "mask_token": "mask_token",
    "decoder.norm.weight": "decoder_norm.weight", "decoder.norm.bias": "decoder_norm.bias",
    "decoder.head.weight": "head.weight", "decoder.head.bias": "head.bias",
}
_LAYER_RE = re.compile(r"^(encoder\.layer|decoder\.decoder_layers)\.(\d+)\.(.+)$")


def convert_state_dict(state_dict: dict) -> tuple[dict, list[str]]:
    """HF names -> our MaskedAutoencoder names ('encoder.*' = the VideoViT). Returns (converted, unused keys)."""
    out, unused = {}, []
    for key, value in state_dict.items():
        k = key[len("videomae."):] if key.startswith("videomae.") else key
        m = _LAYER_RE.match(k)
        if m and m.group(3) in _LAYER:
            where = "encoder.blocks" if m.group(1) == "encoder.layer" else "decoder_blocks"
            out[f"{where}.{m.group(2)}.{_LAYER[m.group(3)]}"] = value
        elif k in _TOP:
            out[_TOP[k]] = value
        else:
            unused.append(key)        # e.g. fc_norm / classifier of VideoMAEForVideoClassification
    return out, unused


def _cfg(config) -> dict:
    d = config.to_dict() if hasattr(config, "to_dict") else dict(config)
    if d.get("hidden_act", "gelu") != "gelu":
        raise ValueError(f"only hidden_act='gelu' is supported, the checkpoint uses {d['hidden_act']!r}")
    d["qv"] = d.get("qv_bias", d.get("qkv_bias", True))                       # 5.x name, then 4.x name
    return d


def _load(module: torch.nn.Module, weights: dict, what: str) -> None:
    missing, unexpected = module.load_state_dict(weights, strict=False)
    if missing or unexpected:
        raise ValueError(f"{what}: checkpoint does not fit the architecture from its config; "
                         f"missing {missing[:6]}, unexpected {unexpected[:6]}")


def encoder_from_hf(config, state_dict: dict) -> VideoViT:
    """Our VideoViT with the weights of an HF VideoMAEModel (or the encoder part of ForPreTraining)."""
    d = _cfg(config)
    size = d["image_size"] if isinstance(d["image_size"], int) else d["image_size"][0]
    enc = VideoViT(image_size=size, patch_size=d["patch_size"], num_frames=d["num_frames"],
                   tubelet_size=d["tubelet_size"], hidden_size=d["hidden_size"],
                   num_layers=d["num_hidden_layers"], num_heads=d["num_attention_heads"],
                   mlp_dim=d["intermediate_size"], qv_bias=d["qv"], layer_norm_eps=d.get("layer_norm_eps", 1e-12),
                   final_norm=not d.get("use_mean_pooling", True), in_channels=d.get("num_channels", 3))
    conv, _ = convert_state_dict(state_dict)
    _load(enc, {k[len("encoder."):]: v for k, v in conv.items() if k.startswith("encoder.")}, "VideoMAE encoder")
    return enc


def mae_from_hf(config, state_dict: dict) -> MaskedAutoencoder:
    """Our MaskedAutoencoder with the weights of an HF VideoMAEForPreTraining."""
    d = _cfg(config)
    mae = MaskedAutoencoder(encoder_from_hf(config, state_dict), d["decoder_hidden_size"],
                            d["decoder_num_hidden_layers"], d["decoder_num_attention_heads"],
                            d["decoder_intermediate_size"], d.get("norm_pix_loss", True),
                            d.get("layer_norm_eps", 1e-12))
    conv, _ = convert_state_dict(state_dict)
    if "head.weight" not in conv:
        raise ValueError("no decoder in this state dict: it is a VideoMAEModel; use encoder_from_hf")
    _load(mae, conv, "VideoMAE pretraining model")
    return mae


def load_pretrained(folder, with_decoder: bool = False):
    """Read an HF checkpoint folder (config.json + model.safetensors or pytorch_model.bin) from disk."""
    folder = Path(folder)
    cfg_path = folder / "config.json"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"expected a Hugging Face VideoMAE folder with {cfg_path}")
    config = json.loads(cfg_path.read_text())
    if (folder / "model.safetensors").is_file():
        sd = load_file(str(folder / "model.safetensors"))
    elif (folder / "pytorch_model.bin").is_file():
        sd = torch.load(folder / "pytorch_model.bin", map_location="cpu", weights_only=True)
    else:
        raise FileNotFoundError(f"expected model.safetensors or pytorch_model.bin in {folder}")
    return mae_from_hf(config, sd) if with_decoder else encoder_from_hf(config, sd)
