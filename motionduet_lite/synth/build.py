"""Write the generated dataset in HumanML3D's folder layout, deterministically from cfg.data.seed.

    root/new_joint_vecs/ID.npy   (T, 263) float32   features.joints_to_features (already uniform skeleton)
    root/new_joints/ID.npy       (T, 22, 3) float32 features.features_to_joints(new_joint_vecs), as HumanML3D
    root/texts/ID.txt            caption#word/POS ...#start#end, one caption a line
    root/Mean.npy, Std.npy       (263,) over the train split (mirrors included), HumanML3D's group-averaged std
    root/train.txt val.txt test.txt train_val.txt all.txt
    root/metadata.json           {"version", "config", "generator", "clips": {ID: {...}}} (COMMON.md format)

Base clips are named 000000, 000001, ...; their mirrors M000000, ... (skeleton.mirror_joints, captions with
left/right swapped) and sit in the same split. Clip i depends only on (seed, i), never on worker count or
order, so the same seed gives identical bytes. The folder is built under a temporary name and renamed when
complete. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import dataclasses
import io
import os
import shutil
import time
from pathlib import Path

import numpy as np

from .. import features as F
from .. import skeleton as sk
from ..io import atomic_write_bytes, atomic_write_text, save_json
from . import actions as A
from . import anomalies as AN
from . import captions as CAP
from .clips import make_clip

GENERATOR_VERSION = 1
# fields that change what is generated (workers, root and unit_length do not)
GENERATION_FIELDS = ("n_base", "mirror", "seed", "fps", "min_frames", "max_frames", "captions_per_motion",
                     "compose_prob", "anomaly_rate", "anomaly_mix", "split", "feet_thre")


def code_fingerprint() -> str:
    """Short hash of the generator's source (synth/ plus the skeleton / feature code it calls): a cached
    dataset made by other code is rebuilt rather than silently reused."""
    import hashlib
    here = Path(__file__).resolve().parent
    files = sorted(here.glob("*.py")) + [here.parent / n for n in ("skeleton.py", "features.py", "quaternion.py")]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def check_config(data_cfg) -> None:
    """Raise a clear error for settings the generator cannot honour."""
    c = data_cfg
    if not isinstance(c.n_base, (int, np.integer)) or c.n_base <= 0:
        raise ValueError(f"data.n_base: expected a positive number of base motions, got {c.n_base!r}")
    if c.fps <= 0:
        raise ValueError(f"data.fps: expected a positive frame rate, got {c.fps}")
    if not 2 <= c.min_frames <= c.max_frames:
        raise ValueError(f"data.min_frames/max_frames: expected 2 <= min <= max, got {c.min_frames}, {c.max_frames}")
    if c.max_frames < 40:
        raise ValueError(f"data.max_frames: expected at least 40 frames (2 s at 20 fps), got {c.max_frames}")
    if c.captions_per_motion < 1:
        raise ValueError(f"data.captions_per_motion: expected >= 1, got {c.captions_per_motion}")
    if not 0.0 <= c.compose_prob <= 1.0:
        raise ValueError(f"data.compose_prob: expected a probability in [0, 1], got {c.compose_prob}")
    split = np.asarray(c.split, dtype=np.float64)
    if split.shape != (3,) or (split < 0).any() or split.sum() <= 0:
        raise ValueError(f"data.split: expected three non-negative train/val/test shares, got {c.split}")
    AN.assign_types(1, c.anomaly_rate, c.anomaly_mix, 0)       # validates rate and mix


def generation_config(data_cfg) -> dict:
    d = dataclasses.asdict(data_cfg)
    return {k: (list(d[k]) if isinstance(d[k], tuple) else d[k]) for k in GENERATION_FIELDS}


def base_id(i: int) -> str:
    return f"{i:06d}"


def split_ids(n_base: int, split, seed: int) -> dict[str, list[int]]:
    """Base indices per split, from a seeded permutation (val and test get at least one when n_base >= 3)."""
    share = np.asarray(split, dtype=np.float64) / np.sum(split)
    n_val, n_test = int(round(share[1] * n_base)), int(round(share[2] * n_base))
    if n_base >= 3:
        n_val, n_test = max(n_val, 1 if share[1] > 0 else 0), max(n_test, 1 if share[2] > 0 else 0)
    n_val = min(n_val, n_base)
    n_test = min(n_test, n_base - n_val)
    perm = np.random.default_rng([seed, 104729]).permutation(n_base)
    return {"val": sorted(perm[:n_val].tolist()), "test": sorted(perm[n_val:n_val + n_test].tolist()),
            "train": sorted(perm[n_val + n_test:].tolist())}


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
    return buf.getvalue()


def _encode(joints: np.ndarray, feet_thre: float) -> tuple[np.ndarray, np.ndarray]:
    vecs = F.joints_to_features(joints, feet_thre=feet_thre, uniform=False)      # (T-1, 263) float32
    return vecs, F.features_to_joints(vecs).astype(np.float32)                    # (T-1, 22, 3)


def _texts(captions, seg_captions, mirror: bool) -> str:
    tf = CAP.mirror_tokens if mirror else (lambda t: t)
    lines = [CAP.text_line(tf(t)) for t in captions]
    lines += [CAP.text_line(tf(t), s, e) for t, s, e in seg_captions]
    return "\n".join(lines) + "\n"


def make_files(job: tuple) -> dict:
    """Everything one base clip (and its mirror) contributes: file bytes, metadata and feature sums."""
    i, c, anomaly = job                                     # c: the generation config dict
    clip = make_clip(i, c["seed"], c["fps"], c["min_frames"], c["max_frames"], c["compose_prob"],
                     c["captions_per_motion"], anomaly)
    out = {"files": {}, "meta": {}, "sums": {}}
    variants = [(base_id(i), clip.joints, False)]
    if c["mirror"]:
        variants.append(("M" + base_id(i), sk.mirror_joints(clip.joints), True))
    for cid, joints, mirror in variants:
        vecs, new_joints = _encode(joints, c["feet_thre"])
        out["files"][f"new_joint_vecs/{cid}.npy"] = _npy_bytes(vecs)
        out["files"][f"new_joints/{cid}.npy"] = _npy_bytes(new_joints)
        out["files"][f"texts/{cid}.txt"] = _texts(clip.captions, clip.segment_captions, mirror).encode()
        v64 = vecs.astype(np.float64)
        out["sums"][cid] = (len(v64), v64.sum(0), (v64 ** 2).sum(0))
        segs = [{"action": s["action"], "start": s["start"], "end": s["end"],
                 "params": A.mirror_params(s["params"]) if mirror else s["params"]} for s in clip.segments]
        out["meta"][cid] = {"actions": [s["action"] for s in segs], "segments": segs, "n_frames": int(len(vecs)),
                            "mirror_of": base_id(i) if mirror else None,
                            "anomaly": AN.mirror_anomaly(clip.anomaly) if mirror else clip.anomaly}
    return out


def _init_worker():
    import torch
    torch.set_num_threads(1)


def _check_out_dir(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output {out_dir}: expected a folder, found a file")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        raise ValueError(f"output {out_dir}: expected an empty or missing folder, found files in it "
                         "(remove it or pick another --out)")
    parent = out_dir.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"output {out_dir}: {parent} is a file, expected a folder path")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"output {out_dir}: cannot write in {parent} (expected a writable location)")


def _stream_mean_std(sums: list[tuple]) -> tuple[np.ndarray, np.ndarray]:
    """features.mean_std from per-clip sums (same result without holding every clip in memory)."""
    n = sum(s[0] for s in sums)
    if n == 0:
        raise ValueError("Mean/Std: the train split is empty; expected at least one training motion")
    total = np.sum([s[1] for s in sums], axis=0)
    sq = np.sum([s[2] for s in sums], axis=0)
    mean = total / n
    std = np.sqrt(np.maximum(sq / n - mean ** 2, 0.0))
    for sl in F.FEATURE_GROUPS.values():
        std[sl] = std[sl].mean()
    if (std <= 0).any():
        raise ValueError("Mean/Std: a feature group has zero variance; the dataset is too small or degenerate")
    return mean.astype(np.float32), std.astype(np.float32)


def build_dataset(data_cfg, out_dir, workers: int | None = None, progress: bool = True) -> Path:
    """Generate the dataset described by `data_cfg` (config.DataConfig) into `out_dir` (empty or missing).

    Returns the folder. workers: processes (default data_cfg.workers); the bytes do not depend on it.
    """
    check_config(data_cfg)
    out_dir = Path(out_dir).expanduser().resolve()
    _check_out_dir(out_dir)
    gen = generation_config(data_cfg)
    n = int(data_cfg.n_base)
    workers = max(1, min(int(workers or data_cfg.workers), os.cpu_count() or 1, n))
    kinds = AN.assign_types(n, data_cfg.anomaly_rate, data_cfg.anomaly_mix, data_cfg.seed)
    splits = split_ids(n, data_cfg.split, data_cfg.seed)
    train = set(splits["train"])
    tmp = out_dir.parent / f".{out_dir.name}.building-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        for sub in ("new_joint_vecs", "new_joints", "texts"):
            (tmp / sub).mkdir(parents=True)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ValueError(f"output {out_dir}: cannot create folders there ({e}); expected a writable location") from None
    jobs = [(i, gen, kinds[i]) for i in range(n)]
    meta: dict[str, dict] = {}
    train_sums = []
    t0 = time.time()
    from tqdm.auto import tqdm
    bar = tqdm(total=n, desc="generating motions", unit="clip", disable=not progress)
    try:
        if workers == 1:
            import torch
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                results = map(make_files, jobs)
                _collect(results, tmp, meta, train_sums, train, bar)
            finally:
                torch.set_num_threads(threads)
        else:
            import multiprocessing as mp
            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
            with ctx.Pool(workers, initializer=_init_worker) as pool:
                _collect(pool.imap(make_files, jobs, chunksize=4), tmp, meta, train_sums, train, bar)
        bar.close()
        mean, std = _stream_mean_std(train_sums)
        atomic_write_bytes(tmp / "Mean.npy", _npy_bytes(mean))
        atomic_write_bytes(tmp / "Std.npy", _npy_bytes(std))
        names = {k: [base_id(i) for i in v] + (["M" + base_id(i) for i in v] if data_cfg.mirror else [])
                 for k, v in splits.items()}
        names = {k: sorted(v) for k, v in names.items()}
        names["train_val"] = sorted(names["train"] + names["val"])
        names["all"] = sorted(meta)
        for k, ids in names.items():
            atomic_write_text(tmp / f"{k}.txt", "".join(f"{x}\n" for x in ids))
        save_json(tmp / "metadata.json", {
            "version": 1, "config": dataclasses.asdict(data_cfg),
            "generator": {"version": GENERATOR_VERSION, "code": code_fingerprint(), "generation": gen,
                          "actions": list(A.ACTION_NAMES), "fps": data_cfg.fps},
            "clips": {k: meta[k] for k in sorted(meta)}})
        if out_dir.is_dir():
            out_dir.rmdir()                                 # empty (checked); rename needs the name free
        os.rename(tmp, out_dir)
    except BaseException:
        bar.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if progress:
        print(f"wrote {len(meta)} motions to {out_dir} in {time.time() - t0:.1f} s")
    return out_dir


def _collect(results, tmp: Path, meta: dict, train_sums: list, train: set, bar) -> None:
    for i, res in enumerate(results):
        for rel, data in res["files"].items():
            (tmp / rel).write_bytes(data)
        meta.update(res["meta"])
        if i in train:
            train_sums.extend(res["sums"][k] for k in sorted(res["sums"]))
        bar.update(1)
