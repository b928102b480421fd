"""Write the generated dataset in HumanML3D's folder layout, deterministically from cfg.data.seed.

    root/new_joint_vecs/ID.npy   (T, 263) float32   features.joints_to_features (already uniform skeleton)
    root/new_joints/ID.npy       (T, 22, 3) float32 features.features_to_joints(new_joint_vecs), as HumanML3D
    root/texts/ID.txt            caption#word/POS ...#start#end, one caption a line
    root/Mean.npy, Std.npy       (263,) over the train split (mirrors included), HumanML3D's group-averaged std
    root/train.txt val.txt test.txt train_val.txt all.txt
    root/metadata.json           {"version", "config", "generator", "clips": {ID: {...}}} (COMMON.md format)

Base clips are named 000000, 000001, ...; their mirrors M000000, ... (skeleton.mirror_joints, captions with
left/right swapped) and sit in the same split. Clip i depends only on (seed, i), never on worker count or
order, so the same seed gives identical bytes. The folder is built under a hidden name beside it
(`.NAME.partial`) and renamed when complete. The build resumes: each finished base clip is committed by a
small record in `.NAME.partial/.done/`, so an interrupted build (Ctrl-C, a kill, a full disk) rerun with the
same settings makes only the missing clips, and the result is byte-identical to an uninterrupted build.
Leftovers of builds that were killed (`.NAME.building-PID`, `.NAME.new-PID...` of older code, or a partial
build made with other settings) are removed by the next build. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import io
import json
import multiprocessing as mp
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .. import features as F
from .. import skeleton as sk
from ..io import _to_jsonable, atomic_write_bytes, atomic_write_text, is_write_fault, load_json, save_json, write_error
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
    here = Path(__file__).resolve().parent
    files = sorted(here.glob("*.py")) + [here.parent / n for n in ("skeleton.py", "features.py", "quaternion.py",
                                                                   "rotations.py")]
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


def staging_dir(out_dir: Path) -> Path:
    """Where `out_dir` is built before it is renamed into place (kept across interruptions, for resuming)."""
    return out_dir.parent / f".{out_dir.name}.partial"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# folders that builds of older code made beside NAME, with the pid of the process that made them
_LEFTOVER = r"\.{name}\.building-(\d+)|\.?{name}\.(?:new|old)-(\d+)(?:\.building-\d+)?"


def clean_leftovers(out_dir: Path) -> list[Path]:
    """Remove what killed builds left beside `out_dir` (their process is gone); returns what was removed."""
    out_dir = Path(out_dir)
    if not out_dir.parent.is_dir():
        return []
    pattern = re.compile(_LEFTOVER.format(name=re.escape(out_dir.name)))
    removed = []
    for q in sorted(out_dir.parent.iterdir()):
        m = pattern.fullmatch(q.name)
        if m and q.is_dir() and not _pid_alive(int(m.group(1) or m.group(2))):
            shutil.rmtree(q, ignore_errors=True)
            removed.append(q)
    return removed


@contextlib.contextmanager
def _exclusive(folder: Path, out_dir: Path):
    """Hold an exclusive lock on the staging folder (flock on the folder itself, so no lock file is left)."""
    while True:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ValueError(f"output {out_dir}: another process is building it right now (it holds "
                             f"{folder}); wait for it or pick another --out") from None
        try:
            same = os.stat(folder).st_ino == os.fstat(fd).st_ino   # not renamed away while we waited
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield
    finally:
        os.close(fd)


def _build_state(gen: dict) -> dict:
    return {"generator": GENERATOR_VERSION, "code": code_fingerprint(), "generation": gen}


def _open_staging(tmp: Path, state: dict) -> dict[int, dict]:
    """Prepare the staging folder for `state`; return the clips it already holds ({base index: record})."""
    try:
        old = load_json(tmp / "build.json") if (tmp / "build.json").is_file() else None
    except ValueError:
        old = None
    if old != state:                       # empty, or the leftover of a build with other settings: start over
        for q in list(tmp.iterdir()):
            shutil.rmtree(q) if q.is_dir() and not q.is_symlink() else q.unlink()
    for sub in ("new_joint_vecs", "new_joints", "texts", ".done"):
        (tmp / sub).mkdir(exist_ok=True)
        for q in (tmp / sub).glob(".*.tmp*"):        # temporary names of writes a kill cut short
            q.unlink()
    if old != state:
        save_json(tmp / "build.json", state)
    done = {}
    for q in (tmp / ".done").glob("*.json"):
        try:
            done[int(q.stem)] = json.loads(q.read_text())
        except (ValueError, OSError):      # a record cut short: make that clip again
            continue
    return done


def build_dataset(data_cfg, out_dir, workers: int | None = None, progress: bool = True) -> Path:
    """Generate the dataset described by `data_cfg` (config.DataConfig) into `out_dir` (empty or missing).

    Returns the folder. workers: processes (default data_cfg.workers); the bytes do not depend on it.
    An interrupted build of the same settings resumes (see the module docstring).
    """
    check_config(data_cfg)
    out_dir = Path(out_dir).expanduser().resolve()
    _check_out_dir(out_dir)
    gen = generation_config(data_cfg)
    n = int(data_cfg.n_base)
    kinds = AN.assign_types(n, data_cfg.anomaly_rate, data_cfg.anomaly_mix, data_cfg.seed)
    splits = split_ids(n, data_cfg.split, data_cfg.seed)
    train = set(splits["train"])
    tmp = staging_dir(out_dir)
    t0 = time.time()
    try:
        removed = clean_leftovers(out_dir)
        with _exclusive(tmp, out_dir):
            if progress and removed:
                print(f"removed {len(removed)} leftover folder(s) of killed builds: "
                      f"{', '.join(q.name for q in removed)}")
            done = _open_staging(tmp, _build_state(gen))
            done = {i: r for i, r in done.items() if i < n}
            todo = [i for i in range(n) if i not in done]
            if progress and done:
                print(f"resuming the build in {tmp}: {len(done)} of {n} base clips already made")
            _make_clips(todo, gen, kinds, tmp, done, workers or data_cfg.workers, progress)
            _finish(tmp, out_dir, data_cfg, gen, splits, train, done)
    except OSError as e:
        if is_write_fault(e, tmp, out_dir, out_dir.parent) or str(e.filename or "").startswith(str(tmp)):
            kept = (f"the clips finished so far stay in {tmp} so that rerunning resumes the build "
                    f"(delete that folder to start over)" if (tmp / ".done").is_dir() else None)
            raise write_error(out_dir, e, kept) from e     # name the user's folder, not the staging one
        raise
    if progress:
        print(f"wrote {sum(len(r['meta']) for r in done.values())} motions to {out_dir} in {time.time() - t0:.1f} s")
    return out_dir


def _make_clips(todo: list[int], gen: dict, kinds, tmp: Path, done: dict, workers: int, progress: bool) -> None:
    workers = max(1, min(int(workers), os.cpu_count() or 1, len(todo) or 1))
    jobs = [(i, gen, kinds[i]) for i in todo]
    bar = tqdm(total=len(todo), desc="generating motions", unit="clip", disable=not progress)
    try:
        if workers == 1:
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                _collect(todo, map(make_files, jobs), tmp, done, bar)
            finally:
                torch.set_num_threads(threads)
        else:
            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
            with ctx.Pool(workers, initializer=_init_worker) as pool:
                _collect(todo, pool.imap(make_files, jobs, chunksize=4), tmp, done, bar)
    finally:
        bar.close()


def _finish(tmp: Path, out_dir: Path, data_cfg, gen: dict, splits: dict, train: set, done: dict) -> None:
    """Mean/Std, split files and metadata from the clip records, then the rename into place."""
    meta = {k: v for i in sorted(done) for k, v in done[i]["meta"].items()}
    train_sums = [(s[0], np.asarray(s[1]), np.asarray(s[2])) for i in sorted(done) if i in train
                  for _, s in sorted(done[i]["sums"].items())]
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
    shutil.rmtree(tmp / ".done")
    (tmp / "build.json").unlink()
    if out_dir.is_dir():
        out_dir.rmdir()                                 # empty (checked); rename needs the name free
    os.rename(tmp, out_dir)


def _collect(todo: list[int], results, tmp: Path, done: dict, bar) -> None:
    """Write each clip's files, then its record (the commit point: a clip without one is made again)."""
    for i, res in zip(todo, results):
        for rel, data in res["files"].items():
            atomic_write_bytes(tmp / rel, data, fsync=False)
        rec = {"meta": res["meta"], "sums": {k: [int(v[0]), v[1].tolist(), v[2].tolist()]
                                             for k, v in res["sums"].items()}}
        text = json.dumps(_to_jsonable(rec))
        atomic_write_bytes(tmp / ".done" / f"{i:06d}.json", text.encode(), fsync=False)
        done[i] = json.loads(text)                      # exactly what a resumed build reads back
        bar.update(1)
