"""`motionduet-lite encoders <step>`: train the lite video encoders and build the feature cache.

    motionduet-lite encoders all --profile lite        pretrain, finetune, distill, features, probe in order
    motionduet-lite encoders pretrain|finetune|distill|features|probe --profile lite [--set video.batch_size=16]

Reads rendered clips from stage_dir(profile, "renders") and motion from the dataset (data.root or the embedded
one); writes to stage_dir(profile, "encoders"). Every step resumes and skips finished work.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

STEPS = ("pretrain", "finetune", "distill", "features", "probe")


def add_arguments(parser) -> None:
    parser.add_argument("step", choices=STEPS + ("all",), help="which stage to run (all = every stage in order)")
    parser.add_argument("--profile", default="lite", help="smoke | lite | paper")
    parser.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="config overrides")
    parser.add_argument("--render-root", default="", help="rendered clips (default: the profile's render cache)")
    parser.add_argument("--data-root", default="", help="HumanML3D-layout folder (default: data.root or embedded)")
    parser.add_argument("--out", default="", help="output folder (default: the profile's encoders cache)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch default)")
    parser.add_argument("--limit", type=int, default=0, help="use only the first N rendered clips (quick checks)")


def _data_root(cfg, given: str) -> Path:
    if given:
        return Path(given)
    if cfg.data.root:
        return Path(cfg.data.root)
    from .. import synth                      # the embedded generator (helper "synth")
    return Path(synth.ensure_dataset(cfg.profile))


def run(args) -> int:
    import torch

    from .. import config, paths
    from . import data, jobs

    if args.threads:
        torch.set_num_threads(args.threads)
    cfg = config.load(args.profile, args.set)
    c = cfg.video
    render_root = Path(args.render_root) if args.render_root else paths.stage_dir(args.profile, "renders")
    out = Path(args.out) if args.out else paths.stage_dir(args.profile, "encoders")
    videos = data.VideoSet.from_render_root(render_root)
    if args.limit:
        videos = data.VideoSet(ids=videos.ids[:args.limit], root=render_root)
    if videos.shape[1:4] != (c.num_frames, c.image_size, c.image_size):
        raise ValueError(f"rendered clips are {videos.shape} (V, F, H, W, 3) but the encoder expects "
                         f"{c.num_frames} frames of {c.image_size}px; set video.num_frames/image_size")
    steps = STEPS if args.step == "all" else (args.step,)
    need_motion = any(s in ("finetune", "distill", "probe") for s in steps)
    index = {cid: i for i, cid in enumerate(videos.ids)}
    train_clips = train_ids = test_ids = None
    if need_motion or "pretrain" in steps:
        root = _data_root(cfg, args.data_root)
        train_ids = [i for i in data.read_split(root, "train") if i in index]
        test_ids = [i for i in data.read_split(root, "test") if i in index]
        if not train_ids:
            raise ValueError(f"none of the rendered clips in {render_root} is in {root}/train.txt")
        train_clips = np.array([index[i] for i in train_ids])
    targets = None
    if need_motion:
        targets = data.motion_targets(root, videos.ids, c.num_frames, c.tubelet_size, data.render_frames(render_root))
    config.save(cfg, out / "config.json")
    for step in steps:
        print(f"[encoders] {step} -> {out}", flush=True)
        if step == "pretrain":
            _, hist = jobs.run_pretrain(c, videos, out / "pretrained", clips=train_clips)
        elif step == "finetune":
            _, hist = jobs.run_finetune(c, videos, targets, out / "finetuned", out / "pretrained", clips=train_clips)
        elif step == "distill":
            _, hist = jobs.run_distill(c, videos, targets, out / "distilled", out / "finetuned", clips=train_clips)
        elif step == "features":
            print(json.dumps(jobs.run_features(out, videos), indent=1))
            continue
        else:
            by_id = dict(zip(videos.ids, targets))
            print(json.dumps(jobs.run_probe(out, train_ids, test_ids, by_id), indent=1))
            continue
        print(f"[encoders] {step}: loss {hist['loss'][0]:.4f} -> {hist['loss'][-1]:.4f} "
              f"in {hist['seconds']:.0f} s", flush=True)
    return 0
