"""The render job: every clip x 4 views into videos/<ID>.npy (uint8, (4, F, H, W, 3)), resumable and shardable.

    motionduet-lite render --profile lite                 # all clips, cfg.render.workers processes
    motionduet-lite render --profile lite --shard 0/2     # this machine renders clips 0, 2, 4, ... of the sorted ids
    motionduet-lite render --profile smoke --preview 4    # plus GIF previews of 4 clips (2 x 2 views)

Each worker process owns one Renderer (one pyvista plotter) for its whole life, loads one clip at a time,
writes its video atomically and returns only a small record, so memory stays bounded whatever the set size.
The parent keeps the manifest ({"config", "clips": {ID: {"sha256", "frames", "shape", "source_sha256"}}}),
written atomically every few seconds: an interrupted job rerun skips every clip already in the manifest whose
file exists and whose inputs (joints file and anomaly tag: source_sha256) are unchanged, so a regenerated
dataset re-renders only what changed; rendering is deterministic, so the result is byte-identical to an
uninterrupted run.

Workers always run as separate processes, forked from a server process that has imported the render code
but never opened OpenGL, so the job's own process holds no GL context. A worker that dies (an abort inside
VTK / Mesa shows as `corrupted double-linked list`, exit code 134) is replaced with a logged warning and its
clips are rendered again; finished clips are kept. Worker processes end with os._exit, so no GL teardown runs
at interpreter shutdown either.

Skinning-error anomalies (metadata tag type "skinning_error") are applied here, at render time.

The bytes do not depend on the processor (docs/reproducibility.md#renders-across-processors). To see which
clips two machines rendered differently, not only that the digest differs: `write_clip_hashes(manifest,
"videos_sha256.txt.gz")` writes one '<clip id> <12 hex of the video sha256>' line per clip, and
`compare_clip_hashes(a, b)` counts and names the clips that differ.
Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import argparse
import dataclasses
import gzip
import hashlib
import io as _io
import json
import logging
import multiprocessing as mp
import signal
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from .. import config as config_mod
from .. import paths, synth
from .. import skeleton as sk
from ..dataset import load_joints
from ..io import atomic_path, atomic_write_bytes, load_json, load_npy, save_json, sha256_bytes
from . import appearance as A
from .body import build_body
from .cameras import make_cameras
from .renderer import Renderer, headless
from .skinning import skin_motion, skinning_weights

RESUMES = True   # an interrupted job skips the clips already in its manifest (cli.py's Ctrl-C message)
# Bumped whenever the render code changes the bytes of a clip (2: the processor-independent maths of
# docs/reproducibility.md#renders-across-processors), so a manifest written by older code is not resumed into
# a mix of old and new videos
RENDER_CODE_VERSION = 2
MAX_RESTARTS = 3  # worker deaths in a row, with no clip finished between them, before the job gives up
log = logging.getLogger(__name__)
_W: dict = {}   # per-process worker state: renderer, body, weights, cfg, data root, metadata, appearance set
APPEARANCE_FIELDS = ("appearance", "held_out", "appearance_seed", "hue_gap", "saturation", "value", "patterns",
                     "pattern_period", "skin_tone", "light_elevation_deg", "light_intensity", "ambient",
                     "camera_distance_range", "camera_elevation_deg", "camera_aim_range", "floors", "backgrounds")
HELD_OUT_DIR = "held_out"   # <renders>/held_out/: the test clips again, under appearance.HELD_OUT


def sample_frames(T: int, F: int) -> np.ndarray:
    """F frame indices spread uniformly over a T-frame motion (repeats when T < F). (F,) int."""
    if T < 1:
        raise ValueError(f"motion has {T} frames; expected at least 1")
    return np.round(np.linspace(0, T - 1, F)).astype(np.int64)


def dataset_root(cfg, root: str | Path | None = None) -> Path:
    """The HumanML3D-layout folder of a Config (or a profile name) to render and clean: `root`, else
    cfg.data.root, else synth.ensure_dataset(cfg) (the embedded dataset with cfg's data section)."""
    cfg = config_mod.resolve(cfg)
    root = root or cfg.data.root
    if root:
        root = Path(root).expanduser()
        if not (root / "new_joints").is_dir():
            raise FileNotFoundError(f"{root}: expected a HumanML3D-layout folder with new_joints/")
        return root
    return Path(synth.ensure_dataset(cfg))


def load_metadata(root: Path) -> dict:
    """metadata.json's clips (anomaly tags); a user's own HumanML3D folder without one has no tags."""
    p = Path(root) / "metadata.json"
    return load_json(p).get("clips", {}) if p.is_file() else {}


def clip_ids(root: Path) -> list[str]:
    p = Path(root) / "all.txt"
    ids = p.read_text().split() if p.is_file() else [q.stem for q in (Path(root) / "new_joints").glob("*.npy")]
    return sorted(set(ids))


def parse_shard(text: str | None) -> tuple[int, int]:
    if not text:
        return 0, 1
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard: expected k/N with 0 <= k < N, e.g. 0/2; got {text!r}") from None
    if not 0 <= k < n:
        raise ValueError(f"--shard: expected k/N with 0 <= k < N, got {text!r}")
    return k, n


# ---------------------------------------------------------------------------------------------------- worker
def init_worker(render_cfg: dict, root: str, out: str, subprocess: bool = False, appearances: str = "") -> None:
    """Set up this process's renderer. subprocess=True (a job's worker): Ctrl-C is left to the parent,
    which stops the job after the clips in flight. appearances: "" (the config's render.appearance) or
    "held_out" (every clip under its appearance.held_out entry)."""
    if subprocess:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    cfg = config_mod.RenderConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in render_cfg.items()})
    body = build_body()
    _W.update(cfg=cfg, body=body, weights=skinning_weights(body), root=Path(root), out=Path(out),
              meta=load_metadata(Path(root)), renderer=Renderer(body, cfg.resolution, cfg.backend),
              appearances=appearances or cfg.appearance)


def clip_appearance(cfg, clip_id: str, appearances: str | None = None):
    """The appearance.Appearance a clip is rendered with (None: the fixed one). appearances: "fixed",
    "varied" (drawn from cfg's ranges by the clip id) or "held_out"; default cfg.appearance."""
    mode = appearances or cfg.appearance
    if mode == "fixed":
        return None
    if mode == "varied":
        return A.draw(cfg, clip_id)
    if mode == "held_out":
        return A.held_out(cfg, clip_id)
    raise ValueError(f"appearances: expected fixed, varied or held_out, got {mode!r}")


def render_motion(joints: np.ndarray, anomaly: dict | None = None, state: dict | None = None, appearance=None):
    """Render one motion (T, 22, 3) with the worker state: returns (video (C, F, H, W, 3) uint8, frames (F,)).
    appearance: an appearance.Appearance (its colours, light, floor, background and cameras), or None for the
    fixed look and cfg's cameras."""
    s = state or _W
    cfg = s["cfg"]
    sk.check_joints(joints)
    idx = sample_frames(len(joints), cfg.n_frames)
    sub = joints[idx]
    verts, normals = skin_motion(s["body"], s["weights"], sub, anomaly, normals=True)       # (F, V, 3) each
    if appearance is None:
        cams = make_cameras(sub[:, 0], cfg.views, cfg.camera_distance, cfg.camera_height, cfg.fov_deg,
                            cfg.track_root)
    else:
        cams = A.appearance_cameras(sub[:, 0], appearance, cfg)
    s["renderer"].set_appearance(appearance)
    s["renderer"].set_floor(float(joints[..., 1].min()) - cfg.sole)
    return s["renderer"].render_clip(verts, cams, normals), idx


def appearance_stills(render_cfg, pose: np.ndarray, appearances: list, view: str = "south",
                      resolution: int = 96) -> np.ndarray:
    """One picture of a pose (22, 3) under each appearance (appearance.Appearance, or None for the fixed look),
    seen from one camera of the rig: (N, H, W, 3) uint8. One renderer in this process (it opens GL here)."""
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (sk.N_JOINTS, 3):
        raise ValueError(f"pose: expected ({sk.N_JOINTS}, 3) joints, got {pose.shape}")
    if view not in render_cfg.views:
        raise ValueError(f"view: expected one of {list(render_cfg.views)}, got {view!r}")
    cfg = dataclasses.replace(render_cfg, n_frames=1, resolution=int(resolution))
    body = build_body()
    state = {"cfg": cfg, "body": body, "weights": skinning_weights(body),
             "renderer": Renderer(body, cfg.resolution, cfg.backend)}
    try:
        out = [render_motion(pose[None], None, state, appearance=a)[0][cfg.views.index(view), 0] for a in appearances]
    finally:
        state["renderer"].close()
    return np.stack(out)


def source_sha256(joints_bytes: bytes, anomaly) -> str:
    """What a clip's video depends on besides the config: its joints file and its anomaly tag."""
    return sha256_bytes(joints_bytes + json.dumps(anomaly, sort_keys=True).encode())


def render_clip_id(cid: str) -> dict:
    path = _W["root"] / "new_joints" / f"{cid}.npy"
    if not path.is_file():
        raise FileNotFoundError(f"clip {cid}: no joints at {path}")
    raw = path.read_bytes()
    anomaly = (_W["meta"].get(cid) or {}).get("anomaly")
    try:
        joints = load_joints(path)                # the dataset's loader: names the file when it is bad
        video, idx = render_motion(joints, anomaly, appearance=clip_appearance(_W["cfg"], cid, _W.get("appearances")))
    except ValueError as e:
        raise ValueError(f"clip {cid}: {e}") from None
    buf = _io.BytesIO()
    np.save(buf, video, allow_pickle=False)
    data = buf.getvalue()
    atomic_write_bytes(_W["out"] / "videos" / f"{cid}.npy", data)
    return {"id": cid, "sha256": sha256_bytes(data), "frames": idx.tolist(), "shape": list(video.shape),
            "source_sha256": source_sha256(raw, anomaly)}


# ---------------------------------------------------------------------------------------------------- parent
def videos_digest(render_root: str | Path) -> dict | None:
    """One SHA-256 over every rendered clip's video hash and the joints it was rendered from (the manifest's
    per-clip hashes), so two render folders can be compared byte for byte without reading the videos.
    {"clips": n, "digest": hex, "of": what was hashed}; None when render_root has no manifest yet."""
    manifest = Path(render_root) / "manifest.json"
    if not manifest.is_file():
        return None
    clips = load_json(manifest)["clips"]
    lines = "".join(f"{cid} {c['sha256']} {c['source_sha256']}\n" for cid, c in sorted(clips.items()))
    return {"clips": len(clips), "digest": hashlib.sha256(lines.encode()).hexdigest(),
            "of": "sha256 over sorted lines '<clip id> <video .npy sha256> <joints+anomaly sha256>'"}


CLIP_HASH_DIGITS = 12   # hex digits of each video's sha256 kept in a clip hash listing (48 bits: no collisions)
CLIP_HASHES_OF = "first {digits} hex digits of the sha256 of videos/<clip id>.npy"


def _clips_of(manifest) -> dict:
    """The per-clip records of a manifest dict, a manifest.json path or a render folder holding one."""
    if isinstance(manifest, dict):
        return manifest["clips"]
    path = Path(manifest)
    return load_json(path / "manifest.json" if path.is_dir() else path)["clips"]


def write_clip_hashes(manifest, path: str | Path, digits: int = CLIP_HASH_DIGITS) -> Path:
    """Write a compact per-clip listing of a render's video hashes: one line '<clip id> <first `digits` hex of
    the video's sha256>' per clip, sorted by id, after a '#' header line; gzip-compressed (with a fixed
    timestamp, so the same renders give the same bytes) when `path` ends in .gz. 4,000 clips: ~80 kB plain,
    ~40 kB gzip. manifest: a manifest dict, a manifest.json path or a render folder. Returns the path.

    Committed next to a render's digest (videos_digest), it says which clips another machine's render
    changed (compare_clip_hashes), not only that some did."""
    if not 4 <= digits <= 64:
        raise ValueError(f"digits: expected 4..64 hex digits of a sha256, got {digits}")
    clips = _clips_of(manifest)
    for cid in clips:
        if not cid or any(c.isspace() for c in cid) or cid.startswith("#"):
            raise ValueError(f"clip id {cid!r}: a listing line holds an id without spaces, not starting with '#'")
    lines = [f"# {CLIP_HASHES_OF.format(digits=digits)}\n"]
    lines += [f"{cid} {clips[cid]['sha256'][:digits]}\n" for cid in sorted(clips)]
    data = "".join(lines).encode()
    path = Path(path)
    if path.name.endswith(".gz"):
        data = gzip.compress(data, compresslevel=9, mtime=0)
    return atomic_write_bytes(path, data)


def read_clip_hashes(path: str | Path) -> dict[str, str]:
    """A listing written by write_clip_hashes (plain or .gz): {clip id: hex prefix}."""
    path = Path(path)
    data = path.read_bytes()
    if data[:2] == b"\x1f\x8b":                     # gzip magic, whatever the name says
        data = gzip.decompress(data)
    out = {}
    for n, line in enumerate(data.decode().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 2 or not all(c in "0123456789abcdef" for c in parts[1]):
            raise ValueError(f"{path}:{n}: expected '<clip id> <hex>', got {line!r}")
        out[parts[0]] = parts[1]
    return out


def compare_clip_hashes(a, b, show: int = 20) -> dict:
    """Which clips two renders rendered differently. a, b: listings (paths written by write_clip_hashes or
    {id: hex} dicts), manifests (dicts) or render folders. Hashes are compared on their common prefix length.

    Returns {"clips_a", "clips_b", "common", "differing" (count over common clips), "differing_ids" (the first
    `show`, sorted), "only_a", "only_b" (counts), "identical" (True when every common clip matches and neither
    side has extra clips)}."""
    ha, hb = _hash_listing(a), _hash_listing(b)
    common = sorted(ha.keys() & hb.keys())
    diff = []
    for cid in common:
        n = min(len(ha[cid]), len(hb[cid]))
        if ha[cid][:n] != hb[cid][:n]:
            diff.append(cid)
    only_a, only_b = len(ha.keys() - hb.keys()), len(hb.keys() - ha.keys())
    return {"clips_a": len(ha), "clips_b": len(hb), "common": len(common), "differing": len(diff),
            "differing_ids": diff[:show], "only_a": only_a, "only_b": only_b,
            "identical": not diff and not only_a and not only_b}


def _hash_listing(x) -> dict[str, str]:
    if isinstance(x, dict):
        if "clips" in x and isinstance(x["clips"], dict):                 # a manifest
            return {cid: c["sha256"] for cid, c in x["clips"].items()}
        return dict(x)
    path = Path(x)
    if path.is_dir() or path.suffix == ".json":
        return {cid: c["sha256"] for cid, c in _clips_of(path).items()}
    return read_clip_hashes(path)


def sources_digest(render_root: str | Path) -> str | None:
    """One SHA-256 over what a render was made from: every clip's id and the hash of its joints file and anomaly
    tag (the manifest's source_sha256), not the video bytes. Two machines rendering the same dataset agree on
    it whatever their processors' arithmetic; None when render_root has no manifest yet."""
    manifest = Path(render_root) / "manifest.json"
    if not manifest.is_file():
        return None
    clips = load_json(manifest)["clips"]
    lines = "".join(f"{cid} {c['source_sha256']}\n" for cid, c in sorted(clips.items()))
    return hashlib.sha256(lines.encode()).hexdigest()


def render_settings(cfg) -> dict:
    """The render settings a video depends on, without the machine's own (the data folder's path, the worker
    count) and without the render code's version: what two machines must agree on to share encoders."""
    return {k: v for k, v in job_config(cfg, Path(".")).items() if k not in ("data_root", "render_code")}


REFERENCE_CLIPS = 8     # clips kept as pixels beside shipped encoders, to measure how far another render is


def write_reference(render_root: str | Path, path: str | Path, n: int = REFERENCE_CLIPS) -> Path:
    """A small pixel sample of a render, saved beside weights trained on it: the videos of the first `n` clips
    by sorted id (uint8, all views and frames; 8 lite clips ~1.6 MB raw, a third of that compressed), as a
    .npz {"ids", "videos"}. compare_reference measures another render against it."""
    render_root = Path(render_root)
    ids = sorted(_clips_of(render_root))[:n]
    if not ids:
        raise ValueError(f"{render_root}: no rendered clips to keep as a reference")
    videos = np.stack([load_npy(render_root / "videos" / f"{cid}.npy") for cid in ids]).astype(np.uint8)
    buf = _io.BytesIO()
    np.savez_compressed(buf, ids=np.array(ids), videos=videos)
    return atomic_write_bytes(path, buf.getvalue())


def compare_reference(render_root: str | Path, reference: str | Path) -> dict:
    """How far a render's pixels are from a reference sample (write_reference), clip for clip:
    {"clips": n compared, "missing": clips of the reference this render lacks, "pixel_share": share of pixel
    values (channels) that differ, "max_abs_diff": the largest difference (0-255), "clips_differing": n}."""
    render_root = Path(render_root)
    with np.load(reference, allow_pickle=False) as z:
        ids, ref = [str(i) for i in z["ids"]], z["videos"]
    n_diff, n_all, worst, clips_diff, missing = 0, 0, 0, 0, []
    for cid, r in zip(ids, ref):
        f = render_root / "videos" / f"{cid}.npy"
        if not f.is_file():
            missing.append(cid)
            continue
        v = load_npy(f)
        if v.shape != r.shape:
            raise ValueError(f"{f}: shape {v.shape}, the reference {reference} holds {r.shape} for {cid}")
        d = np.abs(v.astype(np.int16) - r.astype(np.int16))
        n_diff += int((d > 0).sum())
        n_all += d.size
        worst = max(worst, int(d.max()))
        clips_diff += bool(d.any())
    return {"clips": len(ids) - len(missing), "missing": missing, "pixel_share": n_diff / n_all if n_all else None,
            "max_abs_diff": worst, "clips_differing": clips_diff}


def manifest_path(out: Path, shard: tuple[int, int]) -> Path:
    return out / ("manifest.json" if shard[1] == 1 else f"manifest-{shard[0]}-of-{shard[1]}.json")


def job_config(cfg, root: Path, appearances: str = "") -> dict:
    """The settings every video depends on (per-clip inputs are tracked by source_sha256 instead).

    The worker count and held_out never change a video's bytes, and with render.appearance="fixed" neither do
    the appearance ranges: those fields are left out then, so a fixed render's settings (and their hash, the
    key shipped encoders are reused on) are what they were before appearances existed. appearances="held_out"
    (the <renders>/held_out/ folder) adds the held-out set's version."""
    skip = {"workers", "held_out"} | (set(APPEARANCE_FIELDS) if cfg.render.appearance == "fixed" else set())
    render = {k: v for k, v in dataclasses.asdict(cfg.render).items() if k not in skip}
    out = {"render": render, "data_root": str(root), "render_code": RENDER_CODE_VERSION}
    if cfg.render.appearance != "fixed" or appearances == "held_out":
        out["appearance_code"] = A.APPEARANCE_VERSION
    if appearances == "held_out":
        out["appearances"] = "held_out"
    return json.loads(json.dumps(out))   # as read back (tuples -> lists)


def current_sources(root: Path, ids: list[str], meta: dict) -> dict[str, str]:
    """source_sha256 of each clip as the dataset is now (a regenerated dataset changes them)."""
    out = {}
    for c in ids:
        p = Path(root) / "new_joints" / f"{c}.npy"
        out[c] = source_sha256(p.read_bytes(), (meta.get(c) or {}).get("anomaly")) if p.is_file() else None
    return out


def run_job(cfg="lite", overrides=None, root=None, out=None, shard=(0, 1), workers=None,
            limit: int | None = None, force: bool = False, progress: bool = True) -> dict:
    """Render every clip of a shard that is not done yet (cfg: a Config, or a profile name and overrides).
    Returns the manifest dict.

    A manifest made with another render config or dataset is an error unless `force`, which starts over;
    with the same config the job resumes (finished clips skipped) whatever `force` says. With
    render.held_out, the shard's test clips (test.txt) are then rendered again under the held-out appearances
    into <out>/held_out/ (its own manifest, resumed the same way).
    """
    cfg = config_mod.resolve(cfg, overrides)
    config_mod.check_option("--limit", limit, 0)
    config_mod.check_option("--workers", workers, 1)
    root = dataset_root(cfg, root)
    out = Path(out) if out else paths.stage_dir(cfg.profile, "renders")
    if cfg.render.held_out:
        A.check_held_out(cfg.render)          # before any work: the ranges must leave the held-out set out
    ids = clip_ids(root)[shard[0]::shard[1]]
    manifest = _run_set(cfg, root, out, shard, ids, workers, limit, force, progress, "")
    if cfg.render.held_out:
        test = set((root / "test.txt").read_text().split()) if (root / "test.txt").is_file() else set()
        if not test:
            raise FileNotFoundError(f"render.held_out: {root / 'test.txt'} lists no test clips to render")
        _run_set(cfg, root, out / HELD_OUT_DIR, shard, [c for c in ids if c in test], workers, limit, force,
                 progress, "held_out")
    return manifest


def _run_set(cfg, root: Path, out: Path, shard, ids: list[str], workers, limit, force, progress,
             appearances: str) -> dict:
    """run_job's work for one output folder: the clips `ids` under `appearances` ("" or "held_out")."""
    profile = cfg.profile
    (out / "videos").mkdir(parents=True, exist_ok=True)
    mpath = manifest_path(out, shard)
    jcfg = job_config(cfg, root, appearances)
    manifest = {"config": jcfg, "clips": {}}
    if mpath.is_file():
        old = load_json(mpath)
        if old.get("config") != jcfg and not force:
            raise ValueError(f"{mpath} was made with another render config, render code version or dataset; "
                             f"rerun with --force to re-render, or choose another --out")
        if old.get("config") == jcfg:
            manifest["clips"] = old.get("clips", {})
    if limit is not None:
        ids = ids[:limit]
    sources = current_sources(root, ids, load_metadata(root))
    done = manifest["clips"]
    todo = [c for c in ids if c not in done or done[c].get("source_sha256") != sources[c]
            or not (out / "videos" / f"{c}.npy").is_file()]       # new, changed (regenerated data) or lost
    saved = dataclasses.asdict(cfg.render)      # a fixed render's file lists the fields it always listed
    save_json(out / "render_config.json", {k: v for k, v in saved.items()
                                           if cfg.render.appearance != "fixed" or k not in APPEARANCE_FIELDS})
    n_workers = max(1, min(workers or cfg.render.workers, len(todo) or 1))
    bar = tqdm(total=len(todo), desc=f"render {profile}{' held-out' if appearances else ''} shard "
                                    f"{shard[0]}/{shard[1]}", unit="clip",
               disable=not progress, smoothing=0.05)
    last = time.time()

    def record(rec):
        nonlocal last
        manifest["clips"][rec.pop("id")] = rec
        bar.update(1)
        if time.time() - last > 5:
            _flush(mpath, manifest)
            last = time.time()

    args = (dataclasses.asdict(cfg.render), str(root), str(out), True, appearances)
    try:
        if todo:
            render_in_workers(todo, args, n_workers, record, cfg.render.backend)
    finally:
        bar.close()
        _flush(mpath, manifest)
    changed = [c for c in todo if manifest["clips"].get(c, {}).get("source_sha256") != sources[c]]
    if changed:   # the manifest says what was really rendered, so a rerun re-renders exactly these
        raise ValueError(f"the dataset at {root} changed while rendering ({len(changed)} clips, e.g. {changed[0]}; "
                         f"was it regenerated?); rerun the same command to re-render them")
    return manifest


class RenderWorkerDied(ChildProcessError):
    """Render workers kept dying without finishing a clip (not a rare abort: something deterministic)."""


def worker_context(backend: str = "egl"):
    """The start method for render workers: forkserver, whose server imports the render code once and never
    opens OpenGL, so starting or replacing a worker is a fork of a clean process (spawn where unavailable)."""
    headless(backend)             # the window class must be in the environment the server inherits
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["motionduet_lite.render.job", "motionduet_lite.render.body",
                                "motionduet_lite.render.skinning", "motionduet_lite.render.cameras", "pyvista"])
    return ctx


def render_in_workers(todo: list[str], init_args: tuple, n_workers: int, record, backend: str = "egl") -> None:
    """Render `todo` in `n_workers` processes, passing each clip's record to `record` as it finishes.

    A worker that dies takes the pool with it: the pool is started again for the clips not finished, with a
    logged warning. MAX_RESTARTS deaths in a row without a finished clip raise RenderWorkerDied.
    """
    ctx = worker_context(backend)
    pending, deaths = list(todo), 0
    while pending:
        finished: set[str] = set()
        broken = False
        pool = ProcessPoolExecutor(n_workers, mp_context=ctx, initializer=init_worker, initargs=init_args)
        futures = {}
        try:
            futures = {pool.submit(render_clip_id, c): c for c in pending}
            for f in as_completed(futures):
                try:
                    rec = f.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                finished.add(futures[f])
                record(rec)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            for f, c in futures.items():   # after an error: keep the clips that workers still finished
                if c not in finished and f.done() and not f.cancelled() and f.exception() is None:
                    finished.add(c)
                    record(f.result())
        pending = [c for c in pending if c not in finished]
        if not broken or not pending:
            break
        deaths = 0 if finished else deaths + 1
        if deaths > MAX_RESTARTS:
            raise RenderWorkerDied(f"render workers died {deaths} times in a row without finishing a clip "
                                   f"({len(pending)} clips left, e.g. {pending[0]}); finished clips are kept")
        log.warning("render: a worker process died (e.g. an abort inside VTK/Mesa); %d clips finished since the "
                    "last start are kept, starting a new worker for the %d left", len(finished), len(pending))


def _flush(mpath: Path, manifest: dict) -> None:
    manifest["clips"] = dict(sorted(manifest["clips"].items()))
    save_json(mpath, manifest)


def merge_shards(out: Path) -> Path:
    """Merge manifest-k-of-N.json files into manifest.json (after every shard finished)."""
    parts = sorted(Path(out).glob("manifest-*-of-*.json"))
    if not parts:
        raise FileNotFoundError(f"{out}: no shard manifests (manifest-k-of-N.json) to merge")
    merged = {"config": load_json(parts[0])["config"], "clips": {}}
    for p in parts:
        m = load_json(p)
        if m["config"] != merged["config"]:
            raise ValueError(f"{p} was rendered with another config than {parts[0]}")
        merged["clips"].update(m["clips"])
    _flush(Path(out) / "manifest.json", merged)
    return Path(out) / "manifest.json"


def write_previews(out: Path, ids: list[str], fmt: str = "gif", fps: int = 8) -> list[Path]:
    """2 x 2 grids of the four views as GIF or MP4 in <out>/previews/."""
    import imageio.v2 as imageio
    written = []
    for cid in ids:
        v = load_npy(out / "videos" / f"{cid}.npy")                     # (C, F, H, W, 3)
        if v.shape[0] < 4:
            grid = np.concatenate(list(v), axis=2)
        else:
            grid = np.concatenate([np.concatenate([v[0], v[1]], 2), np.concatenate([v[2], v[3]], 2)], 1)
        p = out / "previews" / f"{cid}.{fmt}"
        with atomic_path(p) as tmp:                      # ffmpeg writes to a path: write aside, then rename
            if fmt == "gif":
                imageio.mimwrite(tmp, list(grid), format="GIF", duration=1000 / fps, loop=0)
            else:
                imageio.mimwrite(tmp, list(grid), format="FFMPEG", fps=fps, macro_block_size=1)
        written.append(p)
    return written


# ---------------------------------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=config_mod.PROFILE_NAMES)
    p.add_argument("--root", default=None, help="HumanML3D-layout folder (default: the embedded dataset)")
    p.add_argument("--out", default=None, help="output folder (default: .cache/<profile>/renders)")
    p.add_argument("--shard", default=None, help="k/N: render every N-th clip starting at k")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--limit", type=int, default=None, help="render at most this many clips (of the shard)")
    p.add_argument("--force", action="store_true",
                   help="re-render everything when the config or dataset changed (otherwise: an error); "
                        "an unchanged job always resumes")
    p.add_argument("--merge", action="store_true", help="merge shard manifests into manifest.json and exit")
    p.add_argument("--preview", type=int, default=0, help="also write previews of this many clips")
    p.add_argument("--preview-format", default="gif", choices=("gif", "mp4"))
    config_mod.add_set_argument(p, "SECTION.FIELD=VALUE", "render.resolution=128")


def run(args) -> int:
    out = Path(args.out) if args.out else paths.stage_dir(args.profile, "renders")
    if args.merge:
        print(merge_shards(out))
        return 0
    shard = parse_shard(args.shard)
    t0 = time.time()
    m = run_job(config_mod.load(args.profile, args.set), None, args.root, out, shard, args.workers, args.limit,
                args.force)
    print(f"{len(m['clips'])} clips in {manifest_path(out, shard)} ({time.time() - t0:.1f} s)")
    if args.preview:
        for p in write_previews(out, sorted(m["clips"])[:args.preview], args.preview_format):
            print(p)
    return 0
