"""The `release` reproduce stage: what ships is a row of the tables.

The grid's seed-0 `ours_filtered` (the full model) and `baseline` (MLD, text only) are exported as pipeline
folders, each with a model card whose quality row is that run's own result file, the one the tables print:

    motionduet-lite reproduce --profile lite --only release      # after the denoisers stage

The lite profile writes weights/lite/<name>/ (the committed models, what `generate` and the notebooks load); any
other profile writes <cache>/<profile>/release/<name>/, so a smoke run leaves the repository alone. A folder is
built beside its destination and renamed into place, so it appears whole or not at all. The bytes follow the grid
run's, so a rerun on the same machine writes the same files (the README, Same seed, same bytes).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from .. import config as C
from .. import paths
from ..pipeline import MotionDuetPipeline, quality_from_result

RELEASED = ("ours_filtered", "baseline")      # the grid runs that ship, seed 0


def release_root(profile: str) -> Path:
    """Where the released folders go: weights/lite/ for the lite profile, <cache>/<profile>/release/ otherwise."""
    return paths.REPO_ROOT / "weights" / profile if profile == "lite" else paths.stage_dir(profile, "release")


def _result(results: Path, name: str) -> tuple[Path, dict]:
    path = results / f"{name}.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no result for grid run {name!r}; the release stage ships the grid's own "
                                "rows, so run the denoisers stage first (with exp.runs including it)")
    d = json.loads(path.read_text(encoding="utf-8"))
    folder = Path(d.get("setting", {}).get("weights", ""))
    if not (folder / "pipeline" / "config.json").is_file():
        raise FileNotFoundError(f"{path}: setting.weights={folder} holds no pipeline/config.json (the run folder "
                                "this result was evaluated from); rerun the denoisers stage")
    return path, d


def card_for(cfg: C.Config, name: str, result_path: Path, result: dict) -> dict:
    """The model card of a released run: its data, its quality row (its result file) and how it was made."""
    setting = result.get("setting", {})
    sampling, training = setting.get("sampling", {}), setting.get("training", {})
    n_clips = cfg.data.n_base * (2 if cfg.data.mirror else 1)
    filtered = name.endswith("_filtered")
    data = (f"the project's generated HumanML3D-format data, profile {cfg.profile} ({n_clips:,} clips with mirrors), "
            + (f"training split filtered by the automated cleaning (landmarks: {cfg.clean.landmarks})" if filtered
               else "the whole training split"))
    if sampling.get("video"):
        data += f"; video features from the {setting.get('encoder', '?')} lite video encoder"
    rel = result_path.relative_to(paths.cache_root()) if result_path.is_relative_to(paths.cache_root()) else result_path
    d = cfg.denoiser
    return {"data": data, "quality": quality_from_result(result_path),
            "quality_source": f"results/{cfg.profile}/runs/results/{result_path.name}",
            "quality_note": (f"the grid's row {result.get('name', name)} (seed 0): "
                             f"{setting.get('protocol', {}).get('replications', '?')} replications, "
                             f"{'text + video' if sampling.get('video') else 'text only'}, "
                             f"guidance {sampling.get('mode', '?')}"),
            "notes": (f"Grid run {name}, training seed 0, {training.get('steps', d.steps):,} steps (batch {d.batch_size}, "
                      f"lr {d.lr:g}, {d.schedule} schedule, warm-up {d.warmup}, EMA {d.ema:g}), exported by the "
                      f"release stage of `motionduet-lite reproduce --profile {cfg.profile}` from {rel}.")}


def stage_release(cfg: C.Config) -> dict:
    """Export RELEASED from the grid's results (the cache's runs/results) to release_root(profile)."""
    results = paths.cache_root() / cfg.profile / "runs" / "results"
    out, done = release_root(cfg.profile), {}
    for name in RELEASED:
        result_path, result = _result(results, name)
        src = Path(result["setting"]["weights"]) / "pipeline"
        pipe = MotionDuetPipeline.from_pretrained(src)
        pipe.card = {}                                     # the card is the release's own, not the run folder's
        dst = out / name
        tmp = dst.parent / f".{name}.release.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        pipe.save_pretrained(tmp, card=card_for(cfg, name, result_path, result))
        shutil.rmtree(dst, ignore_errors=True)
        tmp.rename(dst)
        done[name] = {"folder": str(dst.relative_to(paths.REPO_ROOT) if dst.is_relative_to(paths.REPO_ROOT) else dst),
                      "row": result.get("name", name), "from": str(src)}
        print(f"[release] {name} -> {dst}", flush=True)
    return done
