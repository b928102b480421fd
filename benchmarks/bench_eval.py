"""Evaluator throughput: forward passes (what every metric row costs) and training steps (the evaluator stage).

    python benchmarks/bench_eval.py [--profile lite] [--threads 1] [--repeats 3] [--set eval.motion_hidden=256]

Baseline = no-grad forward of a batch of 32 full-length (196-frame) motions and 22-token captions, measured in
this process; the other lines are ratios against it, plus the per-part split and what that means for the
profile's stage sizes.
"""
from __future__ import annotations

import argparse
import time

import torch

from motionduet_lite import config
from motionduet_lite.eval.evaluator import T2MEvaluator, contrastive_loss


def batch(cfg, B: int, T: int = 196, L: int = 22):
    g = torch.Generator().manual_seed(0)
    return (torch.randn(B, L, cfg.word_dim, generator=g), torch.eye(15)[torch.randint(0, 15, (B, L), generator=g)],
            torch.randint(5, L + 1, (B,), generator=g), torch.randn(B, T, 263, generator=g),
            torch.randint(40, T + 1, (B,), generator=g))


def timed(fn, repeats: int) -> float:
    fn()                                                   # warm-up
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="lite")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. eval.motion_hidden=256")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = config.load(args.profile, args.set).eval
    model = T2MEvaluator(cfg)
    print(f"profile {args.profile}, {args.threads} thread(s), parameters {model.parameter_counts()}")
    model.eval()
    w, p, cl, x, ml = batch(cfg, 32)

    def fwd():
        with torch.no_grad():
            model(w, p, cl, x, ml)

    base = timed(fwd, args.repeats)
    print(f"baseline  forward, batch 32:           {base * 1e3:8.1f} ms  ({32 / base:7.1f} samples/s)")
    with torch.no_grad():
        t_text = timed(lambda: model.embed_text(w, p, cl), args.repeats)
        t_mov = timed(lambda: model.movement_encoder(x[..., :-4]), args.repeats)
    print(f"  text encoder share                  {t_text / base:8.2f}")
    print(f"  movement encoder share              {t_mov / base:8.2f}")
    print(f"  motion encoder share (rest)         {1 - (t_text + t_mov) / base:8.2f}")
    w4, p4, cl4, x4, ml4 = batch(cfg, 128)

    def fwd128():
        with torch.no_grad():
            model(w4, p4, cl4, x4, ml4)

    t128 = timed(fwd128, max(1, args.repeats // 2))
    print(f"forward, batch 128 (per sample)       {t128 / 4 / base:8.2f} x baseline per sample")
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    wb, pb, clb, xb, mlb = batch(cfg, cfg.batch_size)

    def step():
        t, m = model(wb, pb, clb, xb, mlb)
        loss = contrastive_loss(t, m, cfg.margin)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()

    t_step = timed(step, args.repeats)
    print(f"train step, batch {cfg.batch_size} (fwd+bwd+Adam)   {t_step / base:8.2f} x baseline ({t_step:.2f} s)")
    print(f"=> evaluator training, {cfg.steps} steps:      ~{cfg.steps * t_step / 60:.1f} min (plus movement pretraining)")
    n_test = 576
    per_rep = (2 + 1) * n_test / 32 * base + cfg.mm_texts * cfg.mm_repeats / 32 * base
    print(f"=> evaluator cost of one row x {cfg.replications} replications on {n_test} test clips: "
          f"~{cfg.replications * per_rep:.0f} s (generation not included)")


if __name__ == "__main__":
    main()
