"""Probe a trained lite pipeline: how much weaker each auto-guidance weak model is, and what DASH reads held out.

    motionduet-lite study probe [--weights weights/lite/ours_filtered] [--out results/lite/probe_guidance_dash.json]

On the shipped test clips (weights/lite/test_clips.safetensors: 12 whole-clip test items, 4 camera views each,
their captions and true joints), for the pipeline's denoiser:
  guidance  prediction_gap = mean ||pred_strong - pred_weak|| / ||pred_strong|| for every perturbation
            (dropout / noise at several p, and CFG's null condition), perturbed on H (the paper's place) and on
            the condition tokens, averaged over t in `--timesteps`; also how much each changes H and the tokens.
  dash      losses.dash_report on the same held-out clips (token and pair terms, and a constant head's), in the
            paper's reading and in the camera-centred one (its centres and margins from these clips), and
            losses.video_statistics of the 12 x 4 views in every reading (collinearity, spread margins).
"""
from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import torch
from safetensors import safe_open

from .. import paths
from ..config import DenoiserConfig
from ..diffusion import Diffusion
from ..features import joints_to_features
from ..guidance import prediction_gap
from ..io import save_json
from ..losses import dash_report, video_statistics
from ..pipeline import MotionDuetPipeline

REPO = paths.REPO_ROOT

PERTURBATIONS = (("dropout", 0.05), ("dropout", 0.1), ("dropout", 0.2), ("dropout", 0.4),
                 ("noise", 0.05), ("noise", 0.1), ("noise", 0.3), ("noise", 0.6))


def readme_sentence(data: dict) -> str:
    """The README's summary of one probe, generated from its JSON (tests/test_readme_numbers.py checks it)."""
    g, dv = data["guidance_gap"], data["dash_heldout_view_centred"]
    return (f"dropout 5% moves the prediction by {g['dropout:0.05@H']['gap']:.3f} on H and "
            f"{g['dropout:0.05@tokens']['gap']:.3f} on the condition tokens, dropout 40% on the tokens by "
            f"{g['dropout:0.4@tokens']['gap']:.3f}, CFG's null condition by {g['cfg_null']['gap']:.3f}; on the held-out "
            f"clips its head scores the camera-centred DASH token term {dv['token']:.3f} (a constant head: "
            f"{dv['constant_head_token']:.3f}) and pair term {dv['pair']:.3f} ({dv['constant_head_pair']:.3f})")


def add_arguments(p) -> None:
    p.add_argument("--weights", default="weights/lite/ours_filtered")
    p.add_argument("--clips", default="weights/lite/test_clips.safetensors")
    p.add_argument("--timesteps", default="100,300,500,700,900")
    p.add_argument("--out", default="results/lite/probe_guidance_dash.json")


def run(args) -> int:
    torch.set_num_threads(1)
    save_json(REPO / args.out, probe(args.weights, args.clips, [int(s) for s in args.timesteps.split(",")]))
    return 0


def probe(weights: str, clips: str, steps: list[int]) -> dict:
    """The probe's JSON for the pipeline in `weights` on the shipped test clips `clips` (each relative to the
    repository or absolute; stored as given), the gaps averaged over the timesteps `steps`."""
    pipe = MotionDuetPipeline.from_pretrained(REPO / weights)
    den, vae = pipe.denoiser.eval(), pipe.vae.eval()
    with safe_open(str(REPO / clips), "pt") as f:
        meta = f.metadata()
        video, lengths, joints = f.get_tensor("video"), f.get_tensor("lengths"), f.get_tensor("joints")
    captions = json.loads(meta["captions"])
    N, V = video.shape[:2]
    # true latents of the clips: joints -> features -> normalised -> VAE posterior mean -> the denoiser's scale
    feats = [joints_to_features(joints[k, :int(lengths[k])].numpy()) for k in range(N)]
    T = max(len(x) for x in feats)
    x = torch.zeros(N, T, 263)
    for k, fk in enumerate(feats):
        x[k, :len(fk)] = torch.from_numpy((fk - pipe.mean) / pipe.std)
    with torch.no_grad():
        z0 = vae.to_diffusion(vae.encode(x, torch.tensor([len(x_) for x_ in feats]), sample=False)[1])
        text = pipe.encode_text(captions)
    # every (clip, view) pair is one sample
    z0r, textr = z0.repeat_interleave(V, 0), text.repeat_interleave(V, 0)
    vid = video.reshape(N * V, *video.shape[2:])
    diffusion = Diffusion(pipe.diffusion_cfg)
    with torch.no_grad():
        H, _ = den.encode_condition(textr, vid)
        H_null = den.null_condition(H.shape[0])
    g = torch.Generator().manual_seed(0)
    gaps = {}
    for kind, pp in (("null", 0.0),) + PERTURBATIONS:
        for at in (("H",) if kind == "null" else ("H", "tokens")):
            rows = []
            for t_ in steps:
                t = torch.full((H.shape[0],), t_, dtype=torch.long)
                z_t = diffusion.add_noise(z0r, torch.randn(z0r.shape, generator=g), t)
                rows.append(prediction_gap(den, z_t, t, H, kind, pp, at=at, H_null=H_null, seed=t_))
            key = "cfg_null" if kind == "null" else f"{kind}:{pp}@{at}"
            gaps[key] = {k: float(np.mean([r[k] for r in rows])) for k in ("gap", "H_change", "token_change")}
            gaps[key]["gap_by_t"] = {str(t_): r["gap"] for t_, r in zip(steps, rows)}
            print(key, {k: round(v, 4) for k, v in gaps[key].items() if k != "gap_by_t"}, flush=True)
    # the paper's reading (raw features, the paper's margins), whatever reading the model was trained in
    den_p = copy.deepcopy(den)
    den_p.cfg = dataclasses.replace(den.cfg, dash_reading="paper", m_cos=DenoiserConfig.m_cos,
                                    m_pair=DenoiserConfig.m_pair)
    dash = dash_report(den_p, diffusion, z0r, textr, vid, timesteps=tuple(steps))
    clip_views = video.mean(dim=2)                                      # (N, V, Dv)
    stats = {r: {k: v for k, v in video_statistics(clip_views, r).items() if k not in ("center", "whiten", "view_center")}
             for r in ("paper", "centred", "view_centred", "whitened")}
    # the same held-out terms in the camera-centred reading (centres and margins from these clips, a stand-in for
    # the training bank's)
    vc = video_statistics(clip_views, "view_centred")
    den_vc = copy.deepcopy(den)
    den_vc.cfg = dataclasses.replace(den.cfg, dash_reading="view_centred", m_cos=vc["m_cos"], m_pair=vc["m_pair"])
    den_vc.set_dash_stats(vc["center"], vc["whiten"], vc["view_center"])
    dash_vc = dash_report(den_vc, diffusion, z0r, textr, vid, timesteps=tuple(steps),
                          view=torch.arange(V).repeat(N))
    print("dash", json.dumps(dash), json.dumps(dash_vc), flush=True)
    return {"about": __doc__.split("\n\n")[0], "weights": weights, "clips": clips, "n_clips": N, "n_views": V,
           "timesteps": steps, "prediction": pipe.diffusion_cfg.prediction,
           "trained_reading": den.cfg.dash_reading, "guidance_gap": gaps,
           "dash_heldout": dash, "dash_heldout_view_centred": dash_vc, "video_statistics_heldout": stats}
