"""The T2M text-motion evaluator: a text BiGRU and a motion BiGRU that embed into one 512-d space.

Architecture, parameter names and shapes follow the official T2M code (EricGuo5513/text-to-motion,
networks/modules.py), so the official evaluator checkpoint (`t2m/text_mot_match/model/finest.tar`, a dict with
'text_encoder', 'movement_encoder', 'motion_encoder' state dicts) loads with `load_official`:

    text:    word vector (D) + Linear(POS one-hot 15 -> D) -> Linear(D -> 512) -> BiGRU(512) -> last hidden of
             both directions (1024) -> Linear, LayerNorm, LeakyReLU, Linear -> 512
    motion:  263 features minus the 4 foot contacts (259) -> two Conv1d(k=4, s=2, p=1) with Dropout 0.2 and
             LeakyReLU 0.2 (time / 4) -> Linear (512) -> Linear(512 -> 1024) -> BiGRU(1024) -> same head -> 512

Trained contrastively (`contrastive_loss`, margin 10) on the training split by eval/training.py, then frozen
and shared by every experiment. Sizes come from `EvalConfig`; full size = 4.1M + 1.8M + 15.7M parameters with
300-d words (T2M paper numbers). Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import os
from pathlib import Path

import torch
import torch.nn.functional as F
from safetensors.torch import save as st_save
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence

from .. import weights as W
from ..config import EvalConfig
from ..io import atomic_write_bytes, save_json


def _init_weight(m: nn.Module) -> None:
    # T2M init_weight: xavier-normal weights, zero biases for Conv1d / Linear
    if isinstance(m, (nn.Conv1d, nn.Linear)):
        nn.init.xavier_normal_(m.weight)
        if m.bias is not None:
            nn.init.zeros_(m.bias)


def _head(hidden: int, out: int) -> nn.Sequential:
    # indices 0..3 give T2M's names output_net.0 / .1 / .3
    return nn.Sequential(nn.Linear(hidden * 2, hidden), nn.LayerNorm(hidden), nn.LeakyReLU(0.2, inplace=True),
                         nn.Linear(hidden, out))


def _bigru_last(gru: nn.GRU, h0: nn.Parameter, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """Final hidden states of both directions, each read at the sequence's true length. (B, 2H)"""
    packed = pack_padded_sequence(x, lengths.detach().cpu().long(), batch_first=True, enforce_sorted=False)
    _, h_n = gru(packed, h0.repeat(1, x.shape[0], 1).contiguous())  # (2, B, H), back in input order
    return torch.cat([h_n[0], h_n[1]], dim=-1)


class TextEncoderBiGRUCo(nn.Module):
    """Caption -> embedding. word_embs (B, L, D), pos_onehot (B, L, 15), cap_lens (B,) -> (B, E)."""

    def __init__(self, word_size: int, pos_size: int, hidden_size: int, output_size: int):
        super().__init__()
        self.pos_emb = nn.Linear(pos_size, word_size)
        self.input_emb = nn.Linear(word_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = _head(hidden_size, output_size)
        self.hidden = nn.Parameter(torch.randn(2, 1, hidden_size))  # learned initial state, both directions
        for m in (self.input_emb, self.pos_emb, self.output_net):
            m.apply(_init_weight)

    def forward(self, word_embs: torch.Tensor, pos_onehot: torch.Tensor, cap_lens: torch.Tensor) -> torch.Tensor:
        x = self.input_emb(word_embs + self.pos_emb(pos_onehot))  # (B, L, H): POS added in word space
        return self.output_net(_bigru_last(self.gru, self.hidden, x, cap_lens))  # (B, E)


class MovementConvEncoder(nn.Module):
    """Frames -> "movement" units, 4 frames each. (B, T, 259) -> (B, T // 4, latent)."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int):
        super().__init__()
        self.main = nn.Sequential(  # T2M order: conv, dropout, leaky relu (indices 0 and 3 hold weights)
            nn.Conv1d(input_size, hidden_size, 4, 2, 1), nn.Dropout(0.2), nn.LeakyReLU(0.2),
            nn.Conv1d(hidden_size, output_size, 4, 2, 1), nn.Dropout(0.2), nn.LeakyReLU(0.2),
        )
        self.out_net = nn.Linear(output_size, output_size)
        self.main.apply(_init_weight)
        self.out_net.apply(_init_weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out_net(self.main(x.transpose(1, 2)).transpose(1, 2))  # (B, T // 4, latent)


class MotionEncoderBiGRUCo(nn.Module):
    """Movement units -> embedding. (B, T', latent), lengths in units (B,) -> (B, E)."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int):
        super().__init__()
        self.input_emb = nn.Linear(input_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = _head(hidden_size, output_size)
        self.hidden = nn.Parameter(torch.randn(2, 1, hidden_size))
        self.input_emb.apply(_init_weight)
        self.output_net.apply(_init_weight)

    def forward(self, movements: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        return self.output_net(_bigru_last(self.gru, self.hidden, self.input_emb(movements), lengths))


class T2MEvaluator(nn.Module):
    """The three T2M parts with input checks. Built from an `EvalConfig` (or any object with its fields)."""

    PARTS = ("text_encoder", "movement_encoder", "motion_encoder")  # official checkpoint keys

    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.text_encoder = TextEncoderBiGRUCo(cfg.word_dim, cfg.pos_dim, cfg.text_hidden, cfg.embed_dim)
        self.movement_encoder = MovementConvEncoder(cfg.dim_pose - 4, cfg.movement_hidden, cfg.movement_latent)
        self.motion_encoder = MotionEncoderBiGRUCo(cfg.movement_latent, cfg.motion_hidden, cfg.embed_dim)

    # ---- input checks: bad input fails here with a message, not deep inside a GRU ----
    def _check_motion(self, motions: torch.Tensor, m_lens: torch.Tensor) -> torch.Tensor:
        u = self.cfg.unit_length
        if motions.ndim != 3 or motions.shape[-1] != self.cfg.dim_pose:
            raise ValueError(f"motions: expected (B, T, {self.cfg.dim_pose}) normalised features, "
                             f"got shape {tuple(motions.shape)}")
        if motions.shape[0] == 0:
            raise ValueError("motions: expected at least one motion, got an empty batch")
        m_lens = torch.as_tensor(m_lens).long().reshape(-1)
        if m_lens.shape[0] != motions.shape[0]:
            raise ValueError(f"m_lens: expected {motions.shape[0]} lengths, got {m_lens.shape[0]}")
        if int(m_lens.min()) < u or int(m_lens.max()) > motions.shape[1]:
            raise ValueError(f"m_lens: expected lengths in [{u}, {motions.shape[1]}] frames, "
                             f"got {int(m_lens.min())}..{int(m_lens.max())}")
        if not torch.isfinite(motions).all():
            raise ValueError("motions: contain NaN or inf")
        return m_lens

    def _check_text(self, word_embs, pos_onehot, cap_lens) -> torch.Tensor:
        B = word_embs.shape[0] if word_embs.ndim == 3 else -1
        if word_embs.ndim != 3 or word_embs.shape[-1] != self.cfg.word_dim:
            raise ValueError(f"word_embs: expected (B, L, {self.cfg.word_dim}), got {tuple(word_embs.shape)}")
        if B == 0:
            raise ValueError("word_embs: expected at least one caption, got an empty batch")
        if tuple(pos_onehot.shape) != (B, word_embs.shape[1], self.cfg.pos_dim):
            raise ValueError(f"pos_onehot: expected {(B, word_embs.shape[1], self.cfg.pos_dim)}, "
                             f"got {tuple(pos_onehot.shape)}")
        cap_lens = torch.as_tensor(cap_lens).long().reshape(-1)
        if cap_lens.shape[0] != B or int(cap_lens.min()) < 1 or int(cap_lens.max()) > word_embs.shape[1]:
            raise ValueError(f"cap_lens: expected {B} lengths in [1, {word_embs.shape[1]}], got {cap_lens.tolist()}")
        if not (torch.isfinite(word_embs).all() and torch.isfinite(pos_onehot).all()):
            raise ValueError("word_embs / pos_onehot: contain NaN or inf")
        return cap_lens

    # ---- embeddings (outputs keep the input order, unlike T2M's wrapper which sorts by motion length) ----
    def embed_motion(self, motions: torch.Tensor, m_lens: torch.Tensor) -> torch.Tensor:
        """motions (B, T, 263) normalised, m_lens (B,) frames -> (B, E)."""
        m_lens = self._check_motion(motions, m_lens)
        movements = self.movement_encoder(motions[..., :-4].float())  # (B, T // 4, latent): contacts dropped
        return self.motion_encoder(movements, m_lens // self.cfg.unit_length)

    def embed_text(self, word_embs, pos_onehot, cap_lens) -> torch.Tensor:
        """word_embs (B, L, D), pos_onehot (B, L, 15), cap_lens (B,) -> (B, E)."""
        cap_lens = self._check_text(word_embs, pos_onehot, cap_lens)
        return self.text_encoder(word_embs.float(), pos_onehot.float(), cap_lens)

    def forward(self, word_embs, pos_onehot, cap_lens, motions, m_lens):
        return self.embed_text(word_embs, pos_onehot, cap_lens), self.embed_motion(motions, m_lens)

    # ---- parameters, official layout, saving ----
    def parameter_counts(self) -> dict[str, int]:
        return {p: sum(t.numel() for t in getattr(self, p).parameters()) for p in self.PARTS}

    def official_state_dict(self) -> dict[str, dict[str, torch.Tensor]]:
        """{'text_encoder': ..., 'movement_encoder': ..., 'motion_encoder': ...}, the T2M checkpoint layout."""
        return {p: getattr(self, p).state_dict() for p in self.PARTS}

    def load_official(self, checkpoint: dict | str | os.PathLike) -> "T2MEvaluator":
        """Load a T2M evaluator checkpoint (path to finest.tar, or the dict). Extra keys (epoch, optimizers)
        are ignored; names and shapes must match exactly (strict)."""
        if not isinstance(checkpoint, dict):
            path = Path(checkpoint)
            if not path.is_file():
                raise FileNotFoundError(f"expected a T2M evaluator checkpoint at {path}, found nothing")
            checkpoint = torch.load(path, map_location="cpu", weights_only=True)
        missing = [p for p in self.PARTS if p not in checkpoint]
        if missing:
            raise ValueError(f"checkpoint: expected keys {list(self.PARTS)}, missing {missing}")
        for p in self.PARTS:
            try:
                getattr(self, p).load_state_dict(checkpoint[p], strict=True)
            except RuntimeError as e:
                raise ValueError(f"checkpoint['{p}'] does not fit this evaluator's sizes ({self.cfg}): {e}") from e
        return self


def contrastive_loss(text_emb: torch.Tensor, motion_emb: torch.Tensor, margin: float = 10.0,
                     shift: int | None = None, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    """T2M contrastive loss (Hadsell et al. 2006): matched pairs pulled together, shifted pairs pushed apart.

    text_emb, motion_emb: (B, E), row i matched.  loss_pos = mean_i d(t_i, m_i)^2;
    loss_neg = mean_i max(0, margin - d(t_i, m_{(i + shift) mod B}))^2.  Distances are F.pairwise_distance
    (which adds eps = 1e-6 to the difference), as in T2M's ContrastiveLoss.
    T2M draws shift from {0, ..., B-2}; shift = 0 makes the "negatives" the positives (a T2M quirk), so we
    draw it from {1, ..., B-1}: every negative is a mismatched pair.
    """
    B = text_emb.shape[0]
    if B < 2 or motion_emb.shape != text_emb.shape:
        raise ValueError(f"contrastive_loss: expected two (B >= 2, E) tensors of one shape, "
                         f"got {tuple(text_emb.shape)} and {tuple(motion_emb.shape)}")
    if shift is None:
        shift = int(torch.randint(1, B, (1,), generator=generator))
    if not 1 <= shift < B:
        raise ValueError(f"contrastive_loss: shift must be in [1, {B - 1}], got {shift}")
    d_pos = F.pairwise_distance(text_emb, motion_emb)                            # (B,)
    d_neg = F.pairwise_distance(text_emb, torch.roll(motion_emb, -shift, dims=0))  # row i vs motion i + shift
    loss_pos = d_pos.pow(2).mean()
    loss_neg = torch.clamp(margin - d_neg, min=0.0).pow(2).mean()
    return {"loss": loss_pos + loss_neg, "loss_pos": loss_pos, "loss_neg": loss_neg}


def freeze(model: nn.Module) -> nn.Module:
    """Eval mode (dropout off) and no gradients: the evaluator is shared, fixed, by every experiment."""
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def save(model: T2MEvaluator, folder: str | os.PathLike, extra: dict | None = None) -> Path:
    """Write evaluator.safetensors + evaluator.json (its EvalConfig and `extra`) into `folder`, atomically."""

    folder = Path(folder)
    tensors = {f"{p}.{k}": v.detach().contiguous() for p, sd in model.official_state_dict().items()
               for k, v in sd.items()}
    atomic_write_bytes(folder / "evaluator.safetensors", st_save(tensors))
    save_json(folder / "evaluator.json", {"format_version": W.FORMAT_VERSION, "config": model.cfg, **(extra or {})})
    return folder


def load(folder: str | os.PathLike) -> T2MEvaluator:
    """Load an evaluator written by `save`, with its own config, frozen. A bad file (truncated weights, a config
    value of the wrong type, a tensor of another size) stops with one line naming the file and the field."""

    folder = Path(folder)
    weights = folder / "evaluator.safetensors"
    if not weights.is_file():
        raise FileNotFoundError(f"expected evaluator weights at {weights}, found nothing (train the evaluator first)")
    meta_path = folder / "evaluator.json"
    meta = W.read_json(meta_path)
    W.check_format(meta_path, meta, folder)
    cfg = W.config_section(meta_path, W.field(meta_path, meta, "config", dict), EvalConfig)
    model = T2MEvaluator(cfg)
    flat = W.read_safetensors(weights)
    W.check_state(weights, flat, {f"{p}.{k}": v for p, sd in model.official_state_dict().items() for k, v in sd.items()},
                  "evaluator.json")
    nested: dict[str, dict] = {p: {} for p in T2MEvaluator.PARTS}
    for k, v in flat.items():
        part, _, name = k.partition(".")
        nested.setdefault(part, {})[name] = v
    return freeze(model.load_official(nested))

