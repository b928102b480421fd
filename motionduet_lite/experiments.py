"""The training and evaluation stages behind every table: VAE, evaluator, the denoiser grid, results.

    motionduet-lite reproduce --profile lite --only vae evaluator denoisers tables

Stages (each resumes: checkpoints every few hundred steps through train.py, results written atomically, a run
whose result file exists with the same config hash is skipped):

    vae         the MLD motion VAE on the training split (T2M loader: sub-segments, unit-length crops), with
                length-bucketed batches (the padded length sets the cost; a batch of similar lengths wastes none)
    evaluator   the T2M evaluator, T2M's two stages (eval/training.py), on the training split, then frozen
    denoisers   the bank (latent mu of every training item, its captions' text features, the three encoders'
                video features), then every run of `grid(cfg)`: train, then evaluate its rows with
                eval/protocol.py on the test set (or the cleaning-filtered test set) and write one result JSON
                per row to <cache>/<profile>/runs/results (the format of eval/tables.py). Runs go to
                `exp.workers` processes with one torch thread each.
    extras      the parameter table and the inference-time measurement (kind "params" / "inference")

Folders are keyed by a hash of everything that shapes them (config sections, the data's and the VAE's hashes),
so a changed setting trains a new folder instead of reusing a stale one.
Walkthrough: notebooks/08_training.ipynb (training, resume), notebooks/09_ablation_tables.ipynb (results).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import random
import time
from pathlib import Path

import numpy as np
import torch

from . import config as C
from . import io as mio
from . import paths


# ---- shared helpers --------------------------------------------------------------------------------------------
def _cfg(profile: str, overrides) -> C.Config:
    return C.load(profile, overrides)


def data_root(cfg: C.Config) -> Path:
    """The dataset folder: data.root when given (a real HumanML3D), else the embedded one (built if missing)."""
    if cfg.data.root:
        return Path(cfg.data.root)
    from . import synth
    return synth.ensure_dataset(cfg.profile, _section_overrides(cfg, "data"))


def _section_overrides(cfg: C.Config, section: str) -> list[str]:
    """`section.field=value` strings that rebuild cfg.<section> from its profile defaults (for ensure_dataset)."""
    base = getattr(C.load(cfg.profile), section)
    out = []
    for f in dataclasses.fields(base):
        v = getattr(getattr(cfg, section), f.name)
        if v != getattr(base, f.name):
            out.append(f"{section}.{f.name}=" + (",".join(map(str, v)) if isinstance(v, tuple) else str(v)))
    return out


def root_hash(root: Path) -> str:
    """Identity of a dataset folder: its split lists and Mean/Std (the generator writes them last)."""
    h = hashlib.sha256()
    for name in ("train.txt", "test.txt", "Mean.npy", "Std.npy"):
        p = Path(root) / name
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def _rank() -> int:
    from .train import rank_and_world
    return rank_and_world()[0]


def _barrier() -> None:
    """Wait for every torchrun process (a no-op in a single process)."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        torch.distributed.barrier()


def _threads(n: int = 1) -> None:
    torch.set_num_threads(n)


class LengthBuckets:
    """Batches of items with similar lengths: sort by length, take a random window of `batch_size` neighbours.

    The VAE's cost grows with the padded length (attention is quadratic in it); T2M's loader pads every batch to
    196 frames. Items are still all visited with equal probability (up to the window edges).
    """

    def __init__(self, lengths: list[int], batch_size: int, seed: int = 0):
        if not lengths:
            raise ValueError("LengthBuckets: no items")
        self.order = np.argsort(np.asarray(lengths), kind="stable")
        self.batch_size = min(batch_size, len(lengths))
        self.seed = seed

    def sample(self, step: int) -> np.ndarray:
        """Indices of the batch of `step` (a function of (seed, step), so a resumed run draws the same batches)."""
        rng = np.random.default_rng([self.seed, step])
        start = int(rng.integers(0, len(self.order) - self.batch_size + 1))
        return self.order[start:start + self.batch_size]


# ---- stage: VAE ----------------------------------------------------------------------------------------------------
def vae_dir(cfg: C.Config, root: Path) -> Path:
    key = mio.config_hash({"vae": cfg.vae, "data": root_hash(root)})
    return paths.stage_dir(cfg.profile, "runs") / "vae" / key


def train_vae(cfg: C.Config, progress: bool = True):
    """Train (or resume, or load) the motion VAE. Returns (vae in eval mode, checkpoint folder, history)."""
    from .dataset import HumanML3D, collate
    from .models import MotionVAE, vae_training_step
    from .train import rank_and_world, train

    root = data_root(cfg)
    folder = vae_dir(cfg, root)
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, seed=cfg.data.seed)
    buckets = LengthBuckets([len(m) for _, m, _ in ds.items], cfg.vae.batch_size, seed=cfg.data.seed)
    torch.manual_seed(cfg.data.seed)                                  # the same init in any process
    vae = MotionVAE(cfg.vae)
    rank, world = rank_and_world()

    def step_loss(step):
        ds.rng.seed(step)                                             # crops / captions follow the step
        idx = buckets.sample(step)[rank::world]                       # this process's share (torchrun)
        b = collate([ds[int(i)] for i in idx])
        return vae_training_step(vae, {"motion": b["motion"], "lengths": b["length"]})

    history = train(vae, step_loss, cfg.vae.steps, cfg.vae.lr, folder / "ckpt", cfg.vae, save_every=100,
                    seed=cfg.data.seed, warmup=min(100, cfg.vae.steps // 10), desc="VAE", progress=progress)
    return vae.eval(), folder, history


def stage_vae(profile: str, overrides) -> dict:
    cfg = _cfg(profile, overrides)
    _threads(max(1, cfg.exp.workers))
    t0 = time.perf_counter()
    vae, folder, history = train_vae(cfg)
    rec = [v for v in history.get("rec", []) if v is not None]
    return {"folder": str(folder), "steps": len(history["step"]), "seconds": round(time.perf_counter() - t0, 1),
            "rec_first": rec[0] if rec else None, "rec_last": float(np.mean(rec[-20:])) if rec else None}


# ---- stage: evaluator ----------------------------------------------------------------------------------------------
def evaluator_dir(cfg: C.Config, root: Path) -> Path:
    key = mio.config_hash({"eval": cfg.eval, "data": root_hash(root), "max_frames": cfg.data.max_frames})
    return paths.stage_dir(cfg.profile, "runs") / "evaluator" / key


def word_vectorizer(cfg: C.Config):
    """MiniLM word vectors (eval/words.py); for word_dim 300 a GloVe folder under data.root/glove (official T2M)."""
    from .eval import words
    if cfg.eval.word_dim == 300:
        glove = Path(cfg.data.root or ".") / "glove"
        if not glove.is_dir():
            raise FileNotFoundError(f"eval.word_dim=300 needs T2M's GloVe files in {glove} (our_vab_*.npy/.pkl)")
        return words.GloVeVectorizer(glove)
    return words.WordVectorizer()


def train_or_load_evaluator(cfg: C.Config, progress: bool = True):
    """The frozen evaluator of this profile: loaded when trained before, else trained now. Returns (model, folder)."""
    from .dataset import HumanML3D, dataloader
    from .eval import evaluator as E
    from .eval.training import WithWords, train_evaluator

    root = data_root(cfg)
    folder = evaluator_dir(cfg, root)
    if (folder / "evaluator.json").is_file():
        return E.load(folder), folder
    t0 = time.perf_counter()
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, seed=cfg.eval.seed)
    loader = WithWords(dataloader(ds, cfg.eval.batch_size, shuffle=True, seed=cfg.eval.seed, drop_last=True),
                       word_vectorizer(cfg), cfg.eval.max_text_len)
    model, history = train_evaluator(loader, cfg.eval)
    mio.save_json(folder / "history.json", history, indent=None)
    E.save(model, folder, {"seconds": round(time.perf_counter() - t0, 1), "train_items": len(ds),
                           "data": root_hash(root)})
    return model, folder


def stage_evaluator(profile: str, overrides) -> dict:
    cfg = _cfg(profile, overrides)
    _threads(max(1, cfg.exp.workers))
    model, folder = train_or_load_evaluator(cfg)
    history = mio.load_json(folder / "history.json") if (folder / "history.json").is_file() else []
    last = [h["loss"] for h in history if h["stage"] == "contrastive"][-50:]
    return {"folder": str(folder), "params": model.parameter_counts(),
            "contrastive_loss_last": float(np.mean(last)) if last else None}


# ---- the bank: what every denoiser run trains on -----------------------------------------------------------------
ENCODER_KEYS = {"finetuned": "encoder:big_finetuned", "pretrained": "encoder:big_zeroshot",
                "distilled": "encoder:small_distilled"}


def _base_id(item_id: str) -> str:
    return item_id.split("#")[0]


def view_of(item_id: str, n_views: int) -> int:
    """The camera a test item's video comes from: fixed per item (a hash), so every camera is tested."""
    return int(hashlib.sha256(item_id.encode()).hexdigest()[:8], 16) % n_views


class Bank:
    """Training latents and text features, built once from the frozen VAE and text encoder.

    latent (N, n, d): VAE mu of every training item (whole clips and sub-segments, no crop);
    item_ids / lengths (N,); captions: item k's caption texts are texts[cap_index[cap_off[k]:cap_off[k+1]]];
    text (U, Dt): pooled features of every unique caption of the train and test splits (`text_for`).
    """

    FILES = ("bank.safetensors", "bank.json")

    def __init__(self, tensors: dict, meta: dict, folder: Path):
        self.latent, self.cap_off, self.cap_index, self.text = (tensors[k] for k in ("latent", "cap_off",
                                                                                      "cap_index", "text"))
        self.item_ids, self.lengths, self.texts = meta["item_ids"], meta["lengths"], meta["texts"]
        self.mean, self.std = np.asarray(meta["mean"], np.float32), np.asarray(meta["std"], np.float32)
        self.meta, self.folder = meta, folder
        self._row = {t: i for i, t in enumerate(self.texts)}

    def text_for(self, captions: list[str]) -> torch.Tensor:
        missing = [c for c in captions if c not in self._row]
        if missing:
            raise KeyError(f"bank {self.folder}: no text feature for caption(s) {missing[:3]} (rebuild the bank)")
        return self.text[[self._row[c] for c in captions]]

    @classmethod
    def load(cls, folder: Path) -> "Bank":
        from safetensors.torch import load_file
        return cls(load_file(str(folder / "bank.safetensors")), mio.load_json(folder / "bank.json"), folder)


@torch.no_grad()
def build_bank(cfg: C.Config, vae, vae_folder: Path, progress: bool = True) -> Bank:
    """Encode every training item with the VAE (mu) and every caption with the text encoder; cached by hash."""
    from safetensors.torch import save
    from tqdm.auto import tqdm

    from .dataset import HumanML3D
    from .encoders.text import load_text_encoder

    root = data_root(cfg)
    key = mio.config_hash({"vae": vae_folder.name, "text": cfg.text, "data": root_hash(root),
                           "frames": [cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length]})
    folder = paths.stage_dir(cfg.profile, "runs") / "bank" / key
    if _rank() > 0:                                                   # torchrun: rank 0 builds, the others load
        _barrier()
        return Bank.load(folder)
    if all((folder / f).is_file() for f in Bank.FILES):
        _barrier()
        return Bank.load(folder)
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                   random_crop=False)
    test = HumanML3D(root, "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                     random_crop=False)
    u = cfg.data.unit_length
    lengths = [len(m) // u * u for _, m, _ in ds.items]
    latent = torch.zeros(len(ds.items), *vae.latent_shape)
    order = np.argsort(lengths)
    for s in tqdm(range(0, len(order), 64), desc="bank: VAE latents", disable=not progress, leave=False):
        idx = order[s:s + 64]
        T = max(lengths[i] for i in idx)
        x = torch.zeros(len(idx), T, vae.n_feats)
        for k, i in enumerate(idx):
            m = ds.items[i][1][:lengths[i]]
            x[k, :len(m)] = torch.from_numpy((m - ds.mean) / ds.std)
        latent[torch.as_tensor(idx)] = vae.encode(x, torch.as_tensor([lengths[i] for i in idx]), sample=False)[0]
    texts = sorted({c.text for d in (ds, test) for _, _, caps in d.items for c in caps})
    row = {t: i for i, t in enumerate(texts)}
    cap_off, cap_index = [0], []
    for _, _, caps in ds.items:
        cap_index += [row[c.text] for c in caps]
        cap_off.append(len(cap_index))
    text = torch.as_tensor(load_text_encoder(cfg.text).encode(texts).pooled).float()
    tensors = {"latent": latent.contiguous(), "cap_off": torch.tensor(cap_off), "cap_index": torch.tensor(cap_index),
               "text": text.contiguous()}
    meta = {"item_ids": [cid for cid, _, _ in ds.items], "lengths": lengths, "texts": texts,
            "mean": ds.mean.tolist(), "std": ds.std.tolist(), "vae": str(vae_folder), "data": str(root),
            "latent_std": float(latent.std()), "latent_mean": float(latent.mean())}
    mio.atomic_write_bytes(folder / "bank.safetensors", save(tensors))
    mio.save_json(folder / "bank.json", meta, indent=None)            # last: marks the bank complete
    _barrier()
    return Bank(tensors, meta, folder)


def video_features(cfg: C.Config, encoder: str) -> tuple[dict[str, int], torch.Tensor, str]:
    """The cached features of one video encoder: ({clip id: row}, (N_clips, V, Tv, D) float32, tag)."""
    root = paths.stage_dir(cfg.profile, "encoders")
    index = mio.load_json(root / "features.json") if (root / "features.json").is_file() else {}
    if encoder not in index:
        raise FileNotFoundError(f"no {encoder!r} video features in {root}/features.json (run `motionduet-lite "
                                f"encoders all --profile {cfg.profile}` first); found {sorted(index)}")
    rows, feats = _read_features(str(root / index[encoder] / "features"))
    return rows, feats, index[encoder]


@functools.lru_cache(maxsize=4)
def _read_features(folder: str) -> tuple[dict[str, int], torch.Tensor]:
    """Every clip's feature file of a cache folder, read once per process (a grid worker runs many tasks).
    The folder name carries the encoder's and the renders' hashes, so its content never changes."""
    files = sorted(Path(folder).glob("*.npy"))
    if not files:
        raise FileNotFoundError(f"{folder}: no feature files")
    feats = torch.from_numpy(np.stack([np.load(f) for f in files]).astype(np.float32))
    return {f.stem: i for i, f in enumerate(files)}, feats


def video_rows(vid_rows: dict[str, int], item_ids) -> np.ndarray:
    """Row of each item's clip in a feature bank, -1 for none (sub-segment items "ID#k" have no video)."""
    return np.array([vid_rows.get(i, -1) if "#" not in i else -1 for i in item_ids])


# ---- the grid -------------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Run:
    """One trained denoiser and the result rows evaluated from it.

    rows: (result key, how it samples) with keys video (bool), mode (none | cfg | auto), and optionally
    omega / perturb / p (overriding the GuidanceConfig). Results of one run share replications and test batches.
    """
    name: str
    split: str                                  # "all" | "filtered" (the cleaning-filtered train and test sets)
    denoiser: dict                              # DenoiserConfig overrides
    encoder: str = "finetuned"                  # which encoder's features (fusion "none" ignores them)
    rows: tuple = ()
    aliases: dict = dataclasses.field(default_factory=dict)
    real_key: str | None = None                 # this run also writes the Real row of its test set under this key
    train_from: str | None = None               # evaluate the weights of another run (the guidance sweep)
    seed: int = 0                               # training seed (init, batches, noise); 0 = the grid's default


def _guidance_rows(cfg: C.Config) -> dict[str, list[tuple[str, dict]]]:
    """The auto-guidance sweep's rows, grouped by weak model (exp.sweep items), plus the CFG row under "cfg"."""
    from .eval.paper import CFG_KEY, guidance_key
    groups = {}
    for item in cfg.exp.sweep:
        kind, _, p = item.partition(":")
        groups[item] = [(guidance_key(kind, float(p), omega), {"video": True, "mode": "auto", "perturb": kind,
                                                                "p": float(p), "omega": omega})
                        for omega in cfg.exp.omegas]
    groups["cfg"] = [(CFG_KEY, {"video": True, "mode": "cfg"})]
    return groups


def grid(cfg: C.Config) -> list[Run]:
    """Every run behind the paper's tables (keys: eval/tables.py). Order = training order (slowest first)."""
    from .eval.paper import guidance_key, lambda_key
    from .models.fusion import FUSIONS

    g, base = cfg.guidance, {"video": True, "mode": cfg.guidance.mode}
    text_only = {"video": False, "mode": g.mode}
    bl = {"video": False, "mode": cfg.exp.baseline_guidance}
    dash = {"fusion": "duet", "dash_loss": "dash", "dash_weight": cfg.denoiser.dash_weight}
    best = guidance_key(g.perturb, g.p, g.omega)
    runs = [
        Run("ours_filtered", "filtered", dash, rows=(("ours_filtered", base), ("ours_filtered_text_only", text_only)),
            aliases={"ours_filtered": ["loss:dash", lambda_key(cfg.denoiser.dash_weight), best]}),
        Run("ours", "all", dash, rows=(("ours", base), ("ours_text_only", text_only)),
            aliases={"ours": [ENCODER_KEYS["finetuned"]]}),
        # the baselines also sample with the full model's auto-guidance: the paper compares MLD (CFG) with ours
        # (auto-guidance), so these extra rows separate the guidance from the model (in no paper table)
        Run("baseline", "all", {"fusion": "none"}, rows=(("baseline", bl), ("baseline_auto", text_only)),
            real_key="real"),
        Run("baseline_filtered", "filtered", {"fusion": "none"},
            rows=(("baseline_filtered", bl), ("baseline_filtered_auto", text_only)), real_key="real_filtered"),
        Run("encoder_zeroshot", "all", dash, "pretrained", rows=((ENCODER_KEYS["pretrained"], base),)),
        Run("encoder_distilled", "all", dash, "distilled", rows=((ENCODER_KEYS["distilled"], base),)),
    ]
    for name in FUSIONS:
        if name != "none":
            runs.append(Run(f"fusion:{name}", "filtered", {"fusion": name, "dash_loss": "none"},
                            rows=((f"fusion:{name}", base),)))
    for lam in cfg.exp.lambdas:
        if lam != cfg.denoiser.dash_weight:
            runs.append(Run(lambda_key(lam), "filtered", {**dash, "dash_weight": lam}, rows=((lambda_key(lam), base),)))
    for loss in ("infonce", "token"):
        runs.append(Run(f"loss:{loss}", "filtered", {**dash, "dash_loss": loss}, rows=((f"loss:{loss}", base),)))
    # training-seed replicas: the protocol's intervals cover sampling only, these show how much training moves
    for seed in cfg.exp.seeds:
        for r in [r for r in runs if r.name in ("baseline_filtered", "fusion:duet", "ours_filtered")]:
            runs.append(dataclasses.replace(r, name=f"{r.name}@seed{seed}", seed=seed, aliases={}, real_key=None,
                                            rows=tuple((f"{k}@seed{seed}", st) for k, st in r.rows[:1])))
    for item, rows in _guidance_rows(cfg).items():
        part = tuple((k, st) for k, st in rows if k != best)             # best = ours_filtered's own row
        if part:
            runs.append(Run(f"sweep:{item}", "filtered", dash, rows=part, train_from="ours_filtered"))
    if cfg.exp.runs:
        wanted = {r.strip() for r in cfg.exp.runs.split(",") if r.strip()}
        unknown = wanted - {r.name for r in runs}
        if unknown:
            raise ValueError(f"exp.runs: unknown run(s) {sorted(unknown)}; known: {', '.join(r.name for r in runs)}")
        runs = [r for r in runs if r.name in wanted]
    return runs


def find_run(profile: str, overrides, name: str) -> tuple[Run, Run]:
    """(the run called `name`, the run whose weights it uses) in the full grid (exp.runs ignored: a sweep may
    be selected without the run it reads)."""
    runs = {r.name: r for r in grid(C.load(profile, [o for o in overrides if not o.startswith("exp.runs=")]))}
    if name not in runs:
        raise ValueError(f"run {name!r}: expected one of {', '.join(runs)}")
    run = runs[name]
    return run, runs[run.train_from] if run.train_from else run


def _safe(name: str) -> str:
    return name.replace(":", "__").replace("+", "_")


def train_ids(cfg: C.Config, split: str) -> set[str] | None:
    """Clip IDs allowed in a split: None for "all", the cleaning stage's train_filtered.txt for "filtered"."""
    if split == "all":
        return None
    path = paths.stage_dir(cfg.profile, "clean") / "train_filtered.txt"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the filtered runs need the cleaning stage (motionduet-lite clean)")
    return set(path.read_text().split())


def kept_ids(cfg: C.Config) -> set[str]:
    path = paths.stage_dir(cfg.profile, "clean") / "kept.txt"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the filtered test set needs the cleaning stage (motionduet-lite clean)")
    return set(path.read_text().split())


def run_config(cfg: C.Config, run: Run, bank: Bank, video: torch.Tensor | None) -> C.DenoiserConfig:
    extra = {"text_dim": int(bank.text.shape[1])}
    if video is not None:
        extra.update(video_tokens=int(video.shape[2]), video_dim=int(video.shape[3]))
    return dataclasses.replace(cfg.denoiser, **{**run.denoiser, **extra})


def run_dir(cfg: C.Config, run: Run, den_cfg, bank: Bank, tag: str) -> Path:
    key = mio.config_hash({"denoiser": den_cfg, "diffusion": cfg.diffusion, "bank": bank.folder.name,
                           "split": run.split, "video": tag if run.denoiser.get("fusion") != "none" else "",
                           "seed": cfg.data.seed, **({"train_seed": run.seed} if run.seed else {})})
    return paths.stage_dir(cfg.profile, "runs") / "denoisers" / f"{_safe(run.name)}-{key}"


def make_step_loss(cfg: C.Config, run: Run, den, bank: Bank, video=({}, None)):
    """step -> denoiser loss dict on a batch drawn from the bank as a function of (seed, step) (resumes exactly).

    A batch: items of the run's split (uniform), one of each item's captions (uniform), and for whole-clip items
    the video tokens of one of the clip's cameras (uniform); sub-segment items have no video (video_mask False).
    """
    from .diffusion import Diffusion
    from .losses import denoiser_training_step

    vid_rows, vid = video
    allowed = train_ids(cfg, run.split)
    items = np.array([k for k, i in enumerate(bank.item_ids) if allowed is None or _base_id(i) in allowed])
    if len(items) == 0:
        raise ValueError(f"run {run.name}: no training items (split {run.split!r})")
    clip_row = video_rows(vid_rows, bank.item_ids)                    # -1: no video
    diffusion = Diffusion(cfg.diffusion)
    B = min(den.cfg.batch_size, len(items))

    from .train import rank_and_world
    rank, world = rank_and_world()

    base = [cfg.data.seed] if run.seed == 0 else [cfg.data.seed, run.seed]

    def step_loss(step):
        rng = np.random.default_rng([*base, step])
        k = items[rng.integers(0, len(items), B)]
        lo, hi = bank.cap_off[k].numpy(), bank.cap_off[k + 1].numpy()
        caps = bank.cap_index[torch.from_numpy(lo + (rng.random(B) * (hi - lo)).astype(np.int64))]
        views = rng.integers(0, vid.shape[1], B) if vid is not None else None
        seed = int(rng.integers(1 << 62)) + rank                       # noise and t differ per process
        share = slice(rank, None, world)                              # this process's share (torchrun)
        k, caps = k[share], caps[share]
        batch = {"latent": bank.latent[k], "text": bank.text[caps]}
        if vid is not None and den.has_video:
            rows = clip_row[k]
            batch["video"] = vid[np.maximum(rows, 0), views[share]]
            batch["video_mask"] = torch.from_numpy(rows >= 0)
        return denoiser_training_step(den, diffusion, batch, torch.Generator().manual_seed(seed))

    step_loss.n_items = len(items)
    return step_loss


def train_run(cfg: C.Config, run: Run, vae, bank: Bank, progress: bool = True):
    """Train (or resume, or load) one run's denoiser; returns (MotionDuetPipeline, folder, video bank or None)."""
    from .models import Denoiser
    from .pipeline import MotionDuetPipeline
    from .train import train

    with_video = run.denoiser.get("fusion", cfg.denoiser.fusion) != "none"
    vid_rows, vid, tag = video_features(cfg, run.encoder) if with_video else ({}, None, "")
    den_cfg = run_config(cfg, run, bank, vid)
    folder = run_dir(cfg, run, den_cfg, bank, tag)
    if (folder / "pipeline" / "config.json").is_file():
        return MotionDuetPipeline.load(folder / "pipeline"), folder, (vid_rows, vid)
    seed = cfg.data.seed + 7919 * run.seed
    torch.manual_seed(seed)                                           # the same init in any process
    den = Denoiser(den_cfg, vae.latent_shape)
    step_loss = make_step_loss(cfg, run, den, bank, (vid_rows, vid))
    train(den, step_loss, den_cfg.steps, den_cfg.lr, folder / "ckpt", den_cfg, save_every=250, seed=seed,
          desc=run.name, progress=progress)
    if _rank() == 0:
        pipe = MotionDuetPipeline(vae, den, cfg.diffusion, cfg.guidance, cfg.text, bank.mean, bank.std)
        pipe.save(folder / "pipeline")
    _barrier()
    return MotionDuetPipeline.load(folder / "pipeline"), folder, (vid_rows, vid)


# ---- evaluation ------------------------------------------------------------------------------------------------------
def test_loader(cfg: C.Config, split: str, vectorizer):
    """The T2M test loader (random crops and captions, seeded) over the test set, or its cleaning-kept part.

    exp.test_items > 0 keeps a fixed random subset of that many items (lite sizing); "filtered" then keeps the
    subset's items whose clip the cleaning stage kept, so both test sets share items.
    """
    from .dataset import HumanML3D, dataloader
    from .eval.training import WithWords

    ds = HumanML3D(data_root(cfg), "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                   seed=cfg.eval.seed)
    if 0 < cfg.exp.test_items < len(ds.items):
        pick = np.sort(np.random.default_rng(cfg.eval.seed).choice(len(ds.items), cfg.exp.test_items, replace=False))
        ds.items = [ds.items[i] for i in pick]
    if split == "filtered":
        kept = kept_ids(cfg)
        ds.items = [it for it in ds.items if _base_id(it[0]) in kept]
    return WithWords(dataloader(ds, cfg.eval.r_precision_batch, shuffle=True, seed=cfg.eval.seed), vectorizer,
                     cfg.eval.max_text_len)


def make_generator(cfg: C.Config, pipe, bank: Bank, video, setting: dict, seed: int):
    """A protocol generator (batch -> (motions (B, T, 263) normalised, m_lens)) for one result row."""
    vid_rows, vid = video
    g = dataclasses.replace(pipe.guidance_cfg, **{k: setting[k] for k in ("perturb", "p") if k in setting})
    gen = torch.Generator().manual_seed(seed)
    use_video = setting["video"] and vid is not None

    def generate(batch):
        lens = torch.as_tensor(batch["m_lens"])
        video = mask = None
        if use_video:
            ids = batch["id"]
            rows = video_rows(vid_rows, ids)
            views = np.array([view_of(i, vid.shape[1]) for i in ids])
            video, mask = vid[np.maximum(rows, 0), views], torch.from_numpy(rows >= 0)
        pipe.guidance_cfg = g
        out = pipe(bank.text_for(list(batch["caption"])), lens, video=video, video_mask=mask, mode=setting["mode"],
                   omega=setting.get("omega"), generator=gen, n_steps=cfg.exp.sample_steps, progress=False,
                   return_joints=False)
        return out["features_norm"], lens

    return generate


def result_path(cfg: C.Config, key: str) -> Path:
    return paths.stage_dir(cfg.profile, "runs") / "results" / f"{key.replace(':', '__')}.json"


def _eval_hash(cfg: C.Config, run_folder: Path, setting: dict, split: str) -> str:
    return mio.config_hash({"run": run_folder.name, "setting": setting, "eval": cfg.eval, "split": split,
                            "test_items": cfg.exp.test_items, "sample_steps": cfg.exp.sample_steps,
                            "guidance": cfg.guidance})


def _done(cfg: C.Config, key: str, h: str) -> bool:
    p = result_path(cfg, key)
    if not p.is_file():
        return False
    try:
        return mio.load_json(p).get("setting", {}).get("hash") == h
    except ValueError:
        return False                                                      # a broken file is redone


def run_task(profile: str, overrides, name: str, progress: bool = False) -> dict:
    """Train one run of the grid (or reuse it) and evaluate its missing rows. Runs in a worker process."""
    from .eval.protocol import evaluate
    from .eval.results import save_result

    _threads(1)
    cfg = _cfg(profile, overrides)
    run, weights = find_run(profile, overrides, name)
    vae, vae_folder, _ = train_vae(cfg, progress=False)
    bank = build_bank(cfg, vae, vae_folder, progress=False)
    t0 = time.perf_counter()
    pipe, folder, video = train_run(cfg, weights, vae, bank, progress)
    train_s = time.perf_counter() - t0
    rows = [(k, s, _eval_hash(cfg, folder, s, run.split)) for k, s in run.rows]
    todo = [(k, s, h) for k, s, h in rows if not _done(cfg, k, h)]
    real_h = _eval_hash(cfg, folder, {"real": True}, run.split)
    need_real = run.real_key is not None and not _done(cfg, run.real_key, real_h)
    if not todo and not need_real:
        return {"run": name, "trained_s": round(train_s, 1), "evaluated": []}
    evaluator, _ = train_or_load_evaluator(cfg, progress=False)
    loader = test_loader(cfg, run.split, word_vectorizer(cfg))
    gens = {k: make_generator(cfg, pipe, bank, video, s, seed=int(h[:8], 16)) for k, s, h in todo}
    t0 = time.perf_counter()
    res = evaluate(gens, loader, evaluator, cfg.eval, include_real=True)
    done = []
    for k, s, h in todo + ([(run.real_key, {"real": True}, real_h)] if need_real else []):
        row = res["rows"]["Real" if s.get("real") else k]
        setting = {"run": run.name, "weights": str(folder), "split": run.split, "hash": h, "sampling": s,
                   "denoiser": run.denoiser, "encoder": run.encoder, "protocol": res["protocol"],
                   "seconds": res["seconds"].get("Real" if s.get("real") else k)}
        save_result(result_path(cfg, k).parent, k, row, res["protocol"]["replications"], setting,
                    run.aliases.get(k, ()))
        done.append(k)
    return {"run": name, "trained_s": round(train_s, 1), "eval_s": round(time.perf_counter() - t0, 1),
            "evaluated": done}


def stage_denoisers(profile: str, overrides) -> dict:
    """Build the bank, then train and evaluate every run of the grid on exp.workers processes."""
    import concurrent.futures as cf
    import contextlib
    import multiprocessing as mp
    from tqdm.auto import tqdm

    cfg = _cfg(profile, overrides)
    _threads(max(1, cfg.exp.workers))
    vae, vae_folder, _ = train_vae(cfg)
    bank = build_bank(cfg, vae, vae_folder)
    train_or_load_evaluator(cfg)
    runs = grid(cfg)
    log_path = paths.stage_dir(profile, "runs") / "grid_log.json"
    log = mio.load_json(log_path) if log_path.is_file() else {}
    # the guidance sweep reads ours_filtered's weights: train that first, alone
    first = [r.name for r in runs if not r.train_from]
    later = [r.name for r in runs if r.train_from]
    for names in (first, later):
        parallel = cfg.exp.workers > 1 and len(names) > 1
        with cf.ProcessPoolExecutor(cfg.exp.workers, mp_context=mp.get_context("spawn")) if parallel \
                else contextlib.nullcontext() as pool:
            results = (cf.as_completed([pool.submit(run_task, profile, overrides, n) for n in names]) if parallel
                       else (run_task(profile, overrides, n, progress=True) for n in names))
            for out in tqdm(results, total=len(names), desc="denoiser grid", leave=False):
                out = out.result() if parallel else out
                if out["evaluated"] or out["run"] not in log:          # a cached rerun keeps the first timings
                    log[out["run"]] = out
                mio.save_json(log_path, log)
                print(f"[denoisers] {out['run']}: trained {out['trained_s']} s, evaluated {out['evaluated']}",
                      flush=True)
    return {"bank": str(bank.folder), "latent_std": bank.meta["latent_std"], "runs": len(first) + len(later)}


# ---- stage: extras (parameter table, inference time) ------------------------------------------------------------------
def stage_extras(profile: str, overrides) -> dict:
    """Parameter counts per module (App. D.8) and inference time (App. D.7) of the ours_filtered pipeline."""
    from .encoders import store
    from .encoders.text import load_text_encoder
    from .models import parameter_table

    cfg = _cfg(profile, overrides)
    _threads(max(1, cfg.exp.workers))
    vae, vae_folder, _ = train_vae(cfg, progress=False)
    bank = build_bank(cfg, vae, vae_folder, progress=False)
    run, _ = find_run(profile, overrides, "ours_filtered")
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


# ---- CLI: motionduet-lite train (one run, also under torchrun) -----------------------------------------------------
def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("run", help="a run of the grid, e.g. ours_filtered, baseline, fusion:duet")
    p.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="config overrides")
    p.add_argument("--threads", type=int, default=1, help="torch threads per process")


def run(args) -> int:
    """Train the VAE (if not cached) and one denoiser of the grid; with torchrun, on every process:

        torchrun --nproc_per_node=2 -m motionduet_lite.cli train ours_filtered --profile lite

    Each process takes its share of every batch (gradients averaged by train.py), rank 0 writes the
    checkpoints. The run's results are not evaluated here (`reproduce --only denoisers` does that).
    """
    from .train import init_distributed
    distributed = init_distributed()
    _threads(args.threads)
    cfg = _cfg(args.profile, args.set)
    _, weights = find_run(args.profile, args.set, args.run)
    if _rank() == 0:
        data_root(cfg)                                                # built once, before the others read it
    _barrier()
    vae, vae_folder, _ = train_vae(cfg, progress=_rank() == 0)
    bank = build_bank(cfg, vae, vae_folder, progress=_rank() == 0)
    pipe, folder, _ = train_run(cfg, weights, vae, bank, _rank() == 0)
    if _rank() == 0:
        world = torch.distributed.get_world_size() if distributed else 1
        print(f"trained {args.run} on {world} process(es): {folder / 'pipeline'}")
    if distributed:
        torch.distributed.destroy_process_group()
    return 0
