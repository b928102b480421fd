"""`motionduet-lite encoders <step>`: train the lite video encoders and build the feature cache.

    motionduet-lite encoders all --profile lite        pretrain, finetune, distill, features, probe in order
    motionduet-lite encoders pretrain|finetune|distill|features|probe --profile lite [--set video.batch_size=16]

Reads rendered clips from stage_dir(profile, "renders") and motion from the dataset of the Config (data.root or
the embedded one); writes to stage_dir(profile, "encoders"). Every step resumes and skips finished work; an
output folder trained on other inputs (video section, renders, dataset splits: inputs.json) is an error rather
than silently reused. From Python: `run_encoders(cfg, "all")`.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch

from .. import config, paths, synth
from .. import io as mio
from ..encoders import data, jobs
from ..render.job import HELD_OUT_DIR
from . import shipped as ship_mod

STEPS = ("pretrain", "finetune", "distill", "features", "probe")


def add_arguments(parser) -> None:
    parser.add_argument("step", choices=STEPS + ("all",), help="which stage to run (all = every stage in order)")
    parser.add_argument("--profile", default="lite", choices=config.PROFILE_NAMES)
    config.add_set_argument(parser, example="video.batch_size=16")
    parser.add_argument("--render-root", default="", help="rendered clips (default: the profile's render cache)")
    parser.add_argument("--data-root", default="", help="HumanML3D-layout folder (default: data.root or embedded)")
    parser.add_argument("--out", default="", help="output folder (default: the profile's encoders cache)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch default)")
    parser.add_argument("--limit", type=int, default=0, help="use only the first N rendered clips (quick checks)")


def _data_root(cfg, given: str | Path | None) -> Path:
    """`given`, else the Config's dataset (data.root, or the embedded one built with cfg's whole data section)."""
    if given:
        return Path(given)
    return Path(synth.ensure_dataset(cfg))


def _check_inputs(out: Path, inputs: dict) -> None:
    """out/inputs.json names what the encoders in `out` were trained on; other inputs are an error."""
    p = out / "inputs.json"
    if p.is_file():
        old = mio.load_json(p)
        if old != inputs:
            diff = sorted(k for k in set(old) | set(inputs) if old.get(k) != inputs.get(k))
            raise ValueError(f"{out} holds encoders trained on other inputs ({', '.join(diff)} differ); "
                             f"choose another --out or remove that folder")
    else:
        mio.save_json(p, inputs)


def run(args) -> int:
    config.check_option("--threads", args.threads, 0)
    config.check_option("--limit", args.limit, 0)
    run_encoders(config.load(args.profile, args.set), args.step, args.render_root, args.data_root, args.out,
                 args.limit, args.threads)
    return 0


def _check_line(check: dict) -> str:
    """One line of repro.shipped.render_check for the stage log."""
    if check["same_bytes"]:
        return "byte for byte the same"
    parts = []
    if "clips" in check:
        c = check["clips"]
        parts.append(f"{c['differing']} of {c['common']} clips' videos differ")
    ref = check.get("reference")
    if ref:
        parts.append(f"{ref['pixel_share']:.2e} of the reference clips' pixel values differ (largest "
                     f"{ref['max_abs_diff']}; tolerance {check['tolerance']:g})")
    else:
        parts.append("no reference pixels shipped, so not measured")
    return "; ".join(parts)


def run_encoders(cfg, step: str = "all", render_root=None, data_root=None, out=None, limit: int = 0,
                 threads: int = 0, shipped: bool = True) -> Path:
    """Run one step (or all) for a Config (or a profile name); returns the output folder.

    shipped=True: the training steps reuse the encoders shipped in weights/<profile>/encoders/ when they were
    trained on exactly these inputs (repro/shipped.py; not with `limit`). shipped=False trains them here and
    first removes any stage this output folder holds as a shipped copy."""


    cfg = config.resolve(cfg)
    if step not in STEPS + ("all",):
        raise ValueError(f"encoders step {step!r}: expected one of {', '.join(STEPS + ('all',))}")
    if threads:
        torch.set_num_threads(threads)
    c = cfg.video
    render_root = Path(render_root) if render_root else paths.stage_dir(cfg.profile, "renders")
    out = Path(out) if out else paths.stage_dir(cfg.profile, "encoders")
    videos = data.VideoSet.from_render_root(render_root)
    if limit:
        videos = data.VideoSet(ids=videos.ids[:limit], root=render_root)
    if videos.shape[1:4] != (c.num_frames, c.image_size, c.image_size):
        raise ValueError(f"rendered clips are {videos.shape} (V, F, H, W, 3) but the encoder expects "
                         f"{c.num_frames} frames of {c.image_size}px; set video.num_frames/image_size")
    steps = STEPS if step == "all" else (step,)
    need_motion = any(s in ("finetune", "distill", "probe") for s in steps)
    index = {cid: i for i, cid in enumerate(videos.ids)}
    train_clips = train_ids = test_ids = None
    root = _data_root(cfg, data_root)
    split_bytes = b"".join((root / f"{s}.txt").read_bytes() for s in ("train", "test") if (root / f"{s}.txt").is_file())
    manifest = render_root / "manifest.json"
    renders = mio.config_hash(mio.load_json(manifest).get("config", {})) if manifest.is_file() else ""
    _check_inputs(out, {"video": mio.config_hash(c), "renders": renders, "data": str(root),
                        "splits": mio.sha256_bytes(split_bytes)[:12]})
    if need_motion or "pretrain" in steps:
        train_ids = [i for i in data.read_split(root, "train") if i in index]
        test_ids = [i for i in data.read_split(root, "test") if i in index]
        if not train_ids:
            raise ValueError(f"none of the rendered clips in {render_root} is in {root}/train.txt")
        train_clips = np.array([index[i] for i in train_ids])
    targets = None
    if need_motion:
        targets = data.motion_targets(root, videos.ids, c.num_frames, c.tubelet_size, data.render_frames(render_root))
    config.save(cfg, out / "config.json")
    training = {"pretrain": "pretrained", "finetune": "finetuned", "distill": "distilled"}
    if any(s in training for s in steps):
        if shipped and not limit:
            source, why, check = ship_mod.find_with_check(cfg, render_root, root)
            copied = ship_mod.restore(source, out) if source is not None else []
            if source is not None:
                mio.save_json(out / "render_check.json", check)
                print(f"[encoders] renders against the shipped encoders' render: {_check_line(check)}", flush=True)
            if copied:
                print(f"[encoders] reusing the shipped {', '.join(copied)} from {source} (trained on these "
                      f"inputs; --retrain encoders trains them here)", flush=True)
            elif why:
                print(f"[encoders] training here: {why}", flush=True)
        elif not shipped:
            for stage in training.values():
                if ship_mod.is_shipped(out / stage):
                    shutil.rmtree(out / stage)
    for step in steps:
        if step in training and ship_mod.is_shipped(out / training[step]):
            print(f"[encoders] {step}: shipped weights in {out / training[step]}", flush=True)
            continue
        print(f"[encoders] {step} -> {out}", flush=True)
        if step == "pretrain":
            _, hist = jobs.run_pretrain(c, videos, out / "pretrained", clips=train_clips, seed=c.seed)
        elif step == "finetune":
            _, hist = jobs.run_finetune(c, videos, targets, out / "finetuned", out / "pretrained", clips=train_clips,
                                        seed=c.seed + 1)
        elif step == "distill":
            _, hist = jobs.run_distill(c, videos, targets, out / "distilled", out / "finetuned", clips=train_clips,
                                       seed=c.seed + 2)
        elif step == "features":
            print(json.dumps(jobs.run_features(out, videos), indent=1))
            continue
        else:
            by_id = dict(zip(videos.ids, targets))
            print(json.dumps(jobs.run_probe(out, train_ids, test_ids, by_id), indent=1))
            held = render_root / HELD_OUT_DIR
            if (held / "manifest.json").is_file() and not limit:
                held_out = data.VideoSet.from_render_root(held)
                by_id.update(zip(held_out.ids, data.motion_targets(root, held_out.ids, c.num_frames, c.tubelet_size,
                                                                   data.render_frames(held))))
                scores = jobs.run_probe_held_out(out, held_out, train_ids, test_ids, by_id, progress=False)
                print("[encoders] probe on the held-out appearances: " + ", ".join(
                    f"{k} R^2 {v['r2']:.3f}, R@1 {v['r_at_1']:.3f}" for k, v in scores.items()), flush=True)
            continue
        print(f"[encoders] {step}: loss {hist['loss'][0]:.4f} -> {hist['loss'][-1]:.4f} "
              f"in {hist['seconds']:.0f} s", flush=True)
    return out
