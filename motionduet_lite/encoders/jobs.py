"""The encoder stages end to end, each resumable and skipped when already done:

    pretrain  -> <dir>/pretrained/   masked pretraining of the teacher ("zero-shot": no motion supervision)
    finetune  -> <dir>/finetuned/    teacher fine-tuned to regress motion features (paper: ViT-G fine-tuned)
    distill   -> <dir>/distilled/    small student distilled from the fine-tuned teacher, then fine-tuned
    features  -> <dir>/<tag>/features/<ID>.npy for every stage present; <dir>/features.json = {stage: tag}
    probe     -> <dir>/probe.json    linear-probe and retrieval scores of motion from each stage's features
                 (and <dir>/probe_held_out.json, the same probe on the held-out appearances, when rendered)

<dir> = paths.stage_dir(profile, "encoders"). The functions take a VideoSet and motion targets, so the notebook
runs them on toy clips and the CLI on the rendered dataset. Each stage saves its config beside its weights.
Seeds (the CLI passes video.seed + 0 / 1 / 2): each stage seeds torch before it builds its model (MAE, regression
head, student) and draws every batch and mask from (seed, step), so the same seed gives the same bytes.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from .. import io as mio
from . import cache, probe, store
from .distill import Distiller, distill
from .finetune import MotionRegressor, finetune
from .pretrain import MaskedAutoencoder, build_mae, pretrain
from .video import VideoViT


def _meta(c, stage: str, hist: dict, **extra) -> dict:
    return {"stage": stage, "video_config": c, "seconds": hist["seconds"], "final_loss": hist["loss"][-1],
            "first_loss": hist["loss"][0], **extra}


def run_pretrain(c, videos, folder, clips=None, seed: int = 0, on_log=None,
                 mae: MaskedAutoencoder | None = None) -> tuple[MaskedAutoencoder, dict]:
    """Masked pretraining; the encoder goes to folder/, the full MAE (for reconstructions) to folder/mae.*

    mae: the (fresh) model to train, e.g. one an on_log callback also looks at; default build_mae(c).
    """
    folder = Path(folder)
    if mae is None:
        torch.manual_seed(seed)                                 # the same initial weights on every machine
        mae = build_mae(c)
    if store.is_done(folder) and (folder / "mae.safetensors").is_file():
        mae.load_state_dict(st_load((folder / "mae.safetensors").read_bytes()))
        return mae.eval(), mio.load_json(folder / "history.json")
    hist = pretrain(mae, videos, c, ckpt=folder / "ckpt", seed=seed, clips=clips, on_log=on_log)
    mio.atomic_write_bytes(folder / "mae.safetensors", st_save(dict(mae.state_dict())))
    mio.save_json(folder / "history.json", hist)
    store.save_encoder(folder, mae.encoder, _meta(c, "pretrained", hist))
    shutil.rmtree(folder / "ckpt", ignore_errors=True)         # finished: the resume checkpoint is no longer needed
    return mae.eval(), hist


def run_finetune(c, videos, targets, folder, init_folder, clips=None, seed: int = 1,
                 steps: int | None = None, stage: str = "finetuned") -> tuple[VideoViT, dict]:
    """Fine-tune the encoder saved in init_folder on (video, motion) pairs; result in folder/."""
    folder = Path(folder)
    if store.is_done(folder):
        return store.load_encoder(folder), mio.load_json(folder / "history.json")
    torch.manual_seed(seed)                                     # the regression head's initial weights
    reg = MotionRegressor(store.load_encoder(init_folder), np.asarray(targets).shape[-1])
    hist = finetune(reg, videos, targets, c, steps=steps, ckpt=folder / "ckpt", seed=seed, clips=clips)
    mio.save_json(folder / "history.json", hist)
    store.save_encoder(folder, reg.encoder, _meta(c, stage, hist, init=str(init_folder)))
    shutil.rmtree(folder / "ckpt", ignore_errors=True)
    return reg.encoder.eval(), hist


def run_distill(c, videos, targets, folder, teacher_folder, clips=None, seed: int = 2) -> tuple[VideoViT, dict]:
    """Distil a student from the teacher in teacher_folder, then fine-tune it like the teacher."""
    folder = Path(folder)
    if store.is_done(folder):
        return store.load_encoder(folder), mio.load_json(folder / "history.json")
    raw = folder / "student"
    if not store.is_done(raw):
        torch.manual_seed(seed)                                 # the student's initial weights
        dis = Distiller(VideoViT.from_config(c, student=True), store.load_encoder(teacher_folder))
        hist = distill(dis, videos, c, ckpt=raw / "ckpt", seed=seed, clips=clips)
        mio.save_json(raw / "history.json", hist)
        store.save_encoder(raw, dis.student, _meta(c, "distilled-only", hist, teacher=str(teacher_folder)))
        shutil.rmtree(raw / "ckpt", ignore_errors=True)
    enc, hist = run_finetune(c, videos, targets, folder, raw, clips, seed + 1, c.student_finetune_steps,
                             stage="distilled")
    hist = {**hist, "distill": mio.load_json(raw / "history.json")}
    mio.save_json(folder / "history.json", hist)
    return enc, hist


def run_features(root, videos, stages=store.STAGES, progress: bool = True) -> dict:
    """Feature cache for every finished stage; writes root/features.json = {stage: tag}."""
    root = Path(root)
    index = mio.load_json(root / "features.json") if (root / "features.json").is_file() else {}
    for stage in stages:
        if not store.is_done(root / stage):
            continue
        enc = store.load_encoder(root / stage)
        tag = cache.feature_tag(stage, enc, videos)
        cache.build_features(enc, videos, root, tag, progress=progress)
        index[stage] = tag
        mio.save_json(root / "features.json", index)
    return index


def run_probe(root, train_ids, test_ids, targets_by_id: dict) -> dict:
    """Probe scores of every stage in root/features.json; saved to root/probe.json."""
    root = Path(root)
    index = mio.load_json(root / "features.json")
    ytr = np.stack([targets_by_id[i] for i in train_ids])
    yte = np.stack([targets_by_id[i] for i in test_ids])
    scores = {stage: probe.probe_scores(cache.load_features(root, tag, train_ids), ytr,
                                        cache.load_features(root, tag, test_ids), yte)
              for stage, tag in index.items()}
    for stage in scores:
        scores[stage]["params"] = sum(int(np.prod(s)) for s in _shapes(root / stage))
    mio.save_json(root / "probe.json", scores)
    return scores


def run_probe_held_out(root, held_out, train_ids, test_ids, targets_by_id: dict, progress: bool = True) -> dict:
    """The probe of run_probe fitted on the training clips' features as rendered, scored on the test clips
    rendered under the held-out appearances (`held_out`, the VideoSet of <renders>/held_out/): does a stage's
    feature still read the motion when the colouring and the camera are ones it never saw? Each stage's
    held-out features are cached beside the others (their own tag); saved to root/probe_held_out.json."""
    root = Path(root)
    index = mio.load_json(root / "features.json")
    have = set(held_out.ids)
    test_ids = [i for i in test_ids if i in have]
    if len(test_ids) < 2:
        raise ValueError(f"{held_out.root}: {len(test_ids)} held-out renders of test clips; the held-out probe "
                         "needs at least 2 (render them with `motionduet-lite render --set render.held_out=True`)")
    ytr = np.stack([targets_by_id[i] for i in train_ids])
    yte = np.stack([targets_by_id[i] for i in test_ids])
    scores = {}
    for stage, tag in index.items():
        enc = store.load_encoder(root / stage)
        held_tag = cache.feature_tag(f"{stage}-held_out", enc, held_out)
        cache.build_features(enc, held_out, root, held_tag, progress=progress)
        scores[stage] = probe.probe_scores(cache.load_features(root, tag, train_ids), ytr,
                                           cache.load_features(root, held_tag, test_ids), yte)
        scores[stage]["features"] = held_tag
    mio.save_json(root / "probe_held_out.json", scores)
    return scores


def _shapes(folder):
    return [v.shape for v in st_load((Path(folder) / "model.safetensors").read_bytes()).values()]
