"""Evaluation: each run's rows through the T2M protocol (eval/protocol.py), one result JSON per ResultKey, and the
`denoisers` reproduce stage that trains and evaluates the whole grid on exp.workers processes."""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .. import config as C
from .. import io as mio
from .. import paths
from ..dataset import HumanML3D, dataloader
from ..eval.protocol import evaluate
from ..eval.training import WithWords
from ..train import loss_slope
from .bank import Bank, build_bank, video_rows, view_of
from .common import base_id, data_root, threads
from .keys import ResultKey
from .results import save_result
from .runs import RANDOM_DROP, find_run, grid, kept_ids, split_hash
from .training import train_or_load_evaluator, train_run, train_vae, word_vectorizer


def test_loader(cfg: C.Config, split: str, vectorizer):
    """The T2M test loader (random crops and captions, seeded) over the test set, or its cleaning-kept part.

    exp.test_items > 0 keeps a fixed random subset of that many items (lite sizing); "filtered" then keeps the
    subset's items whose clip the cleaning stage kept, so both test sets share items.
    """
    ds = HumanML3D(data_root(cfg), "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                   seed=cfg.eval.seed)
    if 0 < cfg.exp.test_items < len(ds.items):
        pick = np.sort(np.random.default_rng(cfg.eval.seed).choice(len(ds.items), cfg.exp.test_items, replace=False))
        ds.items = [ds.items[i] for i in pick]
    if split == "filtered" or split.startswith(RANDOM_DROP):     # the random-drop control: the filtered test set
        kept = kept_ids(cfg)
        ds.items = [it for it in ds.items if base_id(it[0]) in kept]
    return WithWords(dataloader(ds, cfg.eval.r_precision_batch, shuffle=True, seed=cfg.eval.seed), vectorizer,
                     cfg.eval.max_text_len)


def row_guidance(guidance: C.GuidanceConfig, setting: dict) -> C.GuidanceConfig:
    """The GuidanceConfig one result row samples with: the run's, with the row's perturbation (perturb, p)."""
    g = dataclasses.replace(guidance, **{k: setting[k] for k in ("perturb", "p") if k in setting})
    C.check_section("guidance", g)
    return g


def make_generator(cfg: C.Config, pipe, bank: Bank, video, setting: dict, seed: int):
    """A protocol generator (batch -> (motions (B, T, 263) normalised, m_lens)) for one result row.

    The row's guidance settings go to each pipeline call; the pipeline itself is never changed, so one
    pipeline serves every row of a sweep."""
    vid_rows, vid = video
    g = row_guidance(pipe.guidance_cfg, setting)
    gen = torch.Generator().manual_seed(seed)
    use_video = setting["video"] and vid is not None

    def generate(batch):
        lens = torch.as_tensor(batch["m_lens"])
        video = mask = None
        if use_video:
            ids = batch["id"]
            rows = video_rows(vid_rows, ids)
            views = np.array([view_of(i, vid.shape[1]) for i in ids])
            video, mask = vid[np.maximum(rows, 0), views], torch.from_numpy(rows >= 0)
        out = pipe(bank.text_for(list(batch["caption"])), lens, video=video, video_mask=mask, mode=setting["mode"],
                   omega=setting.get("omega"), generator=gen, n_steps=cfg.exp.sample_steps, progress=False,
                   return_joints=False, guidance=g)
        return out["features_norm"], lens

    return generate


def result_path(cfg: C.Config, key: ResultKey | str) -> Path:
    """<cache>/<profile>/runs/results/<key.filename>.json."""
    key = key if isinstance(key, ResultKey) else ResultKey.from_key(key)
    return paths.stage_dir(cfg.profile, "runs") / "results" / f"{key.filename}.json"


def eval_hash(cfg: C.Config, run_folder: Path, setting: dict, split: str) -> str:
    return mio.config_hash({"run": run_folder.name, "setting": setting, "eval": cfg.eval, "split": split,
                            "test_items": cfg.exp.test_items, "sample_steps": cfg.exp.sample_steps,
                            "guidance": cfg.guidance,
                            **({"clean": split_hash(cfg, split)} if split != "all" else {})})


def is_done(cfg: C.Config, key: ResultKey, h: str) -> bool:
    p = result_path(cfg, key)
    if not p.is_file():
        return False
    try:
        return mio.load_json(p).get("setting", {}).get("hash") == h
    except ValueError:
        return False                                                      # a broken file is redone


def training_summary(folder: Path) -> dict | None:
    """A run's training length and how fast its loss still fell at the end (train.loss_slope over the last 20%
    of steps; the lite rule for "converged" is a slope under 2% per 1,000 steps), from its checkpoint."""
    state = folder / "ckpt" / "state.json"
    if not state.is_file():
        return None
    st = mio.load_json(state)
    hist = st["history"]
    out = {"steps": int(st["step"]), "seconds": round(float(hist["seconds"]), 1)}
    if len(hist.get("step", [])) >= 3:
        slope = loss_slope(hist)
        out.update(loss_last20pct=round(slope["mean"], 5), slope_pct_per_1000=round(slope["slope_pct_per_1000"], 3),
                   converged=bool(slope["slope_pct_per_1000"] > -2.0))
    return out


def run_task(cfg: C.Config, name: str, progress: bool = False) -> dict:
    """Train one run of the grid (or reuse it) and evaluate its missing rows. Runs in a worker process."""
    threads(1)
    run, weights = find_run(cfg, name)
    vae, vae_folder, _ = train_vae(cfg, progress=False)
    bank = build_bank(cfg, vae, vae_folder, progress=False)
    t0 = time.perf_counter()
    pipe, folder, video = train_run(cfg, weights, vae, bank, progress)
    train_s = time.perf_counter() - t0
    rows = [(k, s, eval_hash(cfg, folder, s, run.split)) for k, s in run.rows]
    todo = [(k, s, h) for k, s, h in rows if not is_done(cfg, k, h)]
    real_h = eval_hash(cfg, folder, {"real": True}, run.split)
    need_real = run.real_key is not None and not is_done(cfg, run.real_key, real_h)
    if not todo and not need_real:
        return {"run": name, "trained_s": round(train_s, 1), "evaluated": []}
    evaluator, _ = train_or_load_evaluator(cfg, progress=False)
    training = training_summary(folder)
    loader = test_loader(cfg, run.split, word_vectorizer(cfg))
    gens = {k.key: make_generator(cfg, pipe, bank, video, s, seed=int(h[:8], 16)) for k, s, h in todo}
    t0 = time.perf_counter()
    res = evaluate(gens, loader, evaluator, cfg.eval, include_real=True)
    done = []
    for k, s, h in todo + ([(run.real_key, {"real": True}, real_h)] if need_real else []):
        row_name = "Real" if s.get("real") else k.key
        row = res["rows"][row_name]
        setting = {"run": run.name, "weights": str(folder), "split": run.split, "hash": h, "sampling": s,
                   "denoiser": run.denoiser, "encoder": run.encoder, "protocol": res["protocol"],
                   "seconds": res["seconds"].get(row_name), "training": training}
        save_result(result_path(cfg, k).parent, k.key, row, res["protocol"]["replications"], setting,
                    [a.key for a in run.aliases.get(k, ())])
        done.append(k.key)
    return {"run": name, "trained_s": round(train_s, 1), "eval_s": round(time.perf_counter() - t0, 1),
            "evaluated": done}


def stage_denoisers(cfg: C.Config | str, overrides=None) -> dict:
    """Build the bank, then train and evaluate every run of the grid on exp.workers processes."""
    cfg = C.resolve(cfg, overrides)
    threads(max(1, cfg.exp.workers))
    vae, vae_folder, _ = train_vae(cfg)
    bank = build_bank(cfg, vae, vae_folder)
    train_or_load_evaluator(cfg)
    runs = grid(cfg)
    log_path = paths.stage_dir(cfg.profile, "runs") / "grid_log.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    # the guidance sweep reads ours_filtered's weights: train that first, alone
    first = [r.name for r in runs if not r.train_from]
    later = [r.name for r in runs if r.train_from]
    for names in (first, later):
        parallel = cfg.exp.workers > 1 and len(names) > 1
        with cf.ProcessPoolExecutor(cfg.exp.workers, mp_context=mp.get_context("spawn")) if parallel \
                else contextlib.nullcontext() as pool:
            results = (cf.as_completed([pool.submit(run_task, cfg, n) for n in names]) if parallel
                       else (run_task(cfg, n, progress=True) for n in names))
            for out in tqdm(results, total=len(names), desc="denoiser grid", leave=False):
                out = out.result() if parallel else out
                if out["evaluated"] or out["run"] not in log:          # a cached rerun keeps the first timings
                    log[out["run"]] = out
                mio.save_json(log_path, log)
                print(f"[denoisers] {out['run']}: trained {out['trained_s']} s, evaluated {out['evaluated']}",
                      flush=True)
    return {"bank": str(bank.folder), "latent_std": bank.meta["latent_std"], "runs": len(first) + len(later)}
