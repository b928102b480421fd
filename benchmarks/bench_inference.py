"""Average inference time per sample (AITS): MLD baseline vs DUET vs DUET + auto-guidance vs DUET + CFG.

    python benchmarks/bench_inference.py                 # lite sizes, batch 32, DDIM 50, CPU
    python benchmarks/bench_inference.py --profile smoke --repeats 1

All four are timed in this one process, interleaved, and reported as ratios (goals:
DUET <= 1.2x the baseline, auto-guidance <= 1.05x CFG). Times cover the latent DDIM loop and the VAE decode,
from ready text / video features (the frozen encoders run once per prompt and are left out, as in MLD's AITS).
Then the parameter table (module, component, parameters) like the paper's App. Tab. D.8.
"""
from __future__ import annotations

import argparse
import time

import torch

from motionduet_lite import config
from motionduet_lite.models import Denoiser, MotionVAE, format_parameter_table, parameter_table
from motionduet_lite.pipeline import MotionDuetPipeline

SETTINGS = [  # (label, fusion, guidance mode)
    ("baseline (MLD, no video path)", "none", "none"),
    ("DUET", "duet", "none"),
    ("DUET + auto-guidance", "duet", "auto"),
    ("DUET + CFG", "duet", "cfg"),
]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="lite")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--length", type=int, default=196, help="frames per motion (HumanML3D max 196)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    pipes = {}
    for label, fusion, mode in SETTINGS:
        cfg = config.load(args.profile, {"denoiser": {"fusion": fusion}, "guidance": {"mode": mode}})
        pipes[label] = MotionDuetPipeline.from_config(cfg)
    c = config.load(args.profile).denoiser
    text = torch.randn(args.batch, c.text_dim)
    video = torch.randn(args.batch, c.video_tokens, c.video_dim)
    results, ratios = {}, {}
    for what, decode in (("full (DDIM + VAE decode)", True), ("denoising loop only", False)):
        times = {label: [] for label, _, _ in SETTINGS}
        run = lambda label, fusion, mode: pipes[label](text, args.length, video=None if fusion == "none" else video,
                                                       mode=mode, n_steps=args.steps, progress=False,
                                                       return_joints=False, decode=decode)
        for label, fusion, mode in SETTINGS:          # warm-up
            run(label, fusion, mode)
        for _ in range(args.repeats):                 # interleaved, so drift on a shared CPU hits all alike
            for label, fusion, mode in SETTINGS:
                t0 = time.perf_counter()
                run(label, fusion, mode)
                times[label].append((time.perf_counter() - t0) / args.batch)
        aits = {label: min(ts) for label, ts in times.items()}        # best of N: least disturbed by other jobs
        base, duet, auto, cfg_t = (aits[s[0]] for s in SETTINGS)
        print(f"AITS [{what}], profile {args.profile}, batch {args.batch}, DDIM {args.steps}, {args.length} frames, "
              f"CPU {args.threads} thread(s), best of {args.repeats}")
        for label, t in aits.items():
            print(f"  {label:32s} {t * 1e3:8.2f} ms/sample  ({t / base:.3f}x baseline)")
        r = {"duet_over_baseline": duet / base, "auto_over_cfg": auto / cfg_t}
        print(f"  DUET / baseline          = {r['duet_over_baseline']:.3f}  (goal <= 1.2: "
              f"{'met' if r['duet_over_baseline'] <= 1.2 else 'NOT met'})")
        print(f"  auto-guidance / CFG      = {r['auto_over_cfg']:.3f}  (goal <= 1.05: "
              f"{'met' if r['auto_over_cfg'] <= 1.05 else 'NOT met'})\n")
        results[what], ratios[what] = aits, r
    duet_pipe, base_pipe = pipes["DUET"], pipes[SETTINGS[0][0]]
    rows = parameter_table({"vae": duet_pipe.vae, "denoiser": duet_pipe.denoiser,
                            "denoiser (baseline)": base_pipe.denoiser})
    print(f"\nParameters, profile {args.profile} (text and video encoders: see encoders/)")
    print(format_parameter_table(rows))
    paper = config.load("paper")                              # sizes only, no run: compare with App. Tab. D.7
    vae_p = MotionVAE(paper.vae)
    rows_paper = parameter_table({"vae": vae_p, "denoiser": Denoiser(paper.denoiser, vae_p.latent_shape)})
    print("\nParameters at the paper profile's sizes (paper App. Tab. D.7: vae MldVae 18.8 M, denoiser MldDenoiser 21.6 M)")
    print(format_parameter_table(rows_paper))
    return {"aits_s": results, "ratios": ratios, "params": rows, "params_paper": rows_paper}


if __name__ == "__main__":
    main()
