"""The T2M evaluation loop: generators over the test set, n replications, mean +- 95% interval per metric.

    rows = {"Baseline": baseline_generator, "Ours": ours_generator}        # batch -> (motions, m_lens)
    result = evaluate(rows, test_loader, evaluator, cfg.eval)              # adds the "Real" row
    save_json("metrics.json", result)

A generator is any callable `batch -> (motions (B, T, 263) normalised, m_lens (B,))` that makes one motion per
caption of the batch (a dict as in eval/training.py, plus whatever it needs: captions, ids, video features).
Each replication (T2M final_evaluations.py):
  1. a reference pass over the loader: real motions -> evaluator -> Gaussian fit (the FID reference);
  2. an evaluation pass: every row generates for the same batches; samples are shuffled with the
     replication's seed and cut into R-precision batches of 32 (incomplete last batch dropped);
     R-precision top-1/2/3 and MM-Dist on (caption, generated motion), FID against pass 1, Diversity over 300
     pairs; MultiModality from mm_texts captions x mm_repeats generations, mm_pairs pairs each.
The "Real" row uses the real test motions as its "generations" (no MultiModality, as in the paper's tables).
With a deterministic loader the two passes coincide and Real FID is exactly 0; with random crops/captions
(as T2M's loader) it is small but not 0.  Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping

import numpy as np
import torch

from . import metrics
from .evaluator import T2MEvaluator
from .training import unpack_batch

Generator = Callable[[dict], tuple]
METRICS = ("R_precision_top1", "R_precision_top2", "R_precision_top3", "FID", "MM_Dist", "Diversity",
           "MultiModality")


def real_generator(batch: dict):
    """The "Real" row: the test motions themselves."""
    return batch["motions"], batch["m_lens"]


def _take(batch: dict, idx: list[int]) -> dict:
    """Rows `idx` of every per-sample entry of a batch (tensors, arrays, lists); other entries as they are."""
    n = len(batch["motions"])
    out = {}
    for k, v in batch.items():
        if isinstance(v, torch.Tensor) and v.ndim > 0 and v.shape[0] == n:
            out[k] = v[torch.as_tensor(idx)]
        elif isinstance(v, np.ndarray) and v.ndim > 0 and v.shape[0] == n:
            out[k] = v[np.asarray(idx)]
        elif isinstance(v, (list, tuple)) and len(v) == n:
            out[k] = [v[i] for i in idx]
        else:
            out[k] = v
    return out


def _device(model: torch.nn.Module) -> torch.device:
    return next(model.parameters()).device


@torch.no_grad()
def _embed_motion(evaluator: T2MEvaluator, motions, m_lens, who: str) -> np.ndarray:
    dev = _device(evaluator)
    try:
        return evaluator.embed_motion(torch.as_tensor(motions).to(dev), torch.as_tensor(m_lens).to(dev)).cpu().numpy()
    except ValueError as e:
        raise ValueError(f"{who}: {e}") from None


def _generate_and_embed(evaluator: T2MEvaluator, gen: Generator, batch: dict, who: str) -> np.ndarray:
    out = gen(batch)
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise ValueError(f"{who}: expected (motions (B, T, 263), m_lens (B,)), got {type(out).__name__}")
    if len(out[0]) != len(batch["motions"]):
        raise ValueError(f"{who}: returned {len(out[0])} motions for {len(batch['motions'])} captions")
    return _embed_motion(evaluator, out[0], out[1], who)


@torch.no_grad()
def _embed_text(evaluator: T2MEvaluator, b: dict) -> np.ndarray:
    dev = _device(evaluator)
    return evaluator.embed_text(b["word_embs"].to(dev), b["pos_onehot"].to(dev), b["cap_lens"]).cpu().numpy()


def _load_batches(loader: Iterable) -> list[dict]:
    batches = [unpack_batch(b) for b in loader]
    if not batches or sum(len(b["motions"]) for b in batches) == 0:
        raise ValueError("test loader yielded no samples (empty test split?)")
    return batches


def _check_sizes(n: int, cfg, with_mm: bool) -> None:
    if n < cfg.r_precision_batch:
        raise ValueError(f"test set has {n} samples; R-precision needs at least r_precision_batch = "
                         f"{cfg.r_precision_batch}")
    if n <= cfg.diversity_pairs:
        raise ValueError(f"test set has {n} samples; Diversity needs more than diversity_pairs = {cfg.diversity_pairs}")
    if with_mm and (cfg.mm_texts > n or cfg.mm_repeats <= cfg.mm_pairs):
        raise ValueError(f"MultiModality needs mm_texts ({cfg.mm_texts}) <= test samples ({n}) and "
                         f"mm_repeats ({cfg.mm_repeats}) > mm_pairs ({cfg.mm_pairs})")


def _one_replication(rows: Mapping[str, Generator], mm_rows: set[str], loader, evaluator, cfg, seed: int,
                     timings: dict) -> dict[str, dict[str, float]]:
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    # 1. FID reference: the real test motions, in their own pass (T2M's gt_loader)
    ref_batches = _load_batches(loader)
    _check_sizes(sum(len(b["motions"]) for b in ref_batches), cfg, bool(mm_rows))
    ref = np.concatenate([_embed_motion(evaluator, b["motions"], b["m_lens"], "test loader") for b in ref_batches])
    mu_ref, cov_ref = metrics.activation_statistics(ref)
    del ref_batches
    # 2. evaluation pass, shared by all rows
    batches = _load_batches(loader)
    text = np.concatenate([_embed_text(evaluator, b) for b in batches])            # (N, E)
    where = [(i, j) for i, b in enumerate(batches) for j in range(len(b["motions"]))]
    n = len(where)
    _check_sizes(n, cfg, bool(mm_rows))
    order = rng.permutation(n)                 # this replication's R-precision batches
    mm_pick = rng.choice(n, cfg.mm_texts, replace=False) if mm_rows else []
    out = {}
    for name, gen in rows.items():
        t0 = time.perf_counter()
        motion = np.concatenate([_generate_and_embed(evaluator, gen, b, f"generator '{name}'") for b in batches])
        r_prec, mm_dist, _ = metrics.r_precision_and_mm_dist(text[order], motion[order], cfg.r_precision_batch)
        res = {f"R_precision_top{k + 1}": float(r_prec[k]) for k in range(3)}
        res["MM_Dist"] = mm_dist
        res["FID"] = metrics.frechet_distance(mu_ref, cov_ref, *metrics.activation_statistics(motion))
        # every row draws the same random pairs within a replication (fresh ones in the next replication)
        res["Diversity"] = metrics.diversity(motion, cfg.diversity_pairs, np.random.default_rng([seed, 1]))
        if name in mm_rows:
            mm = []
            for k in mm_pick:                  # one caption repeated mm_repeats times -> (R, E)
                i, j = where[k]
                rep = _take(batches[i], [j] * cfg.mm_repeats)
                mm.append(_generate_and_embed(evaluator, gen, rep, f"generator '{name}' (multimodality)"))
            res["MultiModality"] = metrics.multimodality(np.stack(mm), cfg.mm_pairs, np.random.default_rng([seed, 2]))
        out[name] = res
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0
    return out


def evaluate(generators: Mapping[str, Generator], loader: Iterable, evaluator: T2MEvaluator, cfg,
             include_real: bool = True, multimodality: bool = True, seed: int | None = None,
             replications: int | None = None) -> dict:
    """Run the protocol for every generator (plus "Real") and summarise the replications. JSON-able dict:

    {"protocol": {...}, "rows": {name: {metric: {"mean", "interval", "values"}}}, "seconds": {name: s}}
    `cfg` is an EvalConfig (replications, r_precision_batch, diversity_pairs, mm_texts, mm_repeats, mm_pairs).
    """
    if not isinstance(generators, Mapping):
        raise ValueError("generators: expected a dict {row name: callable(batch) -> (motions, m_lens)}")
    rows = ({"Real": real_generator} if include_real else {}) | dict(generators)
    if not rows:
        raise ValueError("nothing to evaluate: no generators and include_real=False")
    mm_rows = {k for k in rows if multimodality and k != "Real"}
    n_rep = cfg.replications if replications is None else replications
    if n_rep < 1:
        raise ValueError(f"replications must be >= 1, got {n_rep}")
    seed = cfg.seed if seed is None else seed
    evaluator.eval()
    timings: dict[str, float] = {}
    runs = [_one_replication(rows, mm_rows, loader, evaluator, cfg, seed + r, timings) for r in range(n_rep)]
    summary = {}
    for name in rows:
        summary[name] = {}
        for m in METRICS:
            vals = [run[name][m] for run in runs if m in run[name]]
            if vals:
                mean, half = metrics.mean_interval(vals)
                summary[name][m] = {"mean": mean, "interval": half, "values": vals}
    protocol = {k: getattr(cfg, k) for k in ("r_precision_batch", "diversity_pairs", "mm_texts", "mm_repeats",
                                             "mm_pairs")}
    return {"protocol": {**protocol, "replications": n_rep, "seed": seed}, "rows": summary,
            "seconds": {k: round(v, 3) for k, v in timings.items()}}


def format_row(row: dict, digits: int = 3) -> dict[str, str]:
    """{metric: "mean ± interval"} strings for one row of `evaluate`'s result. A value that rounds to zero prints
    without a sign (the FID of two identical sets can come out as -1e-9 from the matrix square root's round-off)."""
    def num(x):
        return f"{round(float(x), digits) + 0.0:.{digits}f}"
    return {m: f"{num(v['mean'])} ± {num(v['interval'])}" for m, v in row.items()}
