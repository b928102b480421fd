"""Encoder benchmarks: training throughput per stage, feature-extraction time and peak memory, text throughput.

    python benchmarks/bench_encoders.py                 lite sizes (64 px, 16 frames), a few steps each
    python benchmarks/bench_encoders.py --profile smoke
    python benchmarks/bench_encoders.py --threads 1

Baselines measured in the same process: masked pretraining vs a full-token (unmasked) step of the same encoder;
feature extraction of a clip's 4 views in one batch vs one view at a time; cached vs fresh text encoding.
The lite time estimate multiplies the measured steps/s by the configured step counts.
"""
from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from motionduet_lite import config  # noqa: E402
from motionduet_lite.encoders import cache  # noqa: E402
from motionduet_lite.encoders.data import VideoSet  # noqa: E402
from motionduet_lite.encoders.distill import Distiller  # noqa: E402
from motionduet_lite.encoders.finetune import MotionRegressor  # noqa: E402
from motionduet_lite.encoders.masking import tube_mask  # noqa: E402
from motionduet_lite.encoders.pretrain import build_mae  # noqa: E402
from motionduet_lite.encoders.text import load_text_encoder  # noqa: E402
from motionduet_lite.encoders.video import VideoViT, n_params, preprocess  # noqa: E402


def timed(fn, n: int, warmup: int = 1) -> float:
    """Seconds per call of fn (after warm-up)."""
    for _ in range(warmup):
        fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def step_fn(model, loss_fn):
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)

    def step():
        loss = loss_fn()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return step


def maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="lite")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--steps", type=int, default=4)
    ap.add_argument("--clips", type=int, default=4000, help="clips in the set the estimates are for")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    c = config.load(args.profile).video
    B, n = c.batch_size, args.steps
    print(f"profile {args.profile}: {c.image_size}px x {c.num_frames} frames, batch {B}, "
          f"torch threads {torch.get_num_threads()}")
    x = preprocess(np.random.default_rng(0).integers(0, 256, (B, c.num_frames, c.image_size, c.image_size, 3),
                                                     dtype=np.uint8))
    mae = build_mae(c)
    teacher = mae.encoder
    print(f"teacher {n_params(teacher) / 1e6:.2f} M params, grid {teacher.grid} = {teacher.num_patches} tokens; "
          f"decoder {n_params(mae) / 1e6 - n_params(teacher) / 1e6:.2f} M")
    # Feature extraction first (so the peak-memory delta is its own): the real job, disk writes included.
    n_clips = 24
    vids = np.random.default_rng(1).integers(0, 256, (n_clips, 4, c.num_frames, c.image_size, c.image_size, 3),
                                             dtype=np.uint8)
    vs = VideoSet(vids)
    student = VideoViT.from_config(c, student=True)
    for name, enc in (("teacher", teacher.eval()), ("student", student.eval())):
        rss0 = maxrss_mb()
        with tempfile.TemporaryDirectory() as tmp:
            r = cache.build_features(enc, vs, tmp, "bench", progress=False)
        per_clip = r["seconds"] / n_clips
        with torch.no_grad():
            one = timed(lambda: [enc.encode(preprocess(vids[0][v:v + 1])) for v in range(4)], 3)
        print(f"features {name}: {per_clip * 1e3:.1f} ms per clip (4 views) -> {args.clips} clips in "
              f"{per_clip * args.clips / 60:.1f} min; peak RSS {maxrss_mb():.0f} MB (+{maxrss_mb() - rss0:.0f}); "
              f"batched-views speed-up vs one view at a time {one / per_clip:.2f}x")

    mask = tube_mask(B, teacher.grid, c.mask_ratio)
    t_mae = timed(step_fn(mae, lambda: mae.loss(x, mask)), n)
    reg = MotionRegressor(teacher, 263)
    y = torch.randn(B, teacher.grid[0], 263)
    t_full = timed(step_fn(reg, lambda: F.mse_loss(reg(x), y)), n)
    dis = Distiller(student, teacher)
    t_dis = timed(step_fn(dis, lambda: dis.loss(x)), n)
    sreg = MotionRegressor(student, 263)
    t_sft = timed(step_fn(sreg, lambda: F.mse_loss(sreg(x), y)), n)
    print(f"student {n_params(student) / 1e6:.2f} M params")
    rows = [("pretrain (masked MAE)", t_mae, c.pretrain_steps), ("finetune teacher", t_full, c.finetune_steps),
            ("distill student", t_dis, c.distill_steps), ("finetune student", t_sft, c.student_finetune_steps)]
    total = 0.0
    for name, t, steps in rows:
        total += t * steps
        print(f"  {name:24s} {B / t:7.1f} clips/s  {1 / t:6.2f} steps/s  x {steps} steps = {t * steps / 60:5.1f} min")
    print(f"  estimated lite training total: {total / 60:.1f} min")
    print(f"  ratio masked-pretrain / full-token step speed: {t_full / t_mae:.2f}x")

    # Text encoder throughput.
    caps = [f"a person walks forward {i} steps then turns {'left' if i % 2 else 'right'} and waves" for i in range(512)]
    te = load_text_encoder(config.load(args.profile).text)
    t0 = time.perf_counter()
    te.encode(caps)
    fresh = time.perf_counter() - t0
    t0 = time.perf_counter()
    te.encode(caps)
    cached = time.perf_counter() - t0
    print(f"text {te.name}: {len(caps) / fresh:.0f} captions/s fresh, {len(caps) / cached:.0f} captions/s cached "
          f"({fresh / cached:.0f}x)")


if __name__ == "__main__":
    main()
