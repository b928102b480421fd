"""The GPU path: the pipeline at the lite and paper sizes, and one training step of each model, on one device.

    python benchmarks/bench_gpu.py --device cuda                      # lite + paper sizes -> results/gpu/bench_gpu.json
    python benchmarks/bench_gpu.py --device cpu --profiles smoke --batch 2 --steps 2 --length 16 --out /tmp/b.json

For each profile: the pipeline (DUET fusion + auto-guidance, the paper's setting) is built at that profile's
sizes, moved with `.to(device)`, and timed from ready text / video features (the frozen encoders run once per
prompt and are left out, as in MLD's AITS) for the full call (DDIM + VAE decode) and for the denoising loop
alone; AITS = the best of `--repeats` batch times / batch size. Then one optimiser step (AdamW, after one
warm-up step) of every trained model: the VAE, the denoiser (L_MLD + DASH), the video encoder's masked
pretraining (VideoMAE) and the T2M evaluator's contrastive step, with their loss, time and peak memory.

The paper reports 0.092 s per sample on one A100 ("AITS"); the JSON puts the paper-size AITS beside it with the
device's name, so a reader sees what was compared. Random weights: speed does not depend on training.
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from motionduet_lite import config, io as mio  # noqa: E402
from motionduet_lite.diffusion import Diffusion  # noqa: E402
from motionduet_lite.losses import denoiser_training_step  # noqa: E402
from motionduet_lite.models import Denoiser, MotionVAE, vae_training_step  # noqa: E402
from motionduet_lite.pipeline import MotionDuetPipeline  # noqa: E402

PAPER_AITS_S = 0.092      # paper: average inference time per sample on one A100
PAPER_DEVICE = "NVIDIA A100"


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _peak_mb(device: torch.device) -> float | None:
    return torch.cuda.max_memory_allocated(device) / 2 ** 20 if device.type == "cuda" else None


def _reset_peak(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)


def time_pipeline(cfg, device, batch: int, steps: int, length: int, repeats: int) -> dict:
    """AITS of the full call and of the denoising loop alone, DUET + auto-guidance, from ready features."""
    torch.manual_seed(0)
    pipe = MotionDuetPipeline.from_config(cfg).to(device)
    c = cfg.denoiser
    g = torch.Generator().manual_seed(0)
    text = torch.randn(batch, c.text_dim, generator=g).to(device)
    video = torch.randn(batch, c.video_tokens, c.video_dim, generator=g).to(device)
    out = {}
    for what, decode in (("full", True), ("loop", False)):
        run = lambda: pipe(text, length, video=video, mode="auto", n_steps=steps, progress=False,  # noqa: E731
                           return_joints=False, decode=decode)
        _reset_peak(device)
        res = run()                                                           # warm-up (kernels, allocator)
        _sync(device)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = run()
            _sync(device)
            times.append(time.perf_counter() - t0)
        out[what] = {"aits_s": min(times) / batch, "batch_s": times, "peak_mb": _peak_mb(device)}
        if decode:
            out["finite"] = bool(torch.isfinite(res.features).all())
    out["params"] = sum(p.numel() for m in (pipe.vae, pipe.denoiser) for p in m.parameters())
    return out


def _train_step(model: torch.nn.Module, loss_fn, device) -> dict:
    """Two AdamW steps (the first warms up); the second's time, loss and peak memory."""
    model.train()
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-4)
    rec = {}
    for k in range(2):
        _reset_peak(device)
        _sync(device)
        t0 = time.perf_counter()
        loss = loss_fn()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        _sync(device)
        rec = {"loss": float(loss.detach()), "step_s": time.perf_counter() - t0, "peak_mb": _peak_mb(device)}
    rec["finite"] = bool(torch.isfinite(torch.tensor(rec["loss"])))
    rec["params"] = sum(p.numel() for p in model.parameters())
    return rec


def training_steps(cfg, device, batch: int, length: int) -> dict:
    """One optimiser step of every trained model at the profile's sizes (random data of the right shapes)."""
    from motionduet_lite.encoders.masking import tube_mask
    from motionduet_lite.encoders.pretrain import build_mae
    from motionduet_lite.eval.evaluator import T2MEvaluator, contrastive_loss

    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    out = {}
    vae = MotionVAE(cfg.vae).to(device)
    motion = torch.randn(batch, length, 263, generator=g).to(device)
    lengths = torch.full((batch,), length, dtype=torch.long).to(device)
    out["vae"] = _train_step(vae, lambda: vae_training_step(vae, {"motion": motion, "lengths": lengths})["loss"],
                             device)
    c = cfg.denoiser
    den = Denoiser(c, vae.latent_shape).to(device)
    diffusion = Diffusion(cfg.diffusion)
    d_batch = {"latent": torch.randn(batch, *vae.latent_shape, generator=g).to(device),
               "text": torch.randn(batch, c.text_dim, generator=g).to(device),
               "video": torch.randn(batch, c.video_tokens, c.video_dim, generator=g).to(device)}
    out["denoiser"] = _train_step(den, lambda: denoiser_training_step(den, diffusion, d_batch)["loss"], device)
    v = cfg.video
    mae = build_mae(v).to(device)
    pixels = torch.randn(batch, v.num_frames, 3, v.image_size, v.image_size, generator=g).to(device)
    mask = tube_mask(batch, mae.encoder.grid, v.mask_ratio, torch.Generator().manual_seed(2)).to(device)
    out["video_encoder_pretrain"] = _train_step(mae, lambda: mae.loss(pixels, mask), device)
    e = cfg.eval
    ev = T2MEvaluator(e).to(device)
    L = e.max_text_len + 2
    words = torch.randn(batch, L, e.word_dim, generator=g).to(device)
    pos = torch.zeros(batch, L, e.pos_dim).to(device)
    pos[..., 0] = 1
    cap = torch.full((batch,), L, dtype=torch.long)
    m_len = max(e.unit_length, length // e.unit_length * e.unit_length)
    mot = torch.randn(batch, m_len, e.dim_pose, generator=g).to(device)

    def ev_loss():
        t_emb, m_emb = ev(words, pos, cap, mot, torch.full((batch,), m_len, dtype=torch.long))
        return contrastive_loss(t_emb, m_emb, e.margin, shift=1)["loss"]

    out["evaluator"] = _train_step(ev, ev_loss, device)
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--profiles", nargs="+", default=["lite", "paper"], choices=config.PROFILE_NAMES)
    ap.add_argument("--batch", type=int, default=32, help="samples per pipeline call")
    ap.add_argument("--train-batch", type=int, default=32, help="batch of each training step")
    ap.add_argument("--steps", type=int, default=50, help="DDIM steps (MLD / the paper: 50)")
    ap.add_argument("--length", type=int, default=196, help="frames per motion (HumanML3D max 196)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-train", action="store_true", help="time the pipeline only")
    ap.add_argument("--out", default=str(REPO / "results" / "gpu" / "bench_gpu.json"))
    args = ap.parse_args(argv)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("bench_gpu: --device cuda, but torch sees no CUDA device here (use --device cpu to "
                         "exercise the code path)")
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else f"CPU ({platform.processor() or 'cpu'})"
    result = {"device": str(device), "device_name": name, "torch": torch.__version__,
              "args": {k: v for k, v in vars(args).items() if k != "out"},
              "paper": {"aits_s": PAPER_AITS_S, "device": PAPER_DEVICE}, "profiles": {}}
    for profile in args.profiles:
        cfg = config.load(profile)
        entry = {"pipeline": time_pipeline(cfg, device, args.batch, args.steps, args.length, args.repeats)}
        if not args.no_train:
            entry["train_step"] = training_steps(cfg, device, args.train_batch, args.length)
        result["profiles"][profile] = entry
        a = entry["pipeline"]["full"]["aits_s"]
        print(f"{profile:6s} pipeline AITS {a * 1e3:8.2f} ms/sample (full), "
              f"{entry['pipeline']['loop']['aits_s'] * 1e3:8.2f} ms (loop) on {name}")
        for model, r in entry.get("train_step", {}).items():
            print(f"       train step {model:24s} {r['step_s'] * 1e3:9.1f} ms, loss {r['loss']:.4f}")
    if "paper" in result["profiles"]:
        a = result["profiles"]["paper"]["pipeline"]["full"]["aits_s"]
        result["paper_size_vs_paper"] = {"aits_s": a, "paper_aits_s": PAPER_AITS_S, "ratio": a / PAPER_AITS_S,
                                         "same_device_class": "A100" in name}
        print(f"paper sizes: {a:.4f} s/sample on {name} vs the paper's {PAPER_AITS_S} s on an A100 "
              f"({a / PAPER_AITS_S:.2f}x)")
    mio.save_json(args.out, result)
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
