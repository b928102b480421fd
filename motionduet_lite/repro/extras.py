"""Extras: the parameter table (App. D.8) and the inference-time measurement (App. D.7), kinds "params" and
"inference" of the results folder (repro/tables.py)."""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

from .. import config as C
from .. import io as mio
from .. import paths
from ..encoders import store
from ..encoders.text import load_text_encoder
from ..models import parameter_table
from .bank import build_bank
from .common import threads
from .runs import find_run
from .training import train_or_load_evaluator, train_run, train_vae


def stage_extras(cfg: C.Config | str, overrides=None) -> dict:
    """Parameter counts per module (App. D.8) and inference time (App. D.7) of the ours_filtered pipeline."""
    cfg = C.resolve(cfg, overrides)
    profile = cfg.profile
    threads(max(1, cfg.exp.workers))
    vae, vae_folder, _ = train_vae(cfg, progress=False)
    bank = build_bank(cfg, vae, vae_folder, progress=False)
    run, _ = find_run(cfg, "ours_filtered")
    pipe, folder, video = train_run(cfg, run, vae, bank, progress=False)
    evaluator, _ = train_or_load_evaluator(cfg, progress=False)
    enc = store.load_encoder(paths.stage_dir(profile, "encoders") / run.encoder)
    text = load_text_encoder(cfg.text)
    modules = {"pretrainVisionTransformerEncoder": enc, "vae": pipe.vae, "denoiser": pipe.denoiser,
               "t2m_textencoder": evaluator.text_encoder, "t2m_moveencoder": evaluator.movement_encoder,
               "t2m_motionencoder": evaluator.motion_encoder}
    text_model = getattr(text, "model", None)
    if isinstance(text_model, torch.nn.Module):
        modules["text_encoder"] = text_model
    frozen = ("pretrainVisionTransformerEncoder", "text_encoder", "t2m_textencoder", "t2m_moveencoder",
              "t2m_motionencoder")
    rows = parameter_table(modules, frozen)
    out = paths.stage_dir(profile, "runs") / "results"
    mio.save_json(out / "params.json", {"kind": "params", "name": "params", "modules": rows,
                                        "setting": {"weights": str(folder)}})
    # inference: captions of the test set, batch 32, the pipeline's own DDIM steps, text + video, auto-guidance
    captions = bank.texts[:32]
    lengths = torch.full((len(captions),), 120)
    feats = bank.text_for(captions)
    vid_rows, vid = video
    v = vid[: len(captions), 0]
    pipe(feats, lengths, video=v, progress=False, return_joints=False)                  # warm-up
    times = []
    for r in range(3):
        t0 = time.perf_counter()
        pipe(feats, lengths, video=v, seed=r, progress=False, return_joints=False)
        times.append(time.perf_counter() - t0)
    s = float(np.median(times))
    info = {"kind": "inference", "name": "inference", "aits_s": s / len(captions),
            "poses_per_s": len(captions) * 120 / s, "gflops": None, "gmacs": None,
            "device": f"CPU, {torch.get_num_threads()} thread(s)",
            "setting": {"batch": len(captions), "frames": 120, "ddim_steps": cfg.diffusion.sample_steps,
                        "guidance": dataclasses.asdict(cfg.guidance), "runs_s": times,
                        "note": "text encoding excluded (features precomputed); VAE decode included"}}
    mio.save_json(out / "inference.json", info)
    return {"params": {r["module"]: r["params"] for r in rows if "." not in r["module"]},
            "aits_s": round(info["aits_s"], 4), "poses_per_s": round(info["poses_per_s"], 1)}
