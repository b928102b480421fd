"""Time per stage of a reproduction: what the last run measured, and per-step costs measured now.

    python benchmarks/bench_reproduce.py [--profile lite]            # report <cache>/<profile>/reproduce/stages.json
    python benchmarks/bench_reproduce.py --measure [--threads 1]     # also time one step of each training stage

The report reads the wall times `motionduet-lite reproduce` logs per stage and the per-run train / evaluation
seconds of the denoiser grid (<cache>/<profile>/runs/grid_log.json), so the 4-hour lite budget is checked
against a real run. --measure times, in this process: a VAE step on a batch padded to 196 frames (T2M's loader)
as the baseline, a VAE step on a length bucket (experiments.LengthBuckets), a denoiser step, an evaluator
step, and DDIM sampling of one R-precision batch, and projects the stage sizes of the profile from them.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from motionduet_lite import config, paths


def report(profile: str) -> None:
    log_path = paths.cache_root() / profile / "reproduce" / "stages.json"
    if not log_path.is_file():
        print(f"no stage log at {log_path}: run `motionduet-lite reproduce --profile {profile}` first")
        return
    log = json.loads(log_path.read_text())
    total = sum(v["seconds"] for v in log.values())
    print(f"stage wall times ({profile}, {log_path}):")
    for name, v in log.items():
        print(f"  {name:10s} {v['seconds'] / 60:7.1f} min  ({v['seconds'] / max(total, 1e-9):5.1%})")
    print(f"  {'total':10s} {total / 60:7.1f} min  (budget: 240 min on 2 cores)")
    runs = paths.cache_root() / profile / "runs"
    # training time recorded inside the checkpoints (true even when the stage log shows a cached rerun)
    for f in sorted(runs.glob("vae/*/ckpt/state.json")):
        st = json.loads(f.read_text())
        print(f"VAE checkpoint {f.parent.parent.name}: {st['step']} steps trained in {st['history']['seconds'] / 60:.1f} min")
    for f in sorted(runs.glob("evaluator/*/evaluator.json")):
        ev = json.loads(f.read_text())
        if "seconds" in ev:
            print(f"evaluator {f.parent.name}: trained in {ev['seconds'] / 60:.1f} min")
    # the denoiser grid: training seconds from each run's checkpoint, evaluation seconds from the grid log (result
    # files hold no timings, so that a sharded run merges to the same bytes)
    train_s = {}
    for f in sorted((runs / "results").glob("*.json")):
        st = json.loads(f.read_text()).get("setting", {})
        if "weights" in st and (Path(st["weights"]) / "ckpt" / "state.json").is_file():
            train_s[st["weights"]] = json.loads((Path(st["weights"]) / "ckpt" / "state.json").read_text())["history"]["seconds"]
    grid_log = runs / "grid_log.json"
    log_runs = json.loads(grid_log.read_text()) if grid_log.is_file() else {}
    eval_s = sum(float(v.get("eval_s") or 0.0) for v in log_runs.values() if isinstance(v, dict))
    if train_s:
        tr = sorted(train_s.values())
        print(f"denoiser grid: {len(tr)} trained runs, {sum(tr) / 60:.1f} core-min of training (median "
              f"{tr[len(tr) // 2]:.0f} s a run), {eval_s / 60:.1f} core-min generating for the protocol")


def timed(fn, repeats: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats


def measure(profile: str, repeats: int) -> None:
    from motionduet_lite.diffusion import Diffusion
    from motionduet_lite.eval.evaluator import T2MEvaluator, contrastive_loss
    from motionduet_lite.losses import denoiser_training_step
    from motionduet_lite.models import Denoiser, MotionVAE, vae_training_step
    from motionduet_lite.pipeline import MotionDuetPipeline

    cfg = config.load(profile)
    g = torch.Generator().manual_seed(0)
    vae = MotionVAE(cfg.vae)
    opt = torch.optim.AdamW(vae.parameters(), 1e-4)
    B = cfg.vae.batch_size

    def vae_step(T, lengths):
        def f():
            out = vae_training_step(vae, {"motion": torch.randn(B, T, 263, generator=g), "lengths": lengths})
            opt.zero_grad()
            out["loss"].backward()
            opt.step()
        return f

    padded = timed(vae_step(196, torch.randint(40, 197, (B,), generator=g)), repeats)
    bucket = timed(vae_step(112, torch.full((B,), 112)), repeats)      # 112: about the lite mean length
    den_cfg = cfg.denoiser
    den = Denoiser(den_cfg, vae.latent_shape)
    dopt = torch.optim.AdamW(den.parameters(), 1e-4)
    diff = Diffusion(cfg.diffusion)
    Bd = den_cfg.batch_size
    batch = {"latent": torch.randn(Bd, *vae.latent_shape, generator=g), "text": torch.randn(Bd, den_cfg.text_dim, generator=g),
             "video": torch.randn(Bd, den_cfg.video_tokens, den_cfg.video_dim, generator=g)}

    def den_step():
        out = denoiser_training_step(den, diff, batch, g)
        dopt.zero_grad()
        out["loss"].backward()
        dopt.step()

    d = timed(den_step, repeats * 5)
    ev = T2MEvaluator(cfg.eval)
    eopt = torch.optim.Adam(ev.parameters(), 1e-4)
    Be = cfg.eval.batch_size
    we, pos = torch.randn(Be, 22, cfg.eval.word_dim, generator=g), torch.zeros(Be, 22, 15)

    def ev_step():
        te, me = ev(we, pos, torch.full((Be,), 22), torch.randn(Be, 196, 263, generator=g), torch.full((Be,), 196))
        loss = contrastive_loss(te, me, cfg.eval.margin)["loss"]
        eopt.zero_grad()
        loss.backward()
        eopt.step()

    e = timed(ev_step, repeats)
    pipe = MotionDuetPipeline(vae, den, cfg.diffusion, cfg.guidance, cfg.text)
    R = cfg.eval.r_precision_batch
    text, video = torch.randn(R, den_cfg.text_dim, generator=g), batch["video"][:1].expand(R, -1, -1)
    s = timed(lambda: pipe(text, torch.full((R,), 112), video=video, n_steps=cfg.exp.sample_steps, progress=False,
                           return_joints=False), repeats)
    print(f"\nper-step costs ({profile}, {torch.get_num_threads()} thread(s)); baseline = VAE step padded to 196 frames")
    print(f"  VAE step, padded to 196      {padded:8.3f} s   1.00x")
    print(f"  VAE step, length bucket 112  {bucket:8.3f} s   {bucket / padded:.2f}x")
    print(f"  denoiser step (batch {Bd})    {d:8.3f} s   {d / padded:.3f}x")
    print(f"  evaluator step (batch {Be})   {e:8.3f} s   {e / padded:.2f}x")
    print(f"  sampling {R} motions, DDIM {cfg.exp.sample_steps}, auto-guidance {s:8.3f} s   {s / padded:.2f}x")
    n_runs = 27
    print(f"projection: VAE {cfg.vae.steps * bucket / 60:.0f} min, evaluator "
          f"{cfg.eval.steps * e / 60:.0f} min (+ movement pretraining), denoiser grid {n_runs} x {den_cfg.steps} steps = "
          f"{n_runs * den_cfg.steps * d / 60:.0f} core-min")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="lite", choices=config.PROFILE_NAMES)
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    report(args.profile)
    if args.measure:
        measure(args.profile, args.repeats)


if __name__ == "__main__":
    main()
