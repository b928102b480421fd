"""Achieved FLOP rate of a VAE training step against this machine's matmul rate, fp32 and bf16 autocast.

    python benchmarks/bench_vae_flops.py [--profile lite] [--threads 1] [--batch 32] [--length 120] [--reps 5]
                                         [--out results/lite/vae_flops.json]

FLOPs of one step (forward + backward, the optimiser's few element-wise ops left out) are counted with
torch.utils.flop_counter.FlopCounterMode, which counts matmuls, linear layers and attention. The step is the
one reproduce trains (models.vae.vae_training_step, the profile's VAE config: KL, joint term, precision),
on a batch of `--batch` clips padded to `--length` frames (length-bucketed lite batches are about uniform).
The matmul rate is a square `--matmul` x `--matmul` product timed in the same process with the same threads.
Timings alternate fp32 and bf16 repetitions so both see the same machine load; the medians are reported, in
wall-clock seconds and in CPU seconds of this process (on a shared machine the CPU-second rates are the ones to
compare: with --threads 1 they are the rates of one core while this process runs on it).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def cpu_flags() -> dict:
    """The CPU features that decide whether bf16 can be fast (Linux /proc/cpuinfo; empty elsewhere): AMX tiles
    (amx_bf16) run bf16 matmuls many times faster than fp32, AVX-512 BF16 somewhat faster; without either,
    PyTorch converts bf16 in software and bf16 is slower than fp32."""
    try:
        flags = set(Path("/proc/cpuinfo").read_text().split("flags")[1].split("\n")[0].split())
    except (OSError, IndexError):
        return {}
    model = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                  if ln.startswith("model name")), "")
    return {"model": model, **{f: f in flags for f in ("amx_bf16", "amx_tile", "avx512_bf16", "avx512f")}}


def matmul_rate(n: int, dtype, reps: int) -> tuple[float, float]:
    """FLOP per wall second and per CPU second of an n x n matmul (2 n^3 FLOPs), medians of `reps` timings."""
    import torch
    a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
    a @ b                                                               # warm-up (AMX tile setup, allocations)
    wall, cpu = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        a @ b
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return 2 * n ** 3 / statistics.median(wall), 2 * n ** 3 / statistics.median(cpu)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="lite")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--batch", type=int, default=0, help="clips per step (0 = the profile's vae.batch_size)")
    p.add_argument("--length", type=int, default=120, help="padded frames per clip")
    p.add_argument("--reps", type=int, default=5, help="timed steps per precision")
    p.add_argument("--matmul", type=int, default=2048)
    p.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. vae.d_model=256")
    p.add_argument("--out", default="")
    a = p.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", str(a.threads))
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from motionduet_lite import config as C
    from motionduet_lite.models import MotionVAE, vae_training_step

    torch.set_num_threads(a.threads)
    cfg = C.load(a.profile, a.set)
    B = a.batch or cfg.vae.batch_size
    g = torch.Generator().manual_seed(0)
    x = 0.5 * torch.randn(B, a.length, 263, generator=g)
    lengths = torch.full((B,), a.length)
    lengths[::3] = max(1, a.length - 8)                                # a little padding, as in a bucketed batch
    batch = {"motion": x, "lengths": lengths}

    models, opts = {}, {}
    for prec in ("fp32", "bf16"):
        torch.manual_seed(0)
        vcfg = dataclasses.replace(cfg.vae, precision=prec)
        vae = MotionVAE(vcfg).set_feature_stats(torch.zeros(263), torch.ones(263)).train()
        models[prec], opts[prec] = vae, torch.optim.AdamW(vae.parameters(), lr=1e-4)

    def step(prec: str) -> tuple[float, float]:
        vae, opt = models[prec], opts[prec]
        t0, c0 = time.perf_counter(), time.process_time()
        out = vae_training_step(vae, batch, torch.Generator().manual_seed(1))
        opt.zero_grad(set_to_none=True)
        out["loss"].backward()
        opt.step()
        return time.perf_counter() - t0, time.process_time() - c0

    with FlopCounterMode(display=False) as fc:
        out = vae_training_step(models["fp32"], batch, torch.Generator().manual_seed(1))
        out["loss"].backward()
    flops = fc.get_total_flops()
    models["fp32"].zero_grad(set_to_none=True)

    step("fp32"), step("bf16")                                         # warm-up
    times = {"fp32": [], "bf16": []}
    for _ in range(a.reps):
        for prec in ("fp32", "bf16"):
            times[prec].append(step(prec))
    mm = {"fp32": matmul_rate(a.matmul, torch.float32, 5), "bf16": matmul_rate(a.matmul, torch.bfloat16, 5)}
    res = {"profile": a.profile, "overrides": a.set, "threads": a.threads, "batch": B, "length": a.length,
           "vae": dataclasses.asdict(cfg.vae), "flops_per_step": int(flops),
           "machine": {"processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                       "load_avg_1min": os.getloadavg()[0], "cpu_flags": cpu_flags()},
           "matmul_size": a.matmul}
    for prec in ("fp32", "bf16"):
        s = statistics.median(t[0] for t in times[prec])
        c = statistics.median(t[1] for t in times[prec])
        res[prec] = {"seconds_per_step": s, "cpu_seconds_per_step": c,
                     "achieved_gflops": flops / s / 1e9, "achieved_gflops_per_cpu_second": flops / c / 1e9,
                     "matmul_gflops": mm[prec][0] / 1e9, "matmul_gflops_per_cpu_second": mm[prec][1] / 1e9,
                     "share_of_matmul_rate": (flops / c) / mm[prec][1],
                     "step_times_wall_cpu": times[prec]}
    res["bf16_speedup"] = res["fp32"]["seconds_per_step"] / res["bf16"]["seconds_per_step"]
    res["bf16_speedup_cpu"] = res["fp32"]["cpu_seconds_per_step"] / res["bf16"]["cpu_seconds_per_step"]
    text = json.dumps(res, indent=1)
    print(text)
    if a.out:
        from motionduet_lite.io import save_json
        save_json(REPO / a.out if not Path(a.out).is_absolute() else Path(a.out), res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
