"""Evaluation: each run's rows through the T2M protocol (eval/protocol.py), one result JSON per ResultKey, and the
`denoisers` reproduce stage that trains and evaluates the whole grid on exp.workers processes."""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import json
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
from .machine import machine
from .release import RELEASED
from .results import save_result
from .runs import RANDOM_DROP, find_run, grid, kept_ids, shard_runs, split_hash
from .training import copy_checkpoint, train_or_load_evaluator, train_run, train_vae, word_vectorizer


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
        return {"run": name, "weights": str(folder), "trained_s": round(train_s, 1), "evaluated": []}
    evaluator, _ = train_or_load_evaluator(cfg, progress=False)
    training = training_summary(folder)
    train_seconds = training.pop("seconds", None) if training else None     # timings go to the grid log
    loader = test_loader(cfg, run.split, word_vectorizer(cfg))
    gens = {k.key: make_generator(cfg, pipe, bank, video, s, seed=int(h[:8], 16)) for k, s, h in todo}
    t0 = time.perf_counter()
    res = evaluate(gens, loader, evaluator, cfg.eval, include_real=True)
    done, row_seconds = [], {}
    for k, s, h in todo + ([(run.real_key, {"real": True}, real_h)] if need_real else []):
        row_name = "Real" if s.get("real") else k.key
        row = res["rows"][row_name]
        # no wall-clock time in a result file (they go to the grid log): its bytes are a function of the
        # config, the data and the code, so a sharded grid (`reproduce --shard`) merges to the unsharded bytes
        setting = {"run": run.name, "weights": str(folder), "split": run.split, "hash": h, "sampling": s,
                   "denoiser": run.denoiser, "encoder": run.encoder, "protocol": res["protocol"],
                   "training": training}
        save_result(result_path(cfg, k).parent, k.key, row, res["protocol"]["replications"], setting,
                    [a.key for a in run.aliases.get(k, ())])
        done.append(k.key)
        row_seconds[k.key] = res["seconds"].get(row_name)
    return {"run": name, "weights": str(folder), "trained_s": round(train_s, 1),
            "eval_s": round(time.perf_counter() - t0, 1), "evaluated": done, "row_seconds": row_seconds,
            "train_seconds": train_seconds}


def stage_denoisers(cfg: C.Config | str, overrides=None, shard: tuple[int, int] | None = None,
                    shard_root: Path | str | None = None) -> dict:
    """Build the bank, then train and evaluate every run of the grid on exp.workers processes.

    shard=(i, n): only the runs runs.shard_runs assigns to shard i of n; their result files (written to the
    results folder as usual) are then copied with a manifest into <shard_root>/shard-<i>-of-<n>/ (write_shard),
    which `merge_shards` checks and copies back on the machine that builds the tables."""
    cfg = C.resolve(cfg, overrides)
    threads(max(1, cfg.exp.workers))
    vae, vae_folder, _ = train_vae(cfg)
    bank = build_bank(cfg, vae, vae_folder)
    train_or_load_evaluator(cfg)
    runs = grid(cfg)
    if shard is not None:
        runs = shard_runs(cfg, runs, *shard)
        folder = shard_folder(cfg, shard, shard_root)
        folder.mkdir(parents=True, exist_ok=True)
        log_path = folder / "grid_log.json"                # one log per shard: shards may share a cache
    else:
        log_path = paths.stage_dir(cfg.profile, "runs") / "grid_log.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    # the guidance sweep reads ours_filtered's weights: train that first, alone
    first = [r.name for r in runs if not r.train_from]
    later = [r.name for r in runs if r.train_from]
    weights = {}
    for names in (first, later):
        parallel = cfg.exp.workers > 1 and len(names) > 1
        with cf.ProcessPoolExecutor(cfg.exp.workers, mp_context=mp.get_context("spawn")) if parallel \
                else contextlib.nullcontext() as pool:
            results = (cf.as_completed([pool.submit(run_task, cfg, n) for n in names]) if parallel
                       else (run_task(cfg, n, progress=True) for n in names))
            for out in tqdm(results, total=len(names), desc="denoiser grid", leave=False):
                out = out.result() if parallel else out
                weights[out["run"]] = Path(out["weights"])
                if out["evaluated"] or out["run"] not in log:          # a cached rerun keeps the first timings
                    log[out["run"]] = out
                mio.save_json(log_path, log)
                print(f"[denoisers] {out['run']}: trained {out['trained_s']} s, evaluated {out['evaluated']}",
                      flush=True)
    summary = {"bank": str(bank.folder), "latent_std": bank.meta["latent_std"], "runs": len(first) + len(later)}
    if shard is not None:
        manifest = write_shard(cfg, shard, shard_root, runs, weights)
        summary.update(shard=f"{shard[0]}/{shard[1]}", folder=str(folder), results=sum(
            len(v["results"]) for v in manifest["runs"].values()))
    return summary


# ---- shards: the grid on several machines (`reproduce --shard i/n`, then `reproduce --merge`) ----
SHARD_FORMAT = 1
# runs whose weights a stage after the denoisers reads (extras: the parameter table and the inference time of
# ours_filtered; release: the models that ship); a shard that trains one puts its pipeline folder in the shard, so
# the merge trains nothing
READ_AFTER = tuple(dict.fromkeys(("ours_filtered", *RELEASED)))


def grid_config_hash(cfg: C.Config) -> str:
    """The hash every shard of one grid must share: every config section (the process counts `workers` left out:
    no byte depends on them, so shards may use different machines' core counts)."""
    sections = {}
    for f in dataclasses.fields(cfg):
        if f.name == "profile":
            continue
        sec = getattr(cfg, f.name)
        if dataclasses.is_dataclass(sec) and "workers" in {g.name for g in dataclasses.fields(sec)}:
            sec = dataclasses.replace(sec, workers=0)
        sections[f.name] = sec
    return mio.config_hash({"profile": cfg.profile, **sections})


def shard_root_dir(cfg: C.Config, root: Path | str | None = None) -> Path:
    """Where shard folders go: `root` (--shard-dir) or <cache>/<profile>/shards."""
    return Path(root).expanduser() if root else paths.cache_root() / cfg.profile / "shards"


def shard_folder(cfg: C.Config, shard: tuple[int, int], root: Path | str | None = None) -> Path:
    return shard_root_dir(cfg, root) / f"shard-{shard[0]}-of-{shard[1]}"


def run_result_keys(run) -> list[ResultKey]:
    """The result files a run writes: one per row, and its test set's Real row (real_key) if it has one."""
    return [k for k, _ in run.rows] + ([run.real_key] if run.real_key is not None else [])


def write_shard(cfg: C.Config, shard: tuple[int, int], root, runs, weights: dict[str, Path]) -> dict:
    """Copy the shard's result files into its folder (results/), the pipelines of READ_AFTER runs it trained
    (pipelines/<run folder>/pipeline) and its manifest.json last (a shard folder with a manifest is complete):
    shard, config hash, the whole grid's run names, per run its result files and their sha256, the cache the
    weights paths in the results point into, and the machine."""
    folder = shard_folder(cfg, shard, root)
    res_dir = folder / "results"
    res_dir.mkdir(parents=True, exist_ok=True)
    entries, keep = {}, set()
    for run in runs:
        files = {}
        for k in run_result_keys(run):
            src = result_path(cfg, k)
            if not src.is_file():
                raise FileNotFoundError(f"{src}: run {run.name} of shard {shard[0]}/{shard[1]} wrote no result "
                                        f"{k.key!r}")
            data = src.read_bytes()
            mio.atomic_write_bytes(res_dir / src.name, data)
            files[src.name] = mio.sha256_bytes(data)
            keep.add(src.name)
        entries[run.name] = {"results": files, "weights": weights[run.name].name}
    for stale in res_dir.glob("*.json"):                 # left by an earlier run of this shard (another config)
        if stale.name not in keep:
            stale.unlink()
    for name in READ_AFTER:
        if name in weights and (weights[name] / "pipeline" / "config.json").is_file():
            dst = folder / "pipelines" / weights[name].name / "pipeline"
            if not (dst / "config.json").is_file():
                copy_checkpoint(weights[name] / "pipeline", dst)
    manifest = {"format": SHARD_FORMAT, "shard": list(shard), "profile": cfg.profile,
                "config": grid_config_hash(cfg), "grid": sorted(r.name for r in grid(cfg)),
                "cache": str(paths.cache_root() / cfg.profile), "runs": entries, "machine": machine()}
    mio.save_json(folder / "manifest.json", manifest)
    return manifest


def read_shards(cfg: C.Config, root: Path | str | None = None) -> list[tuple[Path, dict]]:
    """Every shard folder under the shard root with its manifest, checked: each manifest of this format, profile
    and config hash (grid_config_hash of `cfg`), one shard count, each index 0..n-1 exactly once, every run of
    this config's grid in exactly one shard and no other, no result file claimed by two shards, and every result
    file's bytes equal to the sha256 its manifest lists. Raises ValueError / FileNotFoundError naming the fault."""
    base = shard_root_dir(cfg, root)
    found = sorted(base.glob("shard-*-of-*/manifest.json"))
    if not found:
        raise FileNotFoundError(f"{base}: no shard folders (shard-<i>-of-<n>/manifest.json); run "
                                f"`motionduet-lite reproduce --shard i/n` first (or give --shard-dir)")
    want = grid_config_hash(cfg)
    names = sorted(r.name for r in grid(cfg))
    shards, counts = {}, set()
    for path in found:
        m = mio.load_json(path)
        where = path.parent
        if m.get("format") != SHARD_FORMAT:
            raise ValueError(f"{path}: shard manifest format {m.get('format')!r}, expected {SHARD_FORMAT}")
        if m.get("profile") != cfg.profile or m.get("config") != want:
            raise ValueError(f"{path}: made with another config (profile {m.get('profile')}, config hash "
                             f"{m.get('config')}); this merge has profile {cfg.profile}, config hash {want}: merge "
                             f"with the same --profile and --set as the shards")
        if m.get("grid") != names:
            raise ValueError(f"{path}: the shard's grid differs from this config's ({len(m.get('grid', []))} vs "
                             f"{len(names)} runs): another version of the code?")
        i, n = m["shard"]
        if where.name != f"shard-{i}-of-{n}":
            raise ValueError(f"{path}: the manifest says shard {i}/{n}, the folder is {where.name}")
        counts.add(n)
        shards[i] = (where, m)
    if len(counts) > 1:
        raise ValueError(f"{base}: shards of different counts {sorted(counts)}; keep one split's folders only")
    n = counts.pop()
    missing = [i for i in range(n) if i not in shards]
    if missing:
        raise ValueError(f"{base}: shard(s) {', '.join(f'{i}/{n}' for i in missing)} missing (no manifest: not "
                         f"finished, or not copied here)")
    owner, files = {}, {}
    for i in sorted(shards):
        where, m = shards[i]
        for run, entry in m["runs"].items():
            if run in owner:
                raise ValueError(f"run {run!r} is in shard {owner[run]}/{n} and in shard {i}/{n}")
            owner[run] = i
            for fname, digest in entry["results"].items():
                if fname in files:
                    raise ValueError(f"result file {fname} is written by shard {files[fname]}/{n} and by shard "
                                     f"{i}/{n}")
                files[fname] = i
                f = where / "results" / fname
                if not f.is_file() or mio.sha256_file(f) != digest:
                    raise ValueError(f"{f}: {'missing' if not f.is_file() else 'bytes differ from'} the sha256 "
                                     f"its manifest lists (an incomplete copy?)")
    absent = [r for r in names if r not in owner]
    extra = sorted(set(owner) - set(names))
    if absent or extra:
        raise ValueError(f"{base}: " + "; ".join(x for x in (
            f"run(s) of the grid in no shard: {', '.join(absent)}" if absent else "",
            f"run(s) not in this grid: {', '.join(extra)}" if extra else "") if x))
    return [shards[i] for i in sorted(shards)]


def merge_shards(cfg: C.Config | str, root: Path | str | None = None, overrides=None) -> dict:
    """Check every shard (read_shards), then copy their result files into this cache's results folder, their
    READ_AFTER pipelines into runs/denoisers/ (so the extras stage trains nothing) and their grid logs into
    runs/grid_log.json. A result's "weights" (the run folder in the shard's cache) is rewritten to the same folder
    in this cache, so the merged files equal an unsharded run's here byte for byte; files with no such path are
    copied as they are."""
    cfg = C.resolve(cfg, overrides)
    shards = read_shards(cfg, root)
    here = str(paths.cache_root() / cfg.profile)
    out = paths.stage_dir(cfg.profile, "runs") / "results"
    out.mkdir(parents=True, exist_ok=True)
    den = paths.stage_dir(cfg.profile, "runs") / "denoisers"
    log_path = paths.stage_dir(cfg.profile, "runs") / "grid_log.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    copied = replaced = 0
    for where, m in shards:
        for run, entry in m["runs"].items():
            for fname in entry["results"]:
                data = (where / "results" / fname).read_bytes()
                data = rebase_weights(data, m["cache"], here)
                dst = out / fname
                if dst.is_file() and dst.read_bytes() != data:
                    replaced += 1
                mio.atomic_write_bytes(dst, data)
                copied += 1
        for pipe in sorted((where / "pipelines").glob("*/pipeline")):
            dst = den / pipe.parent.name / "pipeline"
            if not (dst / "config.json").is_file():
                copy_checkpoint(pipe, dst)
        if (where / "grid_log.json").is_file():
            log.update(mio.load_json(where / "grid_log.json"))
    mio.save_json(log_path, log)
    n = len(shards)
    return {"shards": n, "from": str(shard_root_dir(cfg, root)), "runs": sum(len(m["runs"]) for _, m in shards),
            "results": copied, "replaced": replaced,
            "machines": sorted({m.get("machine", {}).get("cpu", "unknown") for _, m in shards})}


def rebase_weights(data: bytes, shard_cache: str, here: str) -> bytes:
    """A result file's bytes with setting.weights moved from the shard's cache (<cache>/<profile>) to `here`;
    unchanged when it already points here or not into the shard's cache."""
    if shard_cache == here:
        return data
    d = json.loads(data)
    w = d.get("setting", {}).get("weights")
    if not isinstance(w, str) or not w.startswith(shard_cache.rstrip("/") + "/"):
        return data
    d["setting"]["weights"] = here.rstrip("/") + w[len(shard_cache.rstrip("/")):]
    return (json.dumps(d, indent=1, sort_keys=False) + "\n").encode()
