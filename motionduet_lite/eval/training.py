"""Training the T2M evaluator on the training split, T2M's two stages, then freezing it.

1. `pretrain_movement`: the movement conv encoder learns as an autoencoder on random 40-frame windows
   (T2M train_decomp_v3: L1 reconstruction + 0.001 * L1 sparsity of the units + 0.001 * L1 of their time
   differences), with a transposed-conv decoder that is thrown away afterwards.
2. `train_contrastive`: text and motion encoders learn with the margin-10 contrastive loss
   (evaluator.contrastive_loss), Adam 1e-4, gradient norm clipped at 0.5, the movement encoder frozen
   (T2M train_tex_mot_match). With `movement_steps = 0` stage 1 is skipped and the movement encoder trains
   jointly in stage 2 instead (a cheaper variant; not T2M's recipe).

A batch is a dict with word_embs (B, L, D), pos_onehot (B, L, 15), cap_lens (B,), motions (B, T, 263)
normalised, m_lens (B,) frames; or the same five as a tuple. `WithWords(dataset.dataloader(...), vectorizer)`
turns the project's dataset batches into such dicts.  `train_evaluator` runs both stages and
returns the frozen model and the loss history.  Walkthrough: notebooks/08_training.ipynb.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

import torch
import torch.nn.functional as F
from torch import nn

from .evaluator import T2MEvaluator, contrastive_loss, freeze
from .words import encode_batch

BATCH_KEYS = ("word_embs", "pos_onehot", "cap_lens", "motions", "m_lens")


def unpack_batch(batch) -> dict:
    """Accept a dict with BATCH_KEYS (extra keys kept) or a 5-tuple in that order; return a dict."""
    if isinstance(batch, Mapping):
        missing = [k for k in BATCH_KEYS if k not in batch]
        if missing:
            raise ValueError(f"batch: expected keys {list(BATCH_KEYS)}, missing {missing}")
        return dict(batch)
    if isinstance(batch, (tuple, list)) and len(batch) == len(BATCH_KEYS):
        return dict(zip(BATCH_KEYS, batch))
    raise ValueError(f"batch: expected a dict with keys {list(BATCH_KEYS)} or a 5-tuple, got {type(batch).__name__}")


class WithWords:
    """Wrap a `dataset.dataloader` (batches with motion, length, tokens, ...) into evaluator batches.

    Adds word_embs (B, L, D), pos_onehot (B, L, 15), cap_lens (B,) from each batch's HumanML3D tokens
    (eval/words.py), and the names motions / m_lens; every original key stays (generators read captions, ids).
    Re-iterable: each pass re-iterates the wrapped loader (fresh crops / captions, as T2M's loaders).
    """

    def __init__(self, loader: Iterable, vectorizer, max_text_len: int = 20):
        self.loader, self.vectorizer, self.max_text_len = loader, vectorizer, max_text_len

    def __iter__(self) -> Iterator[dict]:

        for b in self.loader:
            if "tokens" not in b or "motion" not in b or "length" not in b:
                raise ValueError(f"WithWords: expected dataset batches with 'motion', 'length', 'tokens', got {sorted(b)}")
            word_embs, pos, lens = encode_batch(b["tokens"], self.vectorizer, self.max_text_len)
            yield {**b, "word_embs": word_embs, "pos_onehot": pos, "cap_lens": lens,
                   "motions": b["motion"], "m_lens": b["length"]}

    def __len__(self) -> int:
        return len(self.loader)


def _cycle(loader: Iterable) -> Iterator[dict]:
    while True:
        n = 0
        for batch in loader:
            n += 1
            yield unpack_batch(batch)
        if n == 0:
            raise ValueError("training loader yielded no batches (empty training split?)")


class MovementConvDecoder(nn.Module):
    """Movement units back to frames (T2M's decomp decoder; used only to pretrain the encoder)."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int):
        super().__init__()
        self.main = nn.Sequential(
            nn.ConvTranspose1d(input_size, hidden_size, 4, 2, 1), nn.LeakyReLU(0.2),
            nn.ConvTranspose1d(hidden_size, output_size, 4, 2, 1), nn.LeakyReLU(0.2),
        )
        self.out_net = nn.Linear(output_size, output_size)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out_net(self.main(x.transpose(1, 2)).transpose(1, 2))  # (B, T' * 4, 263)


def _random_windows(motions: torch.Tensor, m_lens: torch.Tensor, window: int, gen: torch.Generator) -> torch.Tensor:
    """One random `window`-frame crop per motion (T2M decomp trains on 40-frame windows). (B, window, D)"""
    starts = [int(torch.randint(0, int(n) - window + 1, (1,), generator=gen)) for n in m_lens]
    return torch.stack([m[s:s + window] for m, s in zip(motions, starts)])


def pretrain_movement(model: T2MEvaluator, loader: Iterable, cfg, window: int = 40) -> list[dict]:
    """Stage 1: movement encoder as an autoencoder, `cfg.movement_steps` steps of Adam."""
    gen = torch.Generator().manual_seed(cfg.seed)
    decoder = MovementConvDecoder(cfg.movement_latent, cfg.movement_hidden, cfg.dim_pose)
    enc = model.movement_encoder
    opt = torch.optim.Adam(list(enc.parameters()) + list(decoder.parameters()), lr=cfg.movement_lr)
    enc.train()
    history = []
    batches = _cycle(loader)
    for step in range(cfg.movement_steps):
        b = next(batches)
        m_lens = model._check_motion(b["motions"], b["m_lens"])
        w = min(window, int(m_lens.min())) // cfg.unit_length * cfg.unit_length
        x = _random_windows(b["motions"].float(), m_lens, w, gen)       # (B, w, 263)
        units = enc(x[..., :-4])                                         # (B, w / 4, latent)
        recon = decoder(units)                                           # (B, w, 263)
        loss_rec = F.l1_loss(recon, x)
        loss_sparsity = units.abs().mean()
        loss_smooth = F.l1_loss(units[:, 1:], units[:, :-1])
        loss = loss_rec + cfg.lambda_sparsity * loss_sparsity + cfg.lambda_smooth * loss_smooth
        opt.zero_grad()
        loss.backward()
        opt.step()
        history.append({"stage": "movement", "step": step, "loss": loss.item(), "loss_rec": loss_rec.item()})
    return history


def train_contrastive(model: T2MEvaluator, loader: Iterable, cfg, train_movement: bool = False) -> list[dict]:
    """Stage 2: text + motion encoders on the contrastive loss, `cfg.steps` steps."""
    gen = torch.Generator().manual_seed(cfg.seed + 1)
    parts = [model.text_encoder, model.motion_encoder] + ([model.movement_encoder] if train_movement else [])
    opt = torch.optim.Adam([p for m in parts for p in m.parameters()], lr=cfg.lr)
    model.train()
    if not train_movement:
        freeze(model.movement_encoder)        # T2M: movements are detached, encoder in eval mode
    history = []
    batches = _cycle(loader)
    for step in range(cfg.steps):
        b = next(batches)
        text_emb, motion_emb = model(b["word_embs"], b["pos_onehot"], b["cap_lens"], b["motions"], b["m_lens"])
        losses = contrastive_loss(text_emb, motion_emb, cfg.margin, generator=gen)
        opt.zero_grad()
        losses["loss"].backward()
        for m in parts:                        # T2M clips each network separately
            torch.nn.utils.clip_grad_norm_(m.parameters(), cfg.grad_clip)
        opt.step()
        history.append({"stage": "contrastive", "step": step, **{k: v.item() for k, v in losses.items()}})
    return history


def train_evaluator(loader: Iterable, cfg, model: T2MEvaluator | None = None) -> tuple[T2MEvaluator, list[dict]]:
    """Both stages on the training loader (re-iterated as needed); returns (frozen evaluator, loss history)."""
    torch.manual_seed(cfg.seed)
    model = model if model is not None else T2MEvaluator(cfg)
    history = pretrain_movement(model, loader, cfg) if cfg.movement_steps > 0 else []
    history += train_contrastive(model, loader, cfg, train_movement=cfg.movement_steps == 0)
    return freeze(model), history
