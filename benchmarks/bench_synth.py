"""Benchmark: building the lite dataset (2,000 base motions + mirrors) must take at most 2 minutes on 2 cores.

    python benchmarks/bench_synth.py                 # lite build with 2 workers, then its statistics
    python benchmarks/bench_synth.py --n-base 300    # a quicker look
    python benchmarks/bench_synth.py --keep DIR      # keep the built folder

Baseline, measured in the same process: one worker on the first 5 % of the clips, extrapolated to all of them.
Printed: wall time, clips per second, speed-up over the baseline, ratio to the 120 s budget, dataset stats.
The machine may be shared: CPU seconds (this process + its worker processes) are printed too, and
cpu_s / min(workers, cores) is what the build takes on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from motionduet_lite import config  # noqa: E402
from motionduet_lite.synth import build_dataset  # noqa: E402
from motionduet_lite.synth.stats import dataset_stats, format_stats  # noqa: E402

BUDGET_S = 120.0


def _cpu() -> float:
    """CPU seconds of this process and of its finished child processes (the pool's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-base", type=int, default=None, help="base motions (default: the lite profile's)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", default=None, help="build into this (empty or missing) folder and keep it")
    ap.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cfg = config.load("lite", [f"data.n_base={args.n_base}"] if args.n_base else None)
    n = cfg.data.n_base
    work = Path(tempfile.mkdtemp(prefix="bench_synth_"))
    try:
        n_small = max(n // 20, 10)
        small = config.load("lite", [f"data.n_base={n_small}"]).data
        t0 = time.perf_counter()
        build_dataset(small, work / "baseline", workers=1, progress=False)
        base_s = (time.perf_counter() - t0) * n / n_small
        out = Path(args.keep) if args.keep else work / "lite"
        t0, c0 = time.perf_counter(), _cpu()
        build_dataset(cfg.data, out, workers=args.workers, progress=True)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        stats = dataset_stats(out, plausibility_sample=300)
        res = {"n_base": n, "clips": stats["clips"], "workers": args.workers, "cpu_count": os.cpu_count(),
               "wall_s": round(wall, 2), "clips_per_s": round(stats["clips"] / wall, 1),
               "baseline_1_worker_extrapolated_s": round(base_s, 2), "speedup_vs_baseline": round(base_s / wall, 2),
               "ratio_to_budget": round(wall / BUDGET_S, 3), "within_budget": wall <= BUDGET_S,
               "cpu_s": round(cpu, 2), "idle_machine_estimate_s": round(cpu / min(args.workers, os.cpu_count() or 1), 2),
               "load_average_1min": round(os.getloadavg()[0], 2)}
        print(json.dumps(res, indent=1))
        print(format_stats(stats))
        if args.json:
            Path(args.json).write_text(json.dumps({"timing": res, "stats": stats}, indent=1))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
