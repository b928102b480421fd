"""`motionduet-lite reproduce`: run every stage of the pipeline in order, skipping what is cached.

    motionduet-lite reproduce --profile lite                 # everything (resumes where it stopped)
    motionduet-lite reproduce --profile lite --only denoisers tables --set exp.runs=baseline,ours
    motionduet-lite reproduce --profile smoke --only data render
    motionduet-lite reproduce --profile lite --set data.root=/path/to/HumanML3D
    motionduet-lite reproduce --profile lite --retrain vae   # train the VAE too, not the shipped one
    motionduet-lite reproduce --profile lite --retrain vae encoders evaluator   # train every shipped stage
    motionduet-lite reproduce --profile lite --shard 3/8     # one machine's part of the denoiser grid
    motionduet-lite reproduce --profile lite --shard auto    # SLURM array task / torchrun rank as the shard
    motionduet-lite reproduce --profile lite --merge         # check and collect the shards, then extras, tables

The configuration is parsed and checked once (config.load) and the Config object goes to every stage; the module
that owns the work decides itself what is already done (caches are keyed by config sections and by input hashes)
and the stage returns a small summary. Stage wall times go to
<cache>/<profile>/reproduce/stages.json, so the cost of a lite run is measured, not guessed, each with the machine
it ran on (machine()). Several machines: docs/reproduce.md, Running the grid on several machines.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path
from typing import Callable

from .. import config as C
from .. import io as mio
from .. import paths, repro, synth
from ..clean import score
from ..dataset import check_folder
from ..encoders import store
from ..render import job
from ..render.job import clip_ids
from . import encoder_stage, evaluation, regenerate, shipped
from .machine import machine
from .release import stage_release


def stage_data(cfg: C.Config) -> dict:
    root = synth.ensure_dataset(cfg, progress=True)
    return {"root": str(root), "clips": len(_clip_ids(root))}


def _clip_ids(root) -> list[str]:
    return clip_ids(root)


def stage_render(cfg: C.Config) -> dict:
    manifest = job.run_job(cfg)
    return {"clips": len(manifest["clips"]), "root": manifest["config"]["data_root"]}


def stage_clean(cfg: C.Config) -> dict:
    return score.run_clean(cfg)["split"]                         # source, readings, kept, kept_fraction


def stage_encoders(cfg: C.Config, retrain: bool = False) -> dict:
    # one torch thread: a matmul's summation order follows the thread count, so the bytes of a trained encoder
    # do too; the shipped lite encoders were trained with one thread (README, Same seed, same bytes)
    out = encoder_stage.run_encoders(cfg, "all", shipped=not retrain, threads=1)
    summary = {k: {m: round(v[m], 4) for m in ("r2", "r_at_1")} for k, v in mio.load_json(out / "probe.json").items()}
    summary["shipped"] = [s for s in store.STAGES if shipped.is_shipped(out / s)]
    if (out / "render_check.json").is_file():       # this run's renders against the shipped encoders' (shipped.py)
        check = mio.load_json(out / "render_check.json")
        summary["render_check"] = {k: check.get(k) for k in ("same_bytes", "within_tolerance", "tolerance",
                                                             "clips", "reference")}
    return summary


def stage_tables(cfg: C.Config) -> dict:
    results = paths.cache_root() / cfg.profile / "runs" / "results"
    if not results.is_dir() or not any(results.glob("*.json")):
        return {"built": [], "note": f"no evaluated runs in {results} yet: tables need the training stages"}
    out = paths.figures_dir(cfg.profile)
    readme = paths.REPO_ROOT / "README.md" if cfg.profile == "lite" else None     # lite: the reported run
    summary = regenerate.regenerate_all(results, out, readme)
    return {"built": summary["built"], "skipped": len(summary["skipped"]), "index": str(out / "tables.md")}


def stage_vae(cfg: C.Config, retrain: bool = False) -> dict:
    return repro.stage_vae(cfg, shipped=not retrain)


def stage_evaluator(cfg: C.Config, retrain: bool = False) -> dict:
    return repro.stage_evaluator(cfg, shipped=not retrain)


def stage_denoisers(cfg: C.Config) -> dict:
    return repro.stage_denoisers(cfg)


def stage_extras(cfg: C.Config) -> dict:
    return repro.stage_extras(cfg)


# run in this order (repro/ owns the training / evaluation stages)
STAGES: dict[str, Callable[[C.Config], dict]] = {
    "data": stage_data,
    "render": stage_render,
    "clean": stage_clean,
    "encoders": stage_encoders,
    "vae": stage_vae,
    "evaluator": stage_evaluator,
    "denoisers": stage_denoisers,
    "extras": stage_extras,
    "tables": stage_tables,
    "release": stage_release,
}


def check_stage_rules(cfg: C.Config, stages: list[str]) -> None:
    """Rules between sections that only matter when stages run together: the encoders read the renders, so
    their input size must be the renders' (checked here, before the render stage spends minutes)."""
    if "encoders" in stages:
        pairs = [("video.image_size", cfg.video.image_size, "render.resolution", cfg.render.resolution),
                 ("video.num_frames", cfg.video.num_frames, "render.n_frames", cfg.render.n_frames)]
        bad = [f"{a}={va} must equal {b}={vb}" for a, va, b, vb in pairs if va != vb]
        if bad:
            raise ValueError(f"the encoders read the renders: {'; '.join(bad)}")


def check_data_root(cfg: C.Config) -> None:
    """data.root (a user's HumanML3D folder) passes the whole-layout check of `motionduet-lite data check`
    (dataset.check_folder: splits, texts, Mean/Std, every clip) before any stage spends minutes on it."""
    if not cfg.data.root:
        return
    root = Path(cfg.data.root).expanduser()
    print(f"[reproduce] checking data.root={root} (HumanML3D layout, every clip)", flush=True)
    problems = check_folder(root)
    if problems:
        raise ValueError(f"data.root={root}: not a complete HumanML3D-layout folder: {problems[0]} ({len(problems)} "
                         f"problem(s) in all; `motionduet-lite data check {root}` lists each)")


RETRAINABLE = ("vae", "encoders", "evaluator")   # stages that reuse weights shipped in weights/<profile>/ unless told to retrain


AFTER_GRID = ("extras", "tables", "release")   # stages that read the whole grid's results: skipped in a shard, run by the merge


def parse_shard(text: str | None, env=None) -> tuple[int, int] | None:
    """--shard: "i/n" (0 <= i < n), or "auto": the scheduler's task index and count, from a SLURM job array
    (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT) or a torchrun launch (RANK of
    WORLD_SIZE). None: no shard (the whole grid)."""
    if text is None:
        return None
    env = os.environ if env is None else env
    if text == "auto":
        if "SLURM_ARRAY_TASK_ID" in env:
            lo = int(env.get("SLURM_ARRAY_TASK_MIN", 0))
            count = env.get("SLURM_ARRAY_TASK_COUNT") or str(int(env["SLURM_ARRAY_TASK_MAX"]) - lo + 1)
            i, n = int(env["SLURM_ARRAY_TASK_ID"]) - lo, int(count)
            where = "SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT"
        elif "RANK" in env and "WORLD_SIZE" in env:
            i, n, where = int(env["RANK"]), int(env["WORLD_SIZE"]), "RANK/WORLD_SIZE"
        else:
            raise ValueError("--shard auto: no scheduler found (SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT of a "
                             "SLURM job array, or RANK and WORLD_SIZE of torchrun); give --shard i/n")
        if not 0 <= i < n:
            raise ValueError(f"--shard auto: {where} give shard {i} of {n}, expected 0 <= i < n")
        return i, n
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard: expected i/n with 0 <= i < n (e.g. 0/4) or auto; got {text!r}") from None
    if not 0 <= i < n:
        raise ValueError(f"--shard: expected i/n with 0 <= i < n, got {text!r}")
    return i, n


def run_stages(cfg: C.Config | str, overrides: list[str] | None = None, only: list[str] | None = None,
               retrain: list[str] | None = None, shard: tuple[int, int] | None = None, merge: bool = False,
               shard_dir: str | Path | None = None) -> dict:
    """Run the stages (all, or `only`) in order with one Config: `cfg` itself, or load(profile, overrides),
    parsed and checked here once; every stage gets that object. `retrain` names stages of RETRAINABLE that
    train from scratch instead of starting from the weights shipped for exactly their config and data.

    shard=(i, n): the stages before the denoisers as usual, the denoisers stage on shard i's runs of the grid
    (evaluation.stage_denoisers), written to <shard_dir>/shard-<i>-of-<n>/; AFTER_GRID stages are skipped and the
    log goes to stages-shard-<i>-of-<n>.json (shards may share a cache). merge=True: the denoisers stage checks
    and copies every shard's results instead of training (evaluation.merge_shards), then the rest runs."""
    overrides = list(overrides or [])
    cfg = C.resolve(cfg, overrides)                 # fails fast on a bad profile or override
    profile = cfg.profile
    unknown = set(only or []) - set(STAGES)
    if unknown:
        raise ValueError(f"unknown stage(s) {sorted(unknown)}; stages are: {', '.join(STAGES)}")
    bad = set(retrain or []) - set(RETRAINABLE)
    if bad:
        raise ValueError(f"--retrain: {sorted(bad)} ship no weights; stages that do: {', '.join(RETRAINABLE)}")
    if shard is not None and merge:
        raise ValueError("--shard and --merge: a shard trains its part of the grid, the merge collects them; "
                         "give one")
    if shard is not None:
        shard = parse_shard(f"{shard[0]}/{shard[1]}")
    check_stage_rules(cfg, [s for s in STAGES if not only or s in only])
    check_data_root(cfg)
    log_name = "stages.json" if shard is None else f"stages-shard-{shard[0]}-of-{shard[1]}.json"
    log_path = paths.stage_dir(profile, "reproduce") / log_name
    log = mio.load_json(log_path) if log_path.is_file() else {}
    for name, fn in STAGES.items():
        if only and name not in only:
            continue
        if shard is not None and name in AFTER_GRID:
            print(f"[reproduce] stage {name} skipped: shard {shard[0]}/{shard[1]} (the merge runs it)", flush=True)
            continue
        what = "merge shards" if merge and name == "denoisers" else \
            f"shard {shard[0]}/{shard[1]}" if shard is not None and name == "denoisers" else ""
        print(f"[reproduce] stage {name} ({profile}{', ' + what if what else ''})", flush=True)
        t0 = time.perf_counter()
        if name == "denoisers" and merge:
            summary = evaluation.merge_shards(cfg, shard_dir)
        elif name == "denoisers" and shard is not None:
            summary = evaluation.stage_denoisers(cfg, shard=shard, shard_root=shard_dir)
        else:
            summary = (fn(cfg, retrain=name in (retrain or [])) if name in RETRAINABLE else fn(cfg)) or {}
        seconds = time.perf_counter() - t0
        log[name] = {"seconds": round(seconds, 2), "overrides": overrides, "config": C.section_hash(cfg, *_SECTIONS),
                     "machine": machine(rendered=name == "render"), "summary": summary}
        if shard is not None or (merge and name == "denoisers"):
            log[name]["shard" if shard is not None else "merge"] = f"{shard[0]}/{shard[1]}" if shard else True
        mio.save_json(log_path, log)
        print(f"[reproduce] stage {name} done in {seconds:.1f} s", flush=True)
    return log


_SECTIONS = tuple(f.name for f in dataclasses.fields(C.Config) if f.name != "profile")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    C.add_set_argument(p, example="exp.runs=baseline,ours")
    p.add_argument("--only", nargs="*", default=None, metavar="STAGE", help="run only these stages")
    p.add_argument("--retrain", nargs="*", default=[], metavar="STAGE", choices=RETRAINABLE,
                   help="train these stages from scratch instead of reusing the weights shipped for their exact "
                        "config and data (weights/<profile>/vae/, encoders/, evaluator/; see README, Stage times)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--shard", default=None, metavar="i/n",
                   help="train and evaluate only shard i of n of the denoiser grid (the stages before it as usual, "
                        "extras and tables skipped); 'auto': the index and count of a SLURM job array or a torchrun "
                        "launch (docs/reproduce.md)")
    g.add_argument("--merge", action="store_true",
                   help="instead of training the grid, check and copy every shard's results, then run the rest")
    p.add_argument("--shard-dir", default=None, metavar="DIR",
                   help="where shard folders are written (--shard) and read (--merge); default "
                        "<cache>/<profile>/shards")


def run(args) -> int:
    shard = parse_shard(getattr(args, "shard", None))
    run_stages(args.profile, args.set, args.only, args.retrain, shard=shard, merge=getattr(args, "merge", False),
               shard_dir=getattr(args, "shard_dir", None))               # parsed and checked once, there
    return 0
