"""The grid: every denoiser run behind the paper's tables, the result rows each run writes, and their keys.

Each row is named by a ResultKey (repro/keys.py); its string is the "name" of the result JSON and (with ":" as
"__") its file name, so the grid, the protocol, the tables and the claims all say the same thing.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .. import config as C
from .. import io as mio
from .. import paths
from ..models.fusion import FUSIONS
from .claims import STANDARD_FUSIONS
from .common import data_root
from .keys import ResultKey
from .paper import SWEEP_SETTINGS, lambda_key

ENCODER_KEYS = {"finetuned": ResultKey.encoder("big_finetuned"), "pretrained": ResultKey.encoder("big_zeroshot"),
                "distilled": ResultKey.encoder("small_distilled")}


@dataclasses.dataclass
class Run:
    """One trained denoiser and the result rows evaluated from it.

    rows: (result key, how it samples) with keys video (bool), mode (none | cfg | auto), and optionally
    omega / perturb / p (overriding the GuidanceConfig). Results of one run share replications and test batches.
    """
    name: str
    split: str                                  # "all" | "filtered" (the cleaning-filtered train and test sets) |
                                                # "random_drop:<seed>" (see random_drop_ids; filtered test set)
    denoiser: dict                              # DenoiserConfig overrides
    encoder: str = "finetuned"                  # which encoder's features (fusion "none" ignores them)
    rows: tuple = ()                            # ((ResultKey, setting), ...)
    aliases: dict = dataclasses.field(default_factory=dict)   # ResultKey -> [ResultKey, ...] it also stands for
    real_key: ResultKey | None = None           # this run also writes the Real row of its test set under this key
    train_from: str | None = None               # evaluate the weights of another run (the guidance sweep)
    seed: int = 0                               # training seed (init, batches, noise); 0 = the grid's default


def guidance_rows(cfg: C.Config) -> dict[str, list[tuple[ResultKey, dict]]]:
    """The auto-guidance sweep's rows, grouped by weak model (exp.sweep items), plus the CFG row under "cfg"."""
    groups = {}
    for item in cfg.exp.sweep:
        kind, _, p = item.partition(":")
        groups[item] = [(ResultKey.guidance(kind, float(p), omega),
                         {"video": True, "mode": "auto", "perturb": kind, "p": float(p), "omega": omega})
                        for omega in cfg.exp.omegas]
    groups["cfg"] = [(ResultKey.cfg(), {"video": True, "mode": "cfg"})]
    return groups


def grid(cfg: C.Config) -> list[Run]:
    """Every run behind the paper's tables (keys: repro/tables.py). Order = training order (slowest first)."""
    K = ResultKey
    g, base = cfg.guidance, {"video": True, "mode": cfg.guidance.mode}
    text_only = {"video": False, "mode": g.mode}
    bl = {"video": False, "mode": cfg.exp.baseline_guidance}
    dash = {"fusion": "duet", "dash_loss": "dash", "dash_weight": cfg.denoiser.dash_weight}
    best = K.guidance(g.perturb, g.p, g.omega)
    runs = [
        Run("ours_filtered", "filtered", dash,
            rows=((K.named("ours_filtered"), base), (K.named("ours_filtered_text_only"), text_only)),
            aliases={K.named("ours_filtered"): [K.loss("dash"), K.lambda_dash(cfg.denoiser.dash_weight), best]}),
        Run("ours", "all", dash, rows=((K.named("ours"), base), (K.named("ours_text_only"), text_only)),
            aliases={K.named("ours"): [ENCODER_KEYS["finetuned"]]}),
        # the baselines also sample with the full model's auto-guidance: the paper compares MLD (CFG) with ours
        # (auto-guidance), so these extra rows separate the guidance from the model (in no paper table)
        Run("baseline", "all", {"fusion": "none"},
            rows=((K.named("baseline"), bl), (K.named("baseline_auto"), text_only)), real_key=K.named("real")),
        Run("baseline_filtered", "filtered", {"fusion": "none"},
            rows=((K.named("baseline_filtered"), bl), (K.named("baseline_filtered_auto"), text_only)),
            real_key=K.named("real_filtered")),
        Run("encoder_zeroshot", "all", dash, "pretrained", rows=((ENCODER_KEYS["pretrained"], base),)),
        Run("encoder_distilled", "all", dash, "distilled", rows=((ENCODER_KEYS["distilled"], base),)),
    ]
    for name in FUSIONS:
        if name != "none":
            runs.append(Run(K.fusion(name).key, "filtered", {"fusion": name, "dash_loss": "none"},
                            rows=((K.fusion(name), base),)))
    for lam in cfg.exp.lambdas:
        if lam != cfg.denoiser.dash_weight:
            key = K.lambda_dash(lam)
            runs.append(Run(key.key, "filtered", {**dash, "dash_weight": lam}, rows=((key, base),)))
    for loss in ("infonce", "token"):
        runs.append(Run(K.loss(loss).key, "filtered", {**dash, "dash_loss": loss}, rows=((K.loss(loss), base),)))
    # the control for "filtering helps": the baseline trained on a random drop of as many training clips as the
    # cleaning removes, one drop per training seed of baseline_filtered, evaluated on the same (filtered) test set
    for seed in (0, *cfg.exp.seeds):
        key = K.named("baseline_random_drop", seed=seed)
        runs.append(Run(key.key, f"{RANDOM_DROP}{seed}", {"fusion": "none"}, rows=((key, bl),), seed=seed))
    for item, rows in guidance_rows(cfg).items():
        part = tuple((k, st) for k, st in rows if k != best)             # best = ours_filtered's own row
        if part:
            runs.append(Run(f"sweep:{item}", "filtered", dash, rows=part, train_from="ours_filtered"))
    # training-seed replicas: the protocol's intervals cover sampling only, these show how much training moves
    runs += seed_replicas(cfg, runs)
    if cfg.exp.runs:
        wanted = {r.strip() for r in cfg.exp.runs.split(",") if r.strip()}
        unknown = wanted - {r.name for r in runs}
        if unknown:
            raise ValueError(f"exp.runs: unknown run(s) {sorted(unknown)}; known: {', '.join(r.name for r in runs)}")
        runs = [r for r in runs if r.name in wanted]
    return runs


def claim_runs(cfg: C.Config) -> tuple[str, ...]:
    """The runs whose rows the claims compare (repro/claims.py), for `exp.seed_runs=claims`."""
    lams = [lam for lam in cfg.exp.lambdas if lam != cfg.denoiser.dash_weight]
    paper_sweeps = {f"{kind}:{p:g}" for kind, p in SWEEP_SETTINGS}     # the stability claim reads these
    return tuple(dict.fromkeys((
            "baseline", "baseline_filtered", "ours", "ours_filtered", "encoder_zeroshot", "encoder_distilled",
            *(f"fusion:{f}" for f in ("add", "concat", "duet", *STANDARD_FUSIONS)), "loss:infonce", "loss:token",
            *([lambda_key(max(lams))] if lams else []), "sweep:cfg",
            *(f"sweep:{item}" for item in cfg.exp.sweep if item in paper_sweeps))))


def seed_replicas(cfg: C.Config, runs: list[Run]) -> list[Run]:
    """Every run of `exp.seed_runs` again for each training seed of `exp.seeds`, as `<run>@seed<k>` with rows
    `<row>@seed<k>` (repro/claims.py pairs them by seed). Seed k changes the initialisation and the batch order;
    two runs with the same k on the same split share both. A replica that evaluates another run's weights
    (the guidance sweep) reads that run's replica of the same seed, which is added when missing.
    exp.seed_runs: run names, "claims" (the runs the claims compare, `claim_runs`) or "all"."""
    names = set()
    for item in cfg.exp.seed_runs:
        names |= {r.name for r in runs if not r.seed} if item == "all" else set(claim_runs(cfg)) if item == "claims" \
            else {item}
    known = {r.name: r for r in runs}
    unknown = names - set(known)
    if unknown and cfg.exp.seeds:
        raise ValueError(f"exp.seed_runs: unknown run(s) {sorted(unknown)}; known: {', '.join(known)}, claims, all")
    names |= {known[n].train_from for n in names if n in known and known[n].train_from}
    out = []
    for seed in cfg.exp.seeds:
        if seed == 0:
            raise ValueError("exp.seeds: seed 0 is the grid's own run; give the extra seeds (1, 2, ...)")
        for r in [r for r in runs if r.name in names and f"{r.name}@seed{seed}" not in known]:
            out.append(dataclasses.replace(
                r, name=f"{r.name}@seed{seed}", seed=seed, aliases={}, real_key=None,
                train_from=f"{r.train_from}@seed{seed}" if r.train_from else None,
                rows=tuple((_with_seed(k, seed), st) for k, st in r.rows)))
    return out


def _with_seed(key, seed: int):
    """A row key's replica for a training seed: `<key>@seed<k>` (a typed key's own with_seed when it has one)."""
    return key.with_seed(seed) if hasattr(key, "with_seed") else f"{key}@seed{seed}"


def find_run(cfg: C.Config, name: str) -> tuple[Run, Run]:
    """(the run called `name`, the run whose weights it uses) in the full grid (exp.runs ignored: a sweep may
    be selected without the run it reads)."""
    full = dataclasses.replace(cfg, exp=dataclasses.replace(cfg.exp, runs=""))
    runs = {r.name: r for r in grid(full)}
    if name not in runs:
        raise ValueError(f"run {name!r}: expected one of {', '.join(runs)}")
    run = runs[name]
    return run, runs[run.train_from] if run.train_from else run


def safe_name(name: str) -> str:
    """A run name as a folder name."""
    return name.replace(":", "__").replace("+", "_")


RANDOM_DROP = "random_drop:"    # split "random_drop:<seed>": train.txt less a seeded random drop (random_drop_ids)


def random_drop_ids(train: list[str], filtered: list[str], seed: int, data_seed: int) -> set[str]:
    """The random-drop control's training clips: `train` less a random sample of as many clips as the cleaning
    removed (len(train) - len(filtered)), drawn from np.random.default_rng([data_seed, 7307, seed])."""
    train = sorted(set(train))
    removed = len(train) - len(set(filtered) & set(train))
    rng = np.random.default_rng([int(data_seed), 7307, int(seed)])
    drop = set(rng.choice(train, size=removed, replace=False).tolist()) if removed else set()
    return set(train) - drop


def train_ids(cfg: C.Config, split: str) -> set[str] | None:
    """Clip IDs allowed in a split: None for "all", the cleaning stage's train_filtered.txt for "filtered",
    random_drop_ids for "random_drop:<seed>" (needs the cleaning stage too: it drops as many clips)."""
    if split == "all":
        return None
    if split.startswith(RANDOM_DROP):
        filtered = train_ids(cfg, "filtered")
        train = (data_root(cfg) / "train.txt").read_text().split()
        return random_drop_ids(train, sorted(filtered), int(split[len(RANDOM_DROP):]), cfg.data.seed)
    path = paths.stage_dir(cfg.profile, "clean") / "train_filtered.txt"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the filtered runs need the cleaning stage (motionduet-lite clean)")
    return set(path.read_text().split())


def split_hash(cfg: C.Config, split: str) -> str:
    """Identity of a split's clip lists: "" for "all", else a hash of the cleaning stage's train_filtered.txt and
    kept.txt, so a run (and its results) on the filtered data is redone when the cleaning decisions change."""
    if split == "all":
        return ""
    folder = paths.stage_dir(cfg.profile, "clean")
    parts = [(folder / n).read_bytes() for n in ("train_filtered.txt", "kept.txt") if (folder / n).is_file()]
    return mio.sha256_bytes(b"\0".join(parts))[:12]


def kept_ids(cfg: C.Config) -> set[str]:
    path = paths.stage_dir(cfg.profile, "clean") / "kept.txt"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the filtered test set needs the cleaning stage (motionduet-lite clean)")
    return set(path.read_text().split())


# ---- shards: the grid split over machines (`reproduce --shard i/n`, evaluation.stage_denoisers) ----
def run_cost(cfg: C.Config, run: Run) -> float:
    """A rough cost of one run in denoiser forward passes, only to balance shards: training (steps x batch,
    x3 for the backward; none for a run that evaluates another's weights) plus each row's sampling (replications
    x test items x sample steps, x2 with guidance). Not a prediction of seconds."""
    den = dataclasses.replace(cfg.denoiser, **{k: v for k, v in run.denoiser.items()
                                               if k in {f.name for f in dataclasses.fields(C.DenoiserConfig)}})
    train = 0 if run.train_from else 3 * den.steps * den.batch_size
    items = cfg.exp.test_items if cfg.exp.test_items > 0 else 256
    rows = sum((2 if st.get("mode", "none") != "none" else 1) for _, st in run.rows) + (run.real_key is not None)
    return float(train + rows * cfg.eval.replications * items * cfg.exp.sample_steps)


def assign_shards(cfg: C.Config, runs: list[Run], count: int) -> dict[str, int]:
    """{run name: shard} for `count` shards: a pure function of the grid and the count (every machine computes
    the same). Runs that read the same weights (a guidance sweep and the run it samples, `train_from`) form one
    group and go to one shard, so no run is trained twice; groups go, costliest first (run_cost; ties by name),
    to the shard with the least cost so far (ties: the lowest index)."""
    if count < 1:
        raise ValueError(f"shards: expected a count >= 1, got {count}")
    groups: dict[str, list[Run]] = {}
    for r in sorted(runs, key=lambda r: r.name):
        groups.setdefault(r.train_from or r.name, []).append(r)
    order = sorted(groups.items(), key=lambda kv: (-sum(run_cost(cfg, r) for r in kv[1]), kv[0]))
    load, out = [0.0] * count, {}
    for _, members in order:
        k = min(range(count), key=lambda i: (load[i], i))
        load[k] += sum(run_cost(cfg, r) for r in members)
        out.update({r.name: k for r in members})
    return out


def shard_runs(cfg: C.Config, runs: list[Run], index: int, count: int) -> list[Run]:
    """The runs of `runs` (grid order kept) that shard `index` of `count` trains and evaluates (assign_shards)."""
    if not 0 <= index < count:
        raise ValueError(f"shard: expected i/n with 0 <= i < n, got {index}/{count}")
    where = assign_shards(cfg, runs, count)
    return [r for r in runs if where[r.name] == index]
