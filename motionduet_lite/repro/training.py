"""The training runs: the motion VAE, the T2M evaluator and each denoiser of the grid (all resumable, each in a
folder keyed by a hash of everything that shapes it), and the `vae` / `evaluator` reproduce stages."""
from __future__ import annotations

import dataclasses
import shutil
import time
from pathlib import Path

import numpy as np
import torch

from .. import config as C
from .. import io as mio
from .. import paths
from .. import weights as W
from ..dataset import HumanML3D, collate, dataloader
from ..diffusion import Diffusion
from ..eval import evaluator as E
from ..eval import words
from ..eval.training import WithWords, train_evaluator
from ..losses import denoiser_training_step, video_statistics
from ..models import Denoiser, MotionVAE, vae_training_step
from ..pipeline import MotionDuetPipeline
from ..synth.clips import LOCOMOTION
from ..train import load_checkpoint, rank_and_world, train
from .bank import Bank, video_features, video_rows
from .common import barrier, base_id, data_root, rank, root_hash, threads
from .runs import Run, safe_name, split_hash, train_ids


# ---- length buckets ----
class LengthBuckets:
    """Epochs of batches with similar lengths: every item is drawn once per epoch.

    The VAE's cost grows with the padded length (attention is quadratic in it); T2M's loader pads every batch to
    196 frames. Each epoch: shuffle, sort by length (ties fall in the shuffled order), cut the sorted order at a
    random offset into `n_batches` runs of neighbours (one run wraps from the longest to the shortest items),
    and visit the runs in a shuffled order. Batch sizes differ by at most one item.
    """

    def __init__(self, lengths: list[int], batch_size: int, seed: int = 0, weights=None):
        if not len(lengths):
            raise ValueError("LengthBuckets: no items")
        self.lengths = np.asarray(lengths)
        self.batch_size = min(batch_size, len(lengths))
        self.n_batches = max(1, len(lengths) // self.batch_size)         # batches per epoch
        self.seed = seed
        self.p = None
        if weights is not None:          # an epoch of len(lengths) draws with replacement, item i with p[i]
            w = np.asarray(weights, dtype=np.float64)
            if w.shape != self.lengths.shape or not np.all(np.isfinite(w)) or w.min() < 0 or w.sum() <= 0:
                raise ValueError(f"LengthBuckets: weights must be {len(lengths)} finite values >= 0, not all 0")
            self.p = w / w.sum()
        self._epoch: tuple[int, list[np.ndarray]] | None = None

    def epoch(self, e: int) -> list[np.ndarray]:
        """The batches of epoch e (a function of (seed, e))."""
        if self._epoch is None or self._epoch[0] != e:
            rng = np.random.default_rng([self.seed, e])
            if self.p is None:
                perm = rng.permutation(len(self.lengths))
            else:
                perm = rng.choice(len(self.lengths), size=len(self.lengths), p=self.p)
            order = perm[np.argsort(self.lengths[perm], kind="stable")]
            order = np.roll(order, -int(rng.integers(0, self.batch_size)))
            runs = np.array_split(order, self.n_batches)
            self._epoch = (e, [runs[i] for i in rng.permutation(self.n_batches)])
        return self._epoch[1]

    def sample(self, step: int) -> np.ndarray:
        """Indices of the batch of `step` (a function of (seed, step), so a resumed run draws the same batches)."""
        return self.epoch(step // self.n_batches)[step % self.n_batches]


def _item_actions(root: Path, items) -> list[list[str]]:
    """The generator actions of each dataset item [(id, motion, captions)]: a whole clip's every segment, a
    sub-segment item's ("ID#k") the segment its caption's span falls in. Needs the generator's metadata.json."""
    meta_path = Path(root) / "metadata.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path}: vae.finetune_balance > 0 or vae.gait_weight != 1 needs the generator's "
                                "metadata (a dataset built by `motionduet-lite data build`); leave them at 0 and 1 "
                                "for other data")
    clips = mio.load_json(meta_path).get("clips", {})
    per_item = []
    for iid, _, caps in items:
        cid = iid.split("#")[0]
        if cid not in clips:
            raise ValueError(f"{meta_path}: clips: no entry for {cid!r} (a training item)")
        segs = clips[cid]["segments"]
        if "#" in iid:
            mid = 0.5 * (caps[0].start + caps[0].end)
            inside = [s["action"] for s in segs if s["start"] <= mid <= s["end"]]
            per_item.append(inside[:1] or [segs[0]["action"]])
        else:
            per_item.append([s["action"] for s in segs])
    return per_item


def action_weights(root: Path, items, balance: float) -> np.ndarray:
    """Sampling weights of the dataset items [(id, motion, captions)] that draw rare actions more often:
    n_a ** -balance, with n_a the number of items whose action is a (balance 0: all 1; 1: every action drawn
    equally often). A whole clip counts as its rarest segment's action, a sub-segment item ("ID#k") as the
    action of the generator segment its caption's span falls in (_item_actions)."""
    per_item = _item_actions(root, items)
    counts: dict[str, int] = {}
    for acts in per_item:
        for a in set(acts):
            counts[a] = counts.get(a, 0) + 1
    return np.array([min(counts[a] for a in acts) ** -float(balance)
                     for acts in per_item])


def gait_weights(root: Path, items, weight: float) -> np.ndarray:
    """Sampling weights that draw the items with a locomotion segment (synth.clips.LOCOMOTION: walk, jog, run,
    sneak, side step, walking backward, hop, turn, spin, march) `weight` times as often as the others."""
    if not (weight > 0 and np.isfinite(weight)):
        raise ValueError(f"vae.gait_weight must be a finite number > 0, not {weight}")
    return np.array([weight if any(a in LOCOMOTION for a in acts) else 1.0 for acts in _item_actions(root, items)])


def cycle_schedule(v: C.VAEConfig) -> tuple[int, int, float, float]:
    """(steps, decay, balance, gait_weight) of the cycle a VAE config trains last: its last vae.restarts entry
    (balance 0), else its finetune cycle (vae.finetune_steps, finetune_decay, finetune_balance), else the first
    cycle (vae.steps, decay_steps, balance 0); the gait weight is vae.gait_weight outside the restarts."""
    if v.restarts:
        r = C.restart_spec(v.restarts[-1])
        return r.steps, r.decay, 0.0, r.gait
    if v.finetune_steps:
        return v.finetune_steps, v.finetune_decay, v.finetune_balance, v.gait_weight
    return v.steps, v.decay_steps, v.finetune_balance, v.gait_weight


def lone_clips(cfg: C.Config, action: str, what: str):
    """(dataset, [(clip id, features cut to the unit length)]) of the training split's whole clips whose generator
    segments are all one `action` (a lone walk, a lone jog, ...), in the split's order; `action` may name several
    joined by "+" (walk+punch+stretch: a clip of any one of them). Needs the generator's metadata.json; `what`
    names the setting that asked, for the errors."""
    root = data_root(cfg)
    meta_path = root / "metadata.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path}: {what} needs the generator's metadata (a dataset built by "
                                "`motionduet-lite data build`, such as the embedded data)")
    meta = mio.load_json(meta_path).get("clips", {})
    acts = {c: [sg["action"] for sg in v["segments"]] for c, v in meta.items()}
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, random_crop=False)
    u = cfg.data.unit_length
    return ds, [(c, m[:len(m) // u * u]) for c, m, _ in ds.items if "#" not in c and is_lone(acts, c, action)]


def is_lone(acts: dict, clip_id: str, action: str) -> bool:
    """Whether clip `clip_id` ({id: its generator actions}) is a lone clip of `action`: one segment, of that action
    or of any of several joined by "+" (walk+punch+stretch)."""
    a = acts.get(clip_id, ())
    return len(a) == 1 and a[0] in action.split("+")


def lone_clip_loss(cfg: C.Config, vae: MotionVAE, action: str, batch: int, what: str,
                   contact_weight: float | None = None):
    """(step_loss, dataset, clips) of a lone-clip restart (restart_spec's "ACTION:STEPS/BATCH"): step s draws
    `batch` of the lone `action` clips without replacement (numpy, seeded by data.seed and s, so a resumed run
    draws the same), whole and zero-padded, this process's share under torchrun. ValueError naming the metadata
    when the split holds fewer such clips than a batch."""
    ds, clips = lone_clips(cfg, action, what)
    _check_enough(cfg, len(clips), action, batch, what)
    normed = [torch.from_numpy(((m - ds.mean) / ds.std).astype(np.float32)) for _, m in clips]
    proc, world = rank_and_world()

    def step_loss(step):
        idx = np.random.default_rng([cfg.data.seed, step]).choice(len(normed), batch, replace=False)[proc::world]
        x = torch.zeros(len(idx), max(len(normed[i]) for i in idx), normed[0].shape[1])
        for k, i in enumerate(idx):
            x[k, :len(normed[i])] = normed[i]
        return vae_training_step(vae, {"motion": x, "lengths": torch.tensor([len(normed[i]) for i in idx])},
                                 contact_weight=contact_weight)

    return step_loss, ds, clips


def _check_enough(cfg: C.Config, n: int, action: str, batch: int, what: str) -> None:
    if n < batch:
        raise ValueError(f"{data_root(cfg) / 'metadata.json'}: the training split holds {n} single-action "
                         f"{action!r} clips; {what} needs at least {batch} (its BATCH)")


def check_lone_restarts(cfg: C.Config) -> None:
    """Before any VAE cycle trains: every lone-clip restart of vae.restarts finds enough clips of its action
    (the clips of each action counted once)."""
    counts: dict[str, int] = {}
    for entry in cfg.vae.restarts:
        r = C.restart_spec(entry)
        if r.action:
            what = f"vae.restarts entry {entry!r}"
            if r.action not in counts:
                counts[r.action] = len(lone_clips(cfg, r.action, what)[1])
            _check_enough(cfg, counts[r.action], r.action, r.batch, what)


def vae_total_steps(v: C.VAEConfig) -> int:
    """Every cycle's steps: the first, the finetune cycles and the restarts."""
    return (v.steps + (v.finetune_steps * v.finetune_cycles if v.finetune_steps else 0)
            + sum(C.restart_spec(r)[0] for r in v.restarts))


def vae_buckets(cfg: C.Config, root: Path, ds) -> LengthBuckets:
    """The VAE's batches over the training items of `ds` for the cycle cfg trains last (cycle_schedule): by length,
    by action when its balance is set (action_weights), with locomotion drawn more often when its gait weight
    != 1 (gait_weights). Shared by the reproduce stage and the VAE study (studies/vae.py)."""
    weights = None
    _, _, balance, gait = cycle_schedule(cfg.vae)
    if balance:
        weights = action_weights(root, ds.items, balance)
    if gait != 1:
        g = gait_weights(root, ds.items, gait)
        weights = g if weights is None else weights * g
    return LengthBuckets([len(m) for _, m, _ in ds.items], cfg.vae.batch_size, seed=cfg.data.seed, weights=weights)

# ---- the VAE ----
def vae_dir(cfg: C.Config, root: Path) -> Path:
    key = mio.config_hash({"vae": cfg.vae, "data": root_hash(root)})
    return paths.stage_dir(cfg.profile, "runs") / "vae" / key


SHIPPED = paths.REPO_ROOT / "weights"     # weights/<profile>/vae/: a VAE checkpoint shipped with the repository


def copy_checkpoint(src: Path, dst: Path, config=None, extra: dict | None = None) -> Path:
    """Copy the folder `src` to `dst` (optionally with `config` as its config.json, e.g. the same run at a longer
    length, and `extra` {file name: JSON object} written beside it, e.g. a shipped-copy mark): built in a temporary
    sibling, then renamed, so `dst` appears whole or not at all. A `dst` already there (an interrupted copy or
    run) is replaced."""
    src, dst = Path(src), Path(dst)
    tmp = dst.parent / f".{dst.name}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copytree(src, tmp)
    if config is not None:
        mio.save_json(tmp / "config.json", config)
    for name, obj in (extra or {}).items():
        mio.save_json(tmp / name, obj)
    if dst.exists():
        shutil.rmtree(dst)
    tmp.rename(dst)
    return dst


def shipped_vae(cfg: C.Config, root: Path) -> Path | None:
    """The VAE checkpoint shipped in weights/<profile>/vae/ckpt (the profile's one VAE) when it was trained with
    exactly this VAE config on exactly this data (config hash over every field and data hash in its config.json),
    else None. A shipped folder of an older weights format stops with the command that converts it."""
    folder = SHIPPED / cfg.profile / "vae"
    meta = folder / "config.json"
    if not meta.is_file() or not (folder / "ckpt" / "state.json").is_file():
        return None
    m = W.read_json(meta)
    W.check_format(meta, m, folder)
    if m.get("config_hash") == mio.config_hash(cfg.vae) and m.get("data") == root_hash(root):
        return folder / "ckpt"
    return None


def ship_vae(cfg: C.Config, ckpt: Path, extra: dict | None = None, first_cycle: Path | list[Path] | None = None) -> Path:
    """Copy a finished VAE checkpoint of this config to weights/<profile>/vae/ (the profile's VAE): ckpt/ (weights, optimiser,
    history, config, losses.csv) and config.json with the VAE config, its hash, the data hash, the steps, the
    training seconds and `extra` (its quality scores). train_vae reuses it for the same config and data.

    With warm restarts (vae.finetune_steps > 0, vae.restarts), `ckpt` is the last cycle's checkpoint and
    `first_cycle` the list of every earlier cycle's, first cycle first: the first one's losses are kept as
    first_cycle_losses.csv, the k-th's as cycle<k>_losses.csv, and their seconds are counted. An entry of that list
    may be a VAE folder shipped this way (ckpt/ and config.json), which stands for all of its own cycles."""
    v = cfg.vae
    state = mio.load_json(Path(ckpt) / "state.json")
    want_steps = cycle_schedule(v)[0]
    if state["step"] != want_steps:
        raise ValueError(f"{ckpt}: trained {state['step']} steps, the config's last cycle asks for {want_steps}"
                         + (" (its last restart)" if v.finetune_steps or v.restarts else ""))
    saved = mio.load_json(Path(ckpt) / "config.json") if (Path(ckpt) / "config.json").is_file() else None
    # the lengths and draws it was trained to: a study run's checkpoint holds its own cycle's, not the chain's
    schedule = ("steps", "decay_steps", "finetune_steps", "finetune_decay", "finetune_cycles", "finetune_balance",
                "gait_weight", "restarts")
    want = dataclasses.asdict(v)
    if saved is not None:
        saved = dataclasses.asdict(C.section_from_dict("vae", saved, where=f"{ckpt}/config.json",
                                                       profile=cfg.profile))
        diff = {k: saved[k] for k in want if k not in schedule and saved[k] != want[k]}
        if diff:
            raise ValueError(f"{ckpt}/config.json: trained with another VAE config than the {cfg.profile} "
                             f"profile's ({diff})")
    earlier = [] if first_cycle is None else [first_cycle] if isinstance(first_cycle, (str, Path)) else list(first_cycle)
    losses, seconds = [], state["history"]["seconds"]          # (losses.csv of each earlier cycle, first first)
    for prev in map(Path, earlier):
        if (prev / "ckpt" / "state.json").is_file() and (prev / "config.json").is_file():   # a shipped VAE folder
            meta = mio.load_json(prev / "config.json")
            seconds += meta["train_seconds"]
            kept = sorted(prev.glob("cycle*_losses.csv"), key=lambda f: int(f.name[5:].split("_")[0]))
            losses += [prev / "first_cycle_losses.csv"] * (prev / "first_cycle_losses.csv").is_file() + kept
            losses.append(prev / "ckpt" / "losses.csv")
        else:
            seconds += mio.load_json(prev / "state.json")["history"]["seconds"]
            losses.append(prev / "losses.csv")
    n_earlier = (v.finetune_cycles if v.finetune_steps else 0) + len(v.restarts)
    if len(losses) != n_earlier:
        raise ValueError(f"ship_vae: this VAE config needs every earlier cycle's checkpoint, the first cycle first "
                         f"(first_cycle=), {n_earlier} in all (finetune_cycles="
                         f"{v.finetune_cycles if v.finetune_steps else 0}, {len(v.restarts)} vae.restarts), "
                         f"got {len(losses)}")
    dst = SHIPPED / cfg.profile / "vae"
    tmp = dst.with_name(dst.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    copy_checkpoint(ckpt, tmp / "ckpt", v)                 # with losses.csv; config: the steps it reached
    for k, src in enumerate(losses, start=1):
        shutil.copyfile(src, tmp / ("first_cycle_losses.csv" if k == 1 else f"cycle{k}_losses.csv"))
    mio.save_json(tmp / "config.json", {"format_version": W.FORMAT_VERSION, "vae": mio.hash_view(v),
                                        "config_hash": mio.config_hash(v),
                                        "data": root_hash(data_root(cfg)), "steps": vae_total_steps(v),
                                        "train_seconds": round(seconds, 1), **(extra or {})})
    if dst.exists():
        shutil.rmtree(dst)
    tmp.rename(dst)
    return dst


def first_cycle_config(cfg: C.Config) -> C.Config:
    """The config of a two-cycle VAE's first cycle (vae.finetune_steps set to 0)."""
    return dataclasses.replace(cfg, vae=dataclasses.replace(cfg.vae, finetune_steps=0, finetune_decay=0,
                                                            finetune_cycles=1, finetune_balance=0.0, restarts=()))


def previous_cycle_config(cfg: C.Config) -> C.Config:
    """The config of the cycle a warm restart starts from: one vae.restarts entry fewer, else one finetune cycle
    fewer (vae.finetune_cycles - 1), or the first cycle when this is the only restart."""
    if cfg.vae.restarts:
        return dataclasses.replace(cfg, vae=dataclasses.replace(cfg.vae, restarts=cfg.vae.restarts[:-1]))
    if cfg.vae.finetune_cycles > 1:                  # finetune_balance weights the last restart only
        return dataclasses.replace(cfg, vae=dataclasses.replace(cfg.vae, finetune_cycles=cfg.vae.finetune_cycles - 1,
                                                                finetune_balance=0.0))
    return first_cycle_config(cfg)


def parked_vae_dir(cfg: C.Config, root: Path) -> Path:
    """weights/<profile>/vae_cycles/<key>/: a VAE cycle parked for the repository (park_vae_cycles), under its
    cache folder's key."""
    return SHIPPED / cfg.profile / "vae_cycles" / vae_dir(cfg, root).name


def chain_configs(cfg: C.Config) -> list[C.Config]:
    """cfg and the configs of the vae.restarts cycles before it, last first (previous_cycle_config), down to the
    first one without restarts."""
    out = [cfg]
    while out[-1].vae.restarts:
        out.append(previous_cycle_config(out[-1]))
    return out


def park_vae_cycles(cfg: C.Config) -> list[Path]:
    """Commit a long VAE chain between sittings: copy each cycle of cfg's vae.restarts chain (chain_configs) that
    has trained here (a
    checkpoint in the cache that is not a shipped copy) to parked_vae_dir, its state, config and losses always
    and its weights (and, while it is unfinished, its optimiser state) only for the latest such cycle, which is
    all that a later run needs to go on (train_vae copies it back); the earlier cycles' losses are what
    ship_vae keeps. Written beside and renamed; returns the parked folders, latest first."""
    root = data_root(cfg)
    out, latest = [], True
    for c in chain_configs(cfg):
        src = vae_dir(c, root)
        if not (src / "ckpt" / "state.json").is_file() or (src / "shipped.json").is_file():
            continue
        finished = mio.load_json(src / "ckpt" / "state.json")["step"] >= cycle_schedule(c.vae)[0]
        keep = ["state.json", "config.json", "losses.csv"] + (["model.safetensors"] if latest else []) \
            + (["optimizer.safetensors", "ema.safetensors"] if latest and not finished else [])
        dst = parked_vae_dir(c, root)
        tmp = dst.with_name(dst.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        (tmp / "ckpt").mkdir(parents=True)
        for name in keep:
            if (src / "ckpt" / name).is_file():
                shutil.copy2(src / "ckpt" / name, tmp / "ckpt" / name)
        shutil.rmtree(dst, ignore_errors=True)
        tmp.rename(dst)
        out.append(dst)
        latest = False
    return out


def _unpark_vae(cfg: C.Config, root: Path, folder: Path) -> bool:
    """Copy a parked cycle with weights (park_vae_cycles) into its empty cache folder; True when one was."""
    parked = parked_vae_dir(cfg, root)
    if (folder / "ckpt" / "state.json").is_file() or not (parked / "ckpt" / "model.safetensors").is_file():
        return False
    if rank() == 0:
        copy_checkpoint(parked / "ckpt", folder / "ckpt")
        mio.save_json(folder / "parked.json", {"source": str(parked.relative_to(paths.REPO_ROOT)
                                                             if parked.is_relative_to(paths.REPO_ROOT) else parked)})
    barrier()
    return True


def train_vae(cfg: C.Config, progress: bool = True, shipped: bool = True, _checked: bool = False):
    """Train (or resume, or load) the motion VAE. Returns (vae in eval mode, checkpoint folder, history).

    shipped=True: when this run has no checkpoint yet and weights/<profile>/vae/ holds one trained with the same
    VAE config on the same data (shipped_vae), that checkpoint is copied in and used (training then resumes from
    it only if cfg.vae.steps is larger). shipped=False trains from scratch (`reproduce --retrain vae`).

    vae.finetune_steps > 0: a second cycle (a warm restart). The first cycle is this function on
    first_cycle_config(cfg), in its own folder (a shipped VAE of that config is reused); the second starts from
    its weights with a fresh optimiser, warm-up, a constant rate and the last vae.finetune_decay steps annealed,
    and replays the first cycle's batches from batch 0. The returned history and folder are the second cycle's.
    vae.finetune_cycles = n > 1 repeats the restart: cycle n starts from cycle n - 1 (previous_cycle_config),
    each in its own folder, each reused when shipped. Each vae.restarts entry is one more such restart after
    those, with its own length, annealed tail and gait weight (cycle_schedule), or on one action's lone clips
    (lone_clip_loss: constant rate, no warm-up). A cycle parked in the repository by an earlier sitting
    (park_vae_cycles) is copied in and goes on from where it stopped."""
    root = data_root(cfg)
    folder = vae_dir(cfg, root)
    source = shipped_vae(cfg, root) if shipped else None
    if source is not None and not (folder / "ckpt" / "state.json").is_file() and rank() == 0:
        copy_checkpoint(source, folder / "ckpt")
        rel = source.relative_to(paths.REPO_ROOT) if source.is_relative_to(paths.REPO_ROOT) else source
        mio.save_json(folder / "shipped.json", {"source": str(rel)})
    barrier()
    if shipped and source is None:
        _unpark_vae(cfg, root, folder)                                # a cycle parked by an earlier sitting
    v = cfg.vae
    done = (folder / "ckpt" / "state.json").is_file()
    if not done and not _checked:
        check_lone_restarts(cfg)                                      # a chain's bad entry fails before any cycle
    first = None
    if (v.finetune_steps or v.restarts) and not done:
        _, first, _ = train_vae(previous_cycle_config(cfg), progress, shipped, _checked=True)
    last = C.restart_spec(v.restarts[-1]) if v.restarts else None
    torch.manual_seed(cfg.data.seed)                                  # the same init in any process
    vae = MotionVAE(v)
    if first is not None:                                             # a fresh second cycle: the first's weights
        load_checkpoint(first / "ckpt", vae)
    steps, decay, _, _ = cycle_schedule(v)
    if last is not None and last.action:                              # a lone-clip restart: that action's clips only
        step_loss, ds, _ = lone_clip_loss(cfg, vae, last.action, last.batch, f"vae.restarts entry {v.restarts[-1]!r}",
                                          contact_weight=last.contact)
        warmup = 0
    else:
        ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                       seed=cfg.data.seed)
        buckets = vae_buckets(cfg, root, ds)
        proc, world = rank_and_world()
        warmup = min(100, steps // 10)

        def step_loss(step):
            ds.rng.seed(step)                                         # crops / captions follow the step
            idx = buckets.sample(step)[proc::world]                   # this process's share (torchrun)
            b = collate([ds[int(i)] for i in idx])
            return vae_training_step(vae, {"motion": b["motion"], "lengths": b["length"]},
                                     contact_weight=None if last is None else last.contact)
    vae.set_feature_stats(ds.mean, ds.std)                            # de-normalisation for the joint loss
    history = train(vae, step_loss, steps, v.lr, folder / "ckpt", v, save_every=100,
                    seed=cfg.data.seed, warmup=warmup, desc="VAE", progress=progress, decay=decay)
    return vae.eval(), folder, history


def stage_vae(cfg: C.Config | str, overrides=None, shipped: bool = True) -> dict:
    """The `vae` reproduce stage (a Config, or a profile name and overrides); shipped: see train_vae."""
    cfg = C.resolve(cfg, overrides)
    threads(max(1, cfg.exp.workers))
    t0 = time.perf_counter()
    vae, folder, history = train_vae(cfg, shipped=shipped)
    rec = [v for v in history.get("rec", []) if v is not None]
    source = mio.load_json(folder / "shipped.json")["source"] if (folder / "shipped.json").is_file() else None
    return {"folder": str(folder), "shipped": source, "train_seconds": round(history.get("seconds", 0.0), 1),
            "steps": len(history["step"]), "seconds": round(time.perf_counter() - t0, 1),
            "rec_first": rec[0] if rec else None, "rec_last": float(np.mean(rec[-20:])) if rec else None}


# ---- the evaluator ----
def evaluator_dir(cfg: C.Config, root: Path) -> Path:
    key = mio.config_hash({"eval": cfg.eval, "data": root_hash(root), "max_frames": cfg.data.max_frames})
    return paths.stage_dir(cfg.profile, "runs") / "evaluator" / key


def word_vectorizer(cfg: C.Config):
    """MiniLM word vectors (eval/words.py); for word_dim 300 a GloVe folder under data.root/glove (official T2M)."""
    if cfg.eval.word_dim == 300:
        glove = Path(cfg.data.root or ".") / "glove"
        if not glove.is_dir():
            raise FileNotFoundError(f"eval.word_dim=300 needs T2M's GloVe files in {glove} (our_vab_*.npy/.pkl)")
        return words.GloVeVectorizer(glove)
    return words.WordVectorizer()


def shipped_evaluator(cfg: C.Config, root: Path) -> Path | None:
    """weights/<profile>/evaluator/<key>/, the evaluator shipped for exactly this eval section, data and length
    limit (the same key as its cache folder, evaluator_dir), else None."""
    folder = SHIPPED / cfg.profile / "evaluator" / evaluator_dir(cfg, root).name
    ok = all((folder / f).is_file() for f in ("evaluator.safetensors", "evaluator.json", "history.json"))
    return folder if ok else None


def ship_evaluator(cfg: C.Config) -> Path:
    """Copy this cache's trained evaluator (weights, config, loss history) to weights/<profile>/evaluator/<key>/,
    where train_or_load_evaluator finds it on a fresh machine. A copy of shipped weights is not shipped again."""
    root = data_root(cfg)
    folder = evaluator_dir(cfg, root)
    if not (folder / "evaluator.json").is_file():
        raise FileNotFoundError(f"no trained evaluator in {folder}: run the evaluator stage first")
    if (folder / "shipped.json").is_file():
        raise ValueError(f"{folder} was copied from shipped weights, not trained here")
    dest = SHIPPED / cfg.profile / "evaluator" / folder.name
    for name in ("evaluator.safetensors", "evaluator.json", "history.json"):
        mio.atomic_write_bytes(dest / name, (folder / name).read_bytes())
    return dest


def train_or_load_evaluator(cfg: C.Config, progress: bool = True, shipped: bool = True):
    """The frozen evaluator of this profile: loaded when trained before, else trained now. Returns (model, folder).

    shipped=True: a cache without one first takes the evaluator shipped for this exact key (shipped_evaluator):
    every machine then scores with the same evaluator bytes as the committed results. shipped=False (`reproduce
    --retrain evaluator`) trains one here (and replaces a shipped copy in the cache)."""
    root = data_root(cfg)
    folder = evaluator_dir(cfg, root)
    if not shipped and (folder / "shipped.json").is_file():
        shutil.rmtree(folder)
    source = shipped_evaluator(cfg, root) if shipped else None
    if source is not None and not (folder / "evaluator.json").is_file() and rank() == 0:
        rel = source.relative_to(paths.REPO_ROOT) if source.is_relative_to(paths.REPO_ROOT) else source
        E.load(source)                                                # a bad shipped file stops here, named
        copy_checkpoint(source, folder, extra={"shipped.json": {"source": str(rel)}})
    barrier()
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


def stage_evaluator(cfg: C.Config | str, overrides=None, shipped: bool = True) -> dict:
    """The `evaluator` reproduce stage (a Config, or a profile name and overrides); shipped: see
    train_or_load_evaluator."""
    cfg = C.resolve(cfg, overrides)
    threads(max(1, cfg.exp.workers))
    model, folder = train_or_load_evaluator(cfg, shipped=shipped)
    history = mio.load_json(folder / "history.json") if (folder / "history.json").is_file() else []
    last = [h["loss"] for h in history if h["stage"] == "contrastive"][-50:]
    source = mio.load_json(folder / "shipped.json")["source"] if (folder / "shipped.json").is_file() else None
    return {"folder": str(folder), "shipped": source, "params": model.parameter_counts(),
            "train_seconds": mio.load_json(folder / "evaluator.json").get("seconds"),
            "contrastive_loss_last": float(np.mean(last)) if last else None}


# ---- one denoiser run of the grid ----
def run_config(cfg: C.Config, run: Run, bank: Bank, video: torch.Tensor | None) -> C.DenoiserConfig:
    extra = {"text_dim": int(bank.text.shape[1])}
    if video is not None:
        extra.update(video_tokens=int(video.shape[2]), video_dim=int(video.shape[3]))
    den = dataclasses.replace(cfg.denoiser, **{**run.denoiser, **extra})
    C.check_section("denoiser", den)                                  # the run's overrides obey the same rules
    return den


def run_dir(cfg: C.Config, run: Run, den_cfg, bank: Bank, tag: str) -> Path:
    key = mio.config_hash({"denoiser": den_cfg, "diffusion": cfg.diffusion, "bank": bank.folder.name,
                           "split": run.split, "video": tag if run.denoiser.get("fusion") != "none" else "",
                           "seed": cfg.data.seed, **({"train_seed": run.seed} if run.seed else {}),
                           **({"clean": split_hash(cfg, run.split)} if run.split != "all" else {})})
    return paths.stage_dir(cfg.profile, "runs") / "denoisers" / f"{safe_name(run.name)}-{key}"


def make_step_loss(cfg: C.Config, run: Run, den, bank: Bank, video=({}, None)):
    """step -> denoiser loss dict on a batch drawn from the bank as a function of (seed, step) (resumes exactly).

    A batch: items of the run's split (uniform), one of each item's captions (uniform), and for whole-clip items
    the video tokens of one of the clip's cameras (uniform); sub-segment items have no video (video_mask False).
    """
    vid_rows, vid = video
    allowed = train_ids(cfg, run.split)
    items = np.array([k for k, i in enumerate(bank.item_ids) if allowed is None or base_id(i) in allowed])
    if len(items) == 0:
        raise ValueError(f"run {run.name}: no training items (split {run.split!r})")
    clip_row = video_rows(vid_rows, bank.item_ids)                    # -1: no video
    diffusion = Diffusion(cfg.diffusion)
    B = min(den.cfg.batch_size, len(items))

    proc, world = rank_and_world()
    base = [cfg.data.seed] if run.seed == 0 else [cfg.data.seed, run.seed]

    def step_loss(step):
        rng = np.random.default_rng([*base, step])
        k = items[rng.integers(0, len(items), B)]
        lo, hi = bank.cap_off[k].numpy(), bank.cap_off[k + 1].numpy()
        caps = bank.cap_index[torch.from_numpy(lo + (rng.random(B) * (hi - lo)).astype(np.int64))]
        views = rng.integers(0, vid.shape[1], B) if vid is not None else None
        seed = int(rng.integers(1 << 62)) + proc                       # noise and t differ per process
        share = slice(proc, None, world)                              # this process's share (torchrun)
        k, caps = k[share], caps[share]
        batch = {"latent": bank.latent[k], "text": bank.text[caps]}
        if vid is not None and den.has_video:
            rows = clip_row[k]
            batch["video"] = vid[np.maximum(rows, 0), views[share]]
            batch["video_mask"] = torch.from_numpy(rows >= 0)
            batch["video_view"] = torch.from_numpy(views[share])
        return denoiser_training_step(den, diffusion, batch, torch.Generator().manual_seed(seed))

    step_loss.n_items = len(items)
    return step_loss


def plan_run(cfg: C.Config, run: Run, bank: Bank) -> tuple[C.DenoiserConfig, Path, tuple, dict | None]:
    """One run's denoiser config, cache folder, video bank ((rows, features), or ({}, None) for text-only runs)
    and DASH statistics (centres / whitening / margins of the bank's video features, or None)."""
    with_video = run.denoiser.get("fusion", cfg.denoiser.fusion) != "none"
    vid_rows, vid, tag = video_features(cfg, run.encoder) if with_video else ({}, None, "")
    den_cfg = run_config(cfg, run, bank, vid)
    stats = None
    if vid is not None and den_cfg.dash_reading != "paper":          # centres / whitening / margins of the bank
        rows = np.unique(video_rows(vid_rows, bank.item_ids))
        stats = video_statistics(vid[rows[rows >= 0]].mean(dim=2), den_cfg.dash_reading)
        den_cfg = dataclasses.replace(den_cfg, m_cos=round(stats["m_cos"], 4), m_pair=round(stats["m_pair"], 4))
    return den_cfg, run_dir(cfg, run, den_cfg, bank, tag), (vid_rows, vid), stats


def train_run(cfg: C.Config, run: Run, vae, bank: Bank, progress: bool = True):
    """Train (or resume, or load) one run's denoiser; returns (MotionDuetPipeline, folder, video bank or None)."""
    den_cfg, folder, (vid_rows, vid), stats = plan_run(cfg, run, bank)
    if (folder / "pipeline" / "config.json").is_file():
        return MotionDuetPipeline.from_pretrained(folder / "pipeline"), folder, (vid_rows, vid)
    seed = cfg.data.seed + 7919 * run.seed
    torch.manual_seed(seed)                                           # the same init in any process
    den = Denoiser(den_cfg, vae.latent_shape)
    if stats is not None:
        den.set_dash_stats(stats["center"], stats["whiten"], stats["view_center"])
    step_loss = make_step_loss(cfg, run, den, bank, (vid_rows, vid))
    train(den, step_loss, den_cfg.steps, den_cfg.lr, folder / "ckpt", den_cfg, save_every=250, seed=seed,
          desc=run.name, progress=progress, schedule=den_cfg.schedule, warmup=den_cfg.warmup, ema=den_cfg.ema)
    if rank() == 0:
        pipe = MotionDuetPipeline(vae, den, cfg.diffusion, cfg.guidance, cfg.text, bank.mean, bank.std,
                                  profile=cfg.profile, max_frames=cfg.data.max_frames)
        pipe.save_pretrained(folder / "pipeline")
    barrier()
    return MotionDuetPipeline.from_pretrained(folder / "pipeline"), folder, (vid_rows, vid)
