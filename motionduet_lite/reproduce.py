"""`motionduet-lite reproduce`: run every stage of the pipeline in order, skipping what is cached.

    motionduet-lite reproduce --profile lite                 # everything (resumes where it stopped)
    motionduet-lite reproduce --profile smoke --only data render
    motionduet-lite reproduce --profile lite --set data.root=/path/to/HumanML3D

Each stage is a function `(cfg) -> dict` in the module that owns the work; it decides itself what is already
done (caches are keyed by config) and returns a small summary. Stage wall times go to
<cache>/<profile>/reproduce/stages.json, so the cost of a lite run is measured, not guessed.
"""
from __future__ import annotations

import argparse
import importlib
import time

from . import config as C
from . import io as mio
from . import paths

# (stage, module, function): run in this order
STAGES: list[tuple[str, str, str]] = [
    ("data", "motionduet_lite.synth", "stage"),
]


def run_stages(cfg: C.Config, only: list[str] | None = None) -> dict:
    names = [s for s, _, _ in STAGES]
    unknown = set(only or []) - set(names)
    if unknown:
        raise ValueError(f"unknown stage(s) {sorted(unknown)}; stages are: {', '.join(names)}")
    log_path = paths.stage_dir(cfg.profile, "reproduce") / "stages.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    for name, module, fn in STAGES:
        if only and name not in only:
            continue
        print(f"[reproduce] stage {name} ({cfg.profile})", flush=True)
        t0 = time.perf_counter()
        summary = getattr(importlib.import_module(module), fn)(cfg) or {}
        seconds = time.perf_counter() - t0
        log[name] = {"seconds": round(seconds, 2), "summary": summary, "config_hash": mio.config_hash(cfg)}
        mio.save_json(log_path, log)
        print(f"[reproduce] stage {name} done in {seconds:.1f} s: {summary}", flush=True)
    return log


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="config overrides")
    p.add_argument("--only", nargs="*", default=None, metavar="STAGE", help="run only these stages")


def run(args) -> int:
    cfg = C.load(args.profile, args.set)
    run_stages(cfg, args.only)
    return 0
