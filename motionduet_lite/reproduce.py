"""`motionduet-lite reproduce`: run every stage of the pipeline in order, skipping what is cached.

    motionduet-lite reproduce --profile lite                 # everything (resumes where it stopped)
    motionduet-lite reproduce --profile lite --only denoisers tables --set exp.runs=baseline,ours
    motionduet-lite reproduce --profile smoke --only data render
    motionduet-lite reproduce --profile lite --set data.root=/path/to/HumanML3D

Each stage calls the module that owns the work with (profile, overrides); that module decides itself what is
already done (caches are keyed by config and by input hashes) and the stage returns a small summary. Stage wall times go to
<cache>/<profile>/reproduce/stages.json, so the cost of a lite run is measured, not guessed.
"""
from __future__ import annotations

import argparse
import time
from typing import Callable

from . import config as C
from . import io as mio
from . import paths



def stage_data(profile: str, overrides: list[str]) -> dict:
    from . import synth
    root = synth.ensure_dataset(profile, overrides, progress=True)
    return {"root": str(root), "clips": len((root / "all.txt").read_text().split())}


def stage_render(profile: str, overrides: list[str]) -> dict:
    from .render import job
    manifest = job.run_job(profile, overrides)
    return {"clips": len(manifest["clips"])}


def stage_clean(profile: str, overrides: list[str]) -> dict:
    from .clean import score
    return score.run_clean(profile, overrides)["split"]         # source, readings, kept, kept_fraction


def stage_encoders(profile: str, overrides: list[str]) -> dict:
    from . import io as mio
    from .encoders import cli
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)                                    # the CLI's own defaults, so the two never drift
    cli.run(parser.parse_args(["all", "--profile", profile, "--set", *overrides]))
    probe = paths.stage_dir(profile, "encoders") / "probe.json"
    return {k: {m: round(v[m], 4) for m in ("r2", "r_at_1")} for k, v in mio.load_json(probe).items()}


def stage_tables(profile: str, overrides: list[str]) -> dict:
    from .eval import tables
    results = paths.cache_root() / profile / "runs" / "results"
    if not results.is_dir() or not any(results.glob("*.json")):
        return {"built": [], "note": f"no evaluated runs in {results} yet: tables need the training stages"}
    out = paths.figures_dir(profile)
    summary = tables.regenerate_all(results, out)
    return {"built": summary["built"], "skipped": len(summary["skipped"]), "index": str(out / "tables.md")}


def stage_vae(profile: str, overrides: list[str]) -> dict:
    from . import experiments
    return experiments.stage_vae(profile, overrides)


def stage_evaluator(profile: str, overrides: list[str]) -> dict:
    from . import experiments
    return experiments.stage_evaluator(profile, overrides)


def stage_denoisers(profile: str, overrides: list[str]) -> dict:
    from . import experiments
    return experiments.stage_denoisers(profile, overrides)


def stage_extras(profile: str, overrides: list[str]) -> dict:
    from . import experiments
    return experiments.stage_extras(profile, overrides)


# run in this order (experiments.py owns the training / evaluation stages)
STAGES: dict[str, Callable[[str, list[str]], dict]] = {
    "data": stage_data,
    "render": stage_render,
    "clean": stage_clean,
    "encoders": stage_encoders,
    "vae": stage_vae,
    "evaluator": stage_evaluator,
    "denoisers": stage_denoisers,
    "extras": stage_extras,
    "tables": stage_tables,
}


def run_stages(profile: str, overrides: list[str] | None = None, only: list[str] | None = None) -> dict:
    overrides = list(overrides or [])
    C.load(profile, overrides)                      # fail fast on a bad profile or override
    unknown = set(only or []) - set(STAGES)
    if unknown:
        raise ValueError(f"unknown stage(s) {sorted(unknown)}; stages are: {', '.join(STAGES)}")
    log_path = paths.stage_dir(profile, "reproduce") / "stages.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    for name, fn in STAGES.items():
        if only and name not in only:
            continue
        print(f"[reproduce] stage {name} ({profile})", flush=True)
        t0 = time.perf_counter()
        summary = fn(profile, overrides) or {}
        seconds = time.perf_counter() - t0
        log[name] = {"seconds": round(seconds, 2), "overrides": overrides, "summary": summary}
        mio.save_json(log_path, log)
        print(f"[reproduce] stage {name} done in {seconds:.1f} s", flush=True)
    return log


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="config overrides")
    p.add_argument("--only", nargs="*", default=None, metavar="STAGE", help="run only these stages")


def run(args) -> int:
    run_stages(args.profile, args.set, args.only)
    return 0
