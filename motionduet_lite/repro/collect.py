"""`motionduet-lite collect`: copy the small outputs of a lite run from the cache into results/<profile>/ so they
can be committed and the next session (or a reader without 4 hours) starts from them. Large artifacts (videos,
features) stay in the cache.

    motionduet-lite collect [--profile lite] [--card-only] [--stage-log PATH]

Also: every result JSON of the denoiser grid (results/<profile>/runs/results, what the tables read), the loss
curves of the VAE, the evaluator and each denoiser run (results/<profile>/runs/curves), and the shipped weights:
the ours_filtered pipeline in weights/<profile>/ours_filtered (unless a longer-trained model shipped by
`motionduet-lite study ship` is there) plus the video features of a few test clips
(weights/<profile>/test_clips.safetensors) for notebooks 00 and 09.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file

from .. import config as C
from .. import paths
from ..encoders import store
from ..io import save_json
from ..pipeline import MotionDuetPipeline, quality_from_result
from ..render.job import dataset_root, videos_digest, write_clip_hashes
from . import shipped
from .bank import video_features
from .common import data_root
from .training import evaluator_dir, vae_dir
from .training import ship_evaluator as ship_evaluator_weights

REPO = paths.REPO_ROOT
CONVERGENCE_SOURCE = "results/lite/convergence.json"   # the card's quality_source of a model the convergence study shipped

# (stage, relative path inside the stage folder): metrics, configs, split lists, and small safetensors weights
SMALL = [
    ("clean", "metrics.json"), ("clean", "clean_config.json"), ("clean", "kept.txt"), ("clean", "train_filtered.txt"),
    ("renders", "render_config.json"),
    ("encoders", "config.json"), ("encoders", "probe.json"), ("encoders", "probe_held_out.json"),
    ("encoders", "features.json"),
]


def add_arguments(ap) -> None:
    ap.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    ap.add_argument("--card-only", action="store_true", help="only rewrite the shipped weights' model card")
    ap.add_argument("--stage-log", default="", help="where the run's stage log goes (default "
                    "results/<profile>/reproduce/stages.json, the README's stage table; a run of part of the grid, "
                    "such as the seed grid, keeps its own)")


def run(args) -> int:
    """Copy the cache's small outputs of `args.profile` into results/ and weights/ (see the module docstring)."""
    if args.card_only:
        write_card(args.profile)
        return 0
    out = REPO / "results" / args.profile
    copied = 0
    for stage, rel in SMALL:
        src = paths.cache_root() / args.profile / stage / rel
        if not src.is_file():
            print(f"  missing (not run yet): {stage}/{rel}")
            continue
        dst = out / stage / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        copied += 1
        print(f"  {stage}/{rel} ({src.stat().st_size / 1e3:.1f} kB)")
    log = paths.cache_root() / args.profile / "reproduce" / "stages.json"
    if log.is_file():
        copied += _copy(log, Path(args.stage_log) if args.stage_log else out / "reproduce" / "stages.json")
    copied += render_digest(args.profile, out)
    copied += ship_encoders(args.profile)
    copied += ship_evaluator(args.profile)
    copied += collect_runs(args.profile, out)
    write_card(args.profile)
    print(f"copied {copied} files to {out}")
    return 0


def render_digest(profile: str, out: Path) -> int:
    """results/<profile>/renders/videos_sha256.json: one SHA-256 over every clip's video hash (and the joints it
    was rendered from), so a rerun on another machine can check its renders byte for byte without the videos;
    and videos_sha256.txt.gz beside it, each clip's video hash (render.job.write_clip_hashes), so that it can
    also say which clips differ."""
    renders = paths.cache_root() / profile / "renders"
    digest = videos_digest(renders)
    if digest is None:
        print("  missing (not run yet): renders/manifest.json")
        return 0
    save_json(out / "renders" / "videos_sha256.json", digest)
    write_clip_hashes(renders, out / "renders" / "videos_sha256.txt.gz")
    return 2


def ship_encoders(profile: str) -> int:
    """The video encoders trained in this cache go to weights/<profile>/encoders/ with the inputs they were trained
    on (repro/shipped.py), so a fresh machine reuses them; copies of shipped weights are left alone."""
    out = paths.stage_dir(profile, "encoders")
    if not all(store.is_done(out / s) for s in store.STAGES):
        print("  missing (not run yet): encoders")
        return 0
    if any(shipped.is_shipped(out / s) for s in store.STAGES):
        print("  encoders: the cache holds the shipped weights (not trained here); weights/ left as it is")
        return 0
    cfg = C.load(profile)
    dest = shipped.ship(cfg, out, paths.stage_dir(profile, "renders"), dataset_root(cfg))
    print(f"  encoders -> {dest.relative_to(REPO)}")
    return len(store.STAGES)


def ship_evaluator(profile: str) -> int:
    """The evaluator trained in this cache goes to weights/<profile>/evaluator/<key>/ (repro.ship_evaluator),
    so a fresh machine scores with the same bytes; a copy of the shipped one is left alone."""
    cfg = C.load(profile)
    folder = evaluator_dir(cfg, data_root(cfg))
    if not (folder / "evaluator.json").is_file():
        print("  missing (not run yet): evaluator")
        return 0
    if (folder / "shipped.json").is_file():
        print("  evaluator: the cache holds the shipped one (not trained here); weights/ left as it is")
        return 0
    print(f"  evaluator -> {ship_evaluator_weights(cfg).relative_to(REPO)}")
    return 3


def _copy(src: Path, dst: Path) -> int:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    return 1


def collect_runs(profile: str, out: Path) -> int:
    runs = paths.cache_root() / profile / "runs"
    n = 0
    for f in sorted((runs / "results").glob("*.json")):
        n += _copy(f, out / "runs" / "results" / f.name)
    if (runs / "grid_log.json").is_file():
        # merged: a cache that ran part of the grid (a seed grid on a fresh machine) adds its runs to the log
        # of the committed ones instead of replacing it
        dst = out / "runs" / "grid_log.json"
        merged = json.loads(dst.read_text()) if dst.is_file() else {}
        merged.update(json.loads((runs / "grid_log.json").read_text()))
        save_json(dst, merged)
        n += 1
    curves = out / "runs" / "curves"
    cfg = C.load(profile)
    root = data_root(cfg)
    vae_ckpt, ev = vae_dir(cfg, root) / "ckpt", evaluator_dir(cfg, root)      # this config's folders
    if (vae_ckpt / "losses.csv").is_file():
        n += _copy(vae_ckpt / "losses.csv", curves / "vae.csv")
    if (ev / "history.json").is_file():
        n += _copy(ev / "history.json", curves / "evaluator.json")
        n += _copy(ev / "evaluator.json", curves / "evaluator_config.json")
    log = json.loads((runs / "grid_log.json").read_text()) if (runs / "grid_log.json").is_file() else {}
    # the run folders the current results were evaluated from (older folders of other configs are ignored)
    used = {}
    for f in sorted((runs / "results").glob("*.json")):
        setting = json.loads(f.read_text()).get("setting", {})
        if setting.get("weights") and setting.get("run"):
            used.setdefault(setting["run"], Path(setting["weights"]))
    for name, folder in sorted(used.items()):
        if (folder / "ckpt" / "losses.csv").is_file() and not name.startswith("sweep:"):
            n += _copy(folder / "ckpt" / "losses.csv", curves / f"{name.replace(':', '__')}.csv")
    if "ours_filtered" in used:
        dst = REPO / "weights" / profile / "ours_filtered"
        if _longer_trained(dst):
            print(f"  {dst} holds a longer-trained model (`motionduet-lite study ship`); left as it is")
        else:
            for f in (used["ours_filtered"] / "pipeline").iterdir():
                n += _copy(f, dst / f.name)
        # a few test clips' video features (first 12 whole-clip test items), for notebooks 00 and 09
        rows, feats, tag = video_features(cfg, "finetuned")
        ids = [i for i in (root / "test.txt").read_text().split() if i in rows][:12]
        caps = [(root / "texts" / f"{i}.txt").read_text().split("\n")[0].split("#")[0] for i in ids]
        lengths = [min(int(np.load(root / "new_joint_vecs" / f"{i}.npy", mmap_mode="r").shape[0]), 196) for i in ids]
        joints = torch.zeros(len(ids), 196, 22, 3)                       # the real test motions, for comparison
        for k, i in enumerate(ids):
            joints[k, :lengths[k]] = torch.from_numpy(np.load(root / "new_joints" / f"{i}.npy")[:lengths[k]])
        save_file({"video": feats[[rows[i] for i in ids]].contiguous(), "lengths": torch.tensor(lengths),
                   "joints": joints},
                  str(REPO / "weights" / profile / "test_clips.safetensors"),
                  metadata={"ids": json.dumps(ids), "captions": json.dumps(caps), "tag": tag})
        n += 1
    print(f"  runs: {len(log)} logged; weights in weights/{profile}")
    return n


def _longer_trained(folder: Path) -> bool:
    """Whether the shipped pipeline in `folder` came from the convergence study (`motionduet-lite study ship`), not the
    grid: its card's quality comes from results/lite/convergence.json. Such weights are not replaced by the grid's
    shorter run, and their card is not rewritten."""
    meta = folder / "config.json"
    if not meta.is_file():
        return False
    return json.loads(meta.read_text()).get("card", {}).get("quality_source") == CONVERGENCE_SOURCE


def write_card(profile: str) -> None:
    """Record the profile and data in the shipped pipeline's config.json and write its model card (README.md)
    with the quality row of its own evaluation (results/<profile>/runs/results/ours_filtered.json)."""
    folder = REPO / "weights" / profile / "ours_filtered"
    if not (folder / "config.json").is_file():
        print(f"  no shipped weights in {folder}")
        return
    if _longer_trained(folder):
        print(f"  {folder}: the card of a longer-trained model (`motionduet-lite study ship`); left as it is")
        return
    cfg = C.load(profile)
    pipe = MotionDuetPipeline.from_pretrained(folder)
    pipe.profile, pipe.max_frames = profile, cfg.data.max_frames
    n_clips = cfg.data.n_base * (2 if cfg.data.mirror else 1)
    card = {"data": f"the project's generated HumanML3D-format data, profile {profile} ({n_clips:,} clips with "
                    f"mirrors), training split filtered by the automated cleaning (landmarks: {cfg.clean.landmarks}); "
                    "video features from the fine-tuned lite video encoder"}
    result = REPO / "results" / profile / "runs" / "results" / "ours_filtered.json"
    if result.is_file():
        setting = json.loads(result.read_text()).get("setting", {})
        sampling = setting.get("sampling", {})
        note = (f"{setting.get('protocol', {}).get('replications', '?')} replications, "
                f"{'text + video' if sampling.get('video') else 'text only'}, guidance {sampling.get('mode', '?')}")
        card.update(quality=quality_from_result(result), quality_source=str(result.relative_to(REPO)),
                    quality_note=note)
    pipe.save_pretrained(folder, card=card)
    print(f"  model card: {folder / 'README.md'}")

