"""Run the cleaning rules over a dataset, score them against the generator's anomaly tags, write the split.

    motionduet-lite clean --profile lite                       # sources from cfg.clean.sources
    motionduet-lite clean --profile lite --sources projected,skinned,mediapipe --mediapipe-clips 300

A clip is a positive when metadata.json tags it with an anomaly; a rule "detects" it when it rejects the
video (P(v) < rho). For each landmark source and reading of the rules (READINGS) we report precision / recall / F1 of each
rule alone (its own valid-frame ratio >= rho) and of the combined rule, overall and per anomaly type
(precision per type counts clean clips and that type only), plus the kept fraction (the paper kept 61%).

MediaPipe costs ~50-70 ms a frame on one CPU core, so it runs on a stratified subset (equal numbers of clean
clips and of each anomaly type, cfg.clean.mediapipe_clips in all) and on one view (cfg.clean.mediapipe_views,
default the south camera, which faces the subject at frame 0); its landmarks are cached per clip.

Outputs in <stage_dir(profile, "clean")>: results_<source>.json (per clip), angles_<source>.npz (per frame),
metrics.json, clean_config.json, kept.txt and train_filtered.txt (the "filtering" experiments' train split:
train.txt minus the clips the default source and reading reject).
Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from .. import config as config_mod
from .. import paths
from ..io import atomic_write_bytes, atomic_write_text, config_hash, load_json, load_npy, save_json, sha256_file
from ..render.body import build_body
from ..render.cameras import make_cameras
from ..render.job import clip_ids, dataset_root, load_metadata, render_settings
from ..render.renderer import Renderer
from ..render.skinning import skin_motion, skinning_weights
from . import geometry as G
from . import landmarks as LM

SOURCES = ("projected", "skinned", "mediapipe")
RULES = ("backface", "head", "foot_knee", "combined")
GROUPS = ("clean", "skinning_error", "data_quality", "mild_deviation")
# readings scored: (back-face rule, head rule). "paper" = both as written; "corrected" = both corrected
READINGS = {"paper": ("literal", "literal"), "backface-corrected": ("corrected", "literal"),
            "corrected": ("corrected", "ears")}


def anomaly_type(meta: dict, cid: str) -> str:
    a = (meta.get(cid) or {}).get("anomaly")
    return a["type"] if a else "clean"


def stratified_subset(ids: list[str], meta: dict, n: int, seed: int = 0) -> list[str]:
    """Up to n clips, as equal a share as possible from the clean group and each anomaly type."""
    rng = np.random.default_rng(seed)
    groups = {g: [c for c in ids if anomaly_type(meta, c) == g] for g in GROUPS}
    groups = {g: v for g, v in groups.items() if v}
    per = max(1, n // max(len(groups), 1))
    out = []
    for g, members in groups.items():
        take = min(per, len(members))
        out += list(rng.choice(members, size=take, replace=False))
    return sorted(out)


class Context:
    """Everything one cleaning pass reuses across clips: configs, body, weights, mesh anchors, renderer."""

    def __init__(self, cfg):
        self.cfg, self.body = cfg, build_body()
        self.weights = skinning_weights(self.body)
        self.anchors = LM.skin_anchor_ids(self.body)
        self._renderer = None

    def cameras(self, sub: np.ndarray):
        r = self.cfg.render
        return make_cameras(sub[:, 0], r.views, r.camera_distance, r.camera_height, r.fov_deg, r.track_root)

    def renderer(self):
        if self._renderer is None:
            self._renderer = Renderer(self.body, self.cfg.clean.mediapipe_resolution, self.cfg.render.backend)
        return self._renderer


def sampled(joints: np.ndarray, cfg) -> np.ndarray:
    return joints[G.sample_indices(len(joints), cfg.clean.n_sample_frames)]


def landmarks_for(source: str, joints: np.ndarray, anomaly, ctx: Context, view: str = "south") -> np.ndarray:
    """(N, K, 3) landmarks of one clip's N sampled frames in `view`'s camera space (projected / skinned)."""
    sub = sampled(joints, ctx.cfg)
    cams = ctx.cameras(sub)
    if source == "projected":
        world = LM.world_landmarks(sub, ctx.body.rest)
    elif source == "skinned":
        world = LM.skinned(sub, ctx.body, ctx.weights, anomaly, ctx.anchors)
    else:
        raise ValueError(f"landmarks_for: source {source!r} is computed from pixels, use mediapipe_landmarks")
    return LM.in_camera(world, cams, view)


def render_for_pose(joints: np.ndarray, anomaly, ctx: Context, views) -> np.ndarray:
    """The N sampled frames rendered at cfg.clean.mediapipe_resolution in `views`: (len(views), N, H, W, 3)."""
    sub = sampled(joints, ctx.cfg)
    cams = ctx.cameras(sub)
    verts, normals = skin_motion(ctx.body, ctx.weights, sub, anomaly, normals=True)
    r = ctx.renderer()
    r.set_floor(float(joints[..., 1].min()) - ctx.cfg.render.sole)
    frames = r.render_clip(verts, cams, normals)
    return frames[[cams.views.index(v) for v in views]]


def mediapipe_landmarks(ids, root: Path, meta: dict, ctx: Context, cache: Path, chunk: int = 16, progress=True):
    """MediaPipe landmarks per clip (cached in cache/<ID>.npz): dict ID -> (world (V, N, 33, 3), detected (V, N)).

    Returns (landmarks, timing) with timing = {"mediapipe_s" (inference only), "total_s" (rendering at the
    pose resolution + subprocess + inference), "frames", "clips"} summed over every clip the cache computed.
    The cache folder is keyed by the dataset and the configs that change the frames (see run_clean).
    """
    views = ctx.cfg.clean.mediapipe_views
    cache.mkdir(parents=True, exist_ok=True)
    todo = [c for c in ids if not (cache / f"{c}.npz").is_file()]
    timing_path = cache / "timing.json"
    timing = load_json(timing_path) if timing_path.is_file() else {"mediapipe_s": 0.0, "total_s": 0.0,
                                                                    "frames": 0, "clips": 0}
    for s in tqdm(range(0, len(todo), chunk), desc="mediapipe", disable=not progress):
        t0 = time.perf_counter()
        part = todo[s:s + chunk]
        frames = [render_for_pose(load_npy(root / "new_joints" / f"{c}.npy"), (meta.get(c) or {}).get("anomaly"),
                                  ctx, views) for c in part]
        shape = frames[0].shape
        res = LM.run_mediapipe(np.concatenate([f.reshape(-1, *shape[2:]) for f in frames]))
        per = shape[0] * shape[1]
        for i, c in enumerate(part):
            sl = slice(i * per, (i + 1) * per)
            _save_npz(cache / f"{c}.npz", world=res["world"][sl].reshape(shape[0], shape[1], 33, 3),
                      detected=res["detected"][sl].reshape(shape[0], shape[1]))
        timing = {"mediapipe_s": timing["mediapipe_s"] + float(res["seconds"]),
                  "total_s": timing["total_s"] + time.perf_counter() - t0,
                  "frames": timing["frames"] + len(part) * per, "clips": timing["clips"] + len(part)}
        save_json(timing_path, timing)
    out = {}
    for c in ids:
        with np.load(cache / f"{c}.npz", allow_pickle=False) as d:
            out[c] = (d["world"], d["detected"])
    return out, timing


def _save_npz(path: Path, **arrays) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


# -------------------------------------------------------------------------------------------------- scoring
def prf(pred_reject: np.ndarray, positive: np.ndarray) -> dict:
    """Precision / recall / F1 of rejection against the anomaly tags (positives = anomalous clips)."""
    tp = int((pred_reject & positive).sum())
    fp = int((pred_reject & ~positive).sum())
    fn = int((~pred_reject & positive).sum())
    p = tp / (tp + fp) if tp + fp else float("nan")
    r = tp / (tp + fn) if tp + fn else float("nan")
    f1 = 2 * p * r / (p + r) if tp else 0.0
    return dict(precision=p, recall=r, f1=f1, tp=tp, fp=fp, fn=fn, n=int(len(positive)))


def rule_ratios(angles: dict, cfg, detected=None) -> dict:
    """Per rule (and combined) valid-frame ratios (C,) for stacked angles (C, N[, 2]) of C clips."""
    C = angles["head_literal"].shape[0]
    out = {r: np.zeros(C) for r in RULES}
    for i in range(C):
        a = {k: v[i] for k, v in angles.items()}
        ok = G.frame_validity(a, cfg, None if detected is None else detected[i])
        out["backface"][i], out["head"][i] = ok["B"].mean(), ok["H"].mean()
        out["foot_knee"][i], out["combined"][i] = ok["F"].mean(), ok["valid"].mean()
    return out


def score(angles: dict, types: list[str], cfg, detected=None) -> dict:
    """Metrics per reading (READINGS): {reading: {rule: {"all": prf, <type>: prf, "kept": fraction, ...}}}."""
    types = np.asarray(types)
    positive = types != "clean"
    out = {}
    for reading, (bf, head) in READINGS.items():
        c = dataclasses.replace(cfg, backface_rule=bf, head_rule=head)
        ratios = rule_ratios(angles, c, detected)
        res = {}
        for rule in RULES:
            reject = ratios[rule] < cfg.rho
            row = {"all": prf(reject, positive), "kept": float((~reject).mean())}
            for t in GROUPS[1:]:
                m = (types == "clean") | (types == t)
                if (types == t).any():
                    row[t] = prf(reject[m], positive[m])
            row["rejected_clean"] = float(reject[~positive].mean()) if (~positive).any() else float("nan")
            res[rule] = row
        out[reading] = res
    return out


def _stack(per_clip: list[dict]) -> dict:
    return {k: np.stack([a[k] for a in per_clip]) for k in per_clip[0]}


def run_clean(cfg="lite", overrides=None, root=None, sources=None, mediapipe_clips=None,
              out=None, progress: bool = True) -> dict:
    """Clean every clip with each source; write results, metrics and the filtered split. Returns metrics.
    cfg: a Config, or a profile name and overrides; the clips are those of its dataset (data.root or embedded)."""
    cfg = config_mod.resolve(cfg, overrides)
    profile = cfg.profile
    cc = cfg.clean
    explicit = sources is not None
    sources = tuple(sources or cc.sources)
    bad = [s for s in sources if s not in SOURCES]
    if bad:
        raise ValueError(f"clean sources: expected some of {SOURCES}, got {bad}")
    root = dataset_root(cfg, root)
    meta = load_metadata(root)
    ids = clip_ids(root)
    out = Path(out) if out else paths.stage_dir(profile, "clean")
    ctx = Context(cfg)
    metrics = {"profile": profile, "n_clips": len(ids), "rho": cc.rho, "sources": {}, "timing_s_per_clip": {}}
    for source in sources:
        if source == "mediapipe" and not LM.mediapipe_available():
            if explicit:
                LM.pose_python()   # raises, naming how to create the pose environment
            metrics["mediapipe"] = {"skipped": f"no pose environment; {LM.POSE_INSTALL}"}
            print(f"clean: skipping mediapipe (no pose environment; {LM.POSE_INSTALL})")
            continue
        if source == "mediapipe":
            subset = stratified_subset(ids, meta, mediapipe_clips or cc.mediapipe_clips, cfg.data.seed)
            key = config_hash({"render": render_settings(cfg), "n": cc.n_sample_frames, "res": cc.mediapipe_resolution,
                               "views": cc.mediapipe_views, "data": sha256_file(Path(root) / "metadata.json")})
            lms, timing = mediapipe_landmarks(subset, root, meta, ctx, out / "mediapipe" / key, progress=progress)
            run_ids, per_clip, det = [], [], []
            for c in subset:
                world, detected = lms[c]
                for v, view in enumerate(cc.mediapipe_views):   # each view is a video, as in the paper
                    run_ids.append(c if len(cc.mediapipe_views) == 1 else f"{c}:{view}")
                    per_clip.append(G.frame_angles(LM.from_mediapipe(world[v])))
                    det.append(detected[v])
            detected = np.stack(det)
            spf = timing["mediapipe_s"] / max(timing["frames"], 1)
            metrics["mediapipe"] = {"clips": len(subset), "views": list(cc.mediapipe_views),
                                    "resolution": cc.mediapipe_resolution, "seconds_per_frame": spf,
                                    "detected_fraction": float(detected.mean()), "timing": timing}
            elapsed = timing["total_s"] / max(timing["clips"], 1) * len(run_ids)   # per clip incl. rendering
            types = [anomaly_type(meta, c.split(":")[0]) for c in run_ids]
        else:
            t0 = time.perf_counter()
            per_clip = []
            for c in tqdm(ids, desc=f"clean {source}", disable=not progress):
                joints = load_npy(root / "new_joints" / f"{c}.npy")
                per_clip.append(G.frame_angles(landmarks_for(source, joints, (meta.get(c) or {}).get("anomaly"), ctx)))
            elapsed = time.perf_counter() - t0
            run_ids, detected, types = ids, None, [anomaly_type(meta, c) for c in ids]
        angles = _stack(per_clip)
        metrics["timing_s_per_clip"][source] = elapsed / max(len(run_ids), 1)
        metrics["sources"][source] = score(angles, types, cc, detected)
        ratios = rule_ratios(angles, cc, detected)
        _save_npz(out / f"angles_{source}.npz", ids=np.array(run_ids), types=np.array(types), **angles,
                  **({"detected": detected} if detected is not None else {}))
        save_json(out / f"results_{source}.json", {c: {"type": t, "P": float(ratios["combined"][i]),
                                                      "keep": bool(ratios["combined"][i] >= cc.rho),
                                                      **{r: float(ratios[r][i]) for r in RULES[:3]}}
                                                  for i, (c, t) in enumerate(zip(run_ids, types))})
        if source == cc.landmarks:
            kept = [c for i, c in enumerate(run_ids) if ratios["combined"][i] >= cc.rho]
            write_split(root, out, kept)
            metrics["split"] = {"source": source, "backface_rule": cc.backface_rule, "head_rule": cc.head_rule,
                                "kept": len(kept),
                                "kept_fraction": len(kept) / max(len(run_ids), 1)}
    if "mediapipe" in metrics["sources"]:   # the other sources on MediaPipe's subset: a like-for-like comparison
        subset = set(stratified_subset(ids, meta, mediapipe_clips or cc.mediapipe_clips, cfg.data.seed))
        for source in [s for s in metrics["sources"] if s in ("projected", "skinned")]:
            with np.load(out / f"angles_{source}.npz", allow_pickle=False) as d:
                keep = np.isin(d["ids"], sorted(subset))
                sub = {k: d[k][keep] for k in d.files if k not in ("ids", "types")}
                metrics["sources"][f"{source} (MediaPipe subset)"] = score(sub, list(d["types"][keep]), cc)
    save_json(out / "clean_config.json", cc)
    save_json(out / "metrics.json", metrics)
    return metrics


def write_split(root: Path, out: Path, kept: list[str]) -> Path:
    """kept.txt (every kept clip) and train_filtered.txt (train.txt restricted to kept clips)."""
    kept_set = set(kept)
    atomic_write_text(out / "kept.txt", "".join(f"{c}\n" for c in sorted(kept_set)))
    train = (Path(root) / "train.txt").read_text().split() if (Path(root) / "train.txt").is_file() else []
    atomic_write_text(out / "train_filtered.txt", "".join(f"{c}\n" for c in train if c in kept_set))
    return out / "train_filtered.txt"


def table(metrics: dict, reading: str | None = None, rules=RULES) -> str:
    """A Markdown table: precision / recall / F1 and kept fraction per source, reading, rule and anomaly type."""
    rows = ["| source | reading | rule | P | R | F1 | R skinning | R data-quality | R mild | clean rejected | kept |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for source, by_reading in metrics["sources"].items():
        for rd, by_rule in by_reading.items():
            if reading and rd != reading:
                continue
            for rule, row in by_rule.items():
                if rule not in rules:
                    continue
                rec = [f"{row[t]['recall']:.2f}" if t in row else "-" for t in GROUPS[1:]]
                a = row["all"]
                rows.append(f"| {source} | {rd} | {rule} | {a['precision']:.2f} | {a['recall']:.2f} | "
                            f"{a['f1']:.2f} | {' | '.join(rec)} | {row['rejected_clean']:.2f} | {row['kept']:.2f} |")
    return "\n".join(rows)


# ---------------------------------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=config_mod.PROFILE_NAMES)
    p.add_argument("--root", default=None, help="HumanML3D-layout folder (default: the embedded dataset)")
    p.add_argument("--out", default=None, help="output folder (default: .cache/<profile>/clean)")
    p.add_argument("--sources", default=None, help=f"comma-separated, from {','.join(SOURCES)}")
    p.add_argument("--mediapipe-clips", type=int, default=None, help="size of the stratified MediaPipe subset")
    config_mod.add_set_argument(p, "SECTION.FIELD=VALUE", "clean.backface_rule=literal")


def run(args) -> int:
    sources = args.sources.split(",") if args.sources else None
    m = run_clean(config_mod.load(args.profile, args.set), None, args.root, sources, args.mediapipe_clips, args.out)
    print(table(m))
    if "split" in m:
        sp = m["split"]
        print(f"kept {sp['kept']} of {m['n_clips']} clips ({sp['kept_fraction']:.0%}) by {sp['source']} landmarks, "
              f"back-face {sp['backface_rule']}, head {sp['head_rule']}")
    return 0
