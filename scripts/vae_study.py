"""Lite VAE study: train VAE variants in the background (resumable), then score them on the lite test split.

    python scripts/vae_study.py train NAME [--until 07:30] [--max-steps 20000] [--set vae.kl_reduction=sum ...]
                                           [--init weights/lite/ours_filtered]   # start from a saved VAE
                                           [--init weights/lite/vae-four-cycle/ckpt]   # or a VAE checkpoint
    python scripts/vae_study.py eval NAME [NAME ...]          # -> results/lite/vae_study.json (one row each)
    python scripts/vae_study.py eval-weights NAME FOLDER      # score a saved pipeline's VAE (e.g. weights/lite/...)
    python scripts/vae_study.py measures NAME [--checks punch_hand lean]   # what those checks see, source vs recon
    python scripts/vae_study.py export NAME                   # -> weights/lite/vae/ (checkpoint, config, losses)
    python scripts/vae_study.py export NAME --folder vae-two-cycle --set vae.finetune_steps=4000 \
        vae.finetune_decay=1600 --first-cycle weights/lite/vae/ckpt   # a second cycle, shipped beside

Training uses the reproduce stage's pieces (experiments.LengthBuckets, the training split, the same step loss)
in <cache>/lite/runs/vae_study/NAME/ckpt, one torch thread, in chunks of `--chunk` steps, each a resumed
train.train call: stop the process any time and rerun the same command to continue (at most one chunk is lost;
the learning rate is constant after warm-up, so a run extended in chunks equals one run of the same length).

Scores (posterior mean, encode -> decode), on every whole-clip lite test item (no crop):
    rec_mse            mean squared error on normalised features, valid frames
    mpjpe_mm           mean per-joint position error of the rebuilt joints relative to the root (MLD's
                       root-aligned MPJPE), millimetres; global_mpjpe_mm: the same on world positions
    root_travel_ratio  median over travelling clips (source net XZ displacement > 0.5 m) of recon / source
    side_gain          how much of the left/right difference survives: the least-squares slope of the
                       reconstructed against the source height difference y_left - y_right of the paired joints
                       (skeleton.LEFT_JOINTS / RIGHT_JOINTS), over every frame (1 = kept, 0 = a symmetric average;
                       the "which hand" and "which foot" attribute checks read this difference)
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import torch  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from motionduet_lite import config as C  # noqa: E402
from motionduet_lite import experiments as X  # noqa: E402
from motionduet_lite import io as mio  # noqa: E402
from motionduet_lite import paths  # noqa: E402

RESULTS = REPO / "results" / "lite" / "vae_study.json"
TRAVEL_MIN_M = 0.5


def study_dir(name: str) -> Path:
    return paths.stage_dir("lite", "runs") / "vae_study" / name


def _cfg_for(name: str, overrides: list[str] | None) -> C.Config:
    folder = study_dir(name)
    saved = folder / "overrides.json"
    if overrides is None or (not overrides and saved.is_file()):
        if not saved.is_file():
            raise FileNotFoundError(f"{saved}: no such study run; start it with `train {name} --set ...`")
        overrides = mio.load_json(saved)
    elif saved.is_file() and mio.load_json(saved) != list(overrides):
        raise ValueError(f"{saved}: run {name} was started with {mio.load_json(saved)}, not {overrides}; "
                         "pick another name")
    return C.load("lite", list(overrides)), list(overrides)


def train(name: str, overrides: list[str], until: str | None, max_steps: int, chunk: int,
          init: str | None = None) -> None:
    from motionduet_lite.dataset import HumanML3D, collate
    from motionduet_lite.models import MotionVAE, vae_training_step
    from motionduet_lite.train import train as run_train

    torch.set_num_threads(1)
    cfg, overrides = _cfg_for(name, overrides)
    folder = study_dir(name)
    folder.mkdir(parents=True, exist_ok=True)
    mio.save_json(folder / "overrides.json", overrides)
    root = X.data_root(cfg)
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, seed=cfg.data.seed)
    buckets = X.vae_buckets(cfg, root, ds)
    torch.manual_seed(cfg.data.seed)
    vae = MotionVAE(cfg.vae)
    ckpt = folder / "ckpt"
    if init and not (ckpt / "state.json").is_file():                 # warm start (the step count restarts at 0)
        from safetensors.torch import load_file
        src = REPO / init
        # a saved pipeline (vae.safetensors) or a training checkpoint folder, e.g. weights/lite/vae-four-cycle/ckpt
        vae.load_state_dict(load_file(str(src / "vae.safetensors" if (src / "vae.safetensors").is_file()
                                          else src / "model.safetensors")))
        mio.save_json(folder / "init.json", {"init": init})
    vae.set_feature_stats(ds.mean, ds.std)

    def step_loss(step):
        ds.rng.seed(step)
        b = collate([ds[int(i)] for i in buckets.sample(step)])
        return vae_training_step(vae, {"motion": b["motion"], "lengths": b["length"]})

    stop = None
    if until:
        h, m = map(int, until.split(":"))
        now = dt.datetime.now(dt.timezone.utc)
        stop = now.replace(hour=h, minute=m, second=0, microsecond=0)
    done = mio.load_json(ckpt / "state.json")["step"] if (ckpt / "state.json").is_file() else 0
    print(f"{name}: {len(ds)} items, {buckets.n_batches} batches an epoch, resuming at step {done}", flush=True)
    while done < max_steps and (stop is None or dt.datetime.now(dt.timezone.utc) < stop):
        target = min(max_steps, done + chunk)
        t0 = time.perf_counter()
        hist = run_train(vae, step_loss, target, cfg.vae.lr, ckpt, cfg.vae, save_every=chunk, seed=cfg.data.seed,
                         warmup=100, desc=name, progress=False, decay=cfg.vae.decay_steps, schedule_steps=max_steps)
        rec = np.mean(hist["rec"][-chunk:])
        print(f"{name}: step {target}, rec {rec:.4f}, joint {np.mean(hist['joint'][-chunk:]):.4f}, "
              f"{(time.perf_counter() - t0) / max(1, target - done):.2f} s/step", flush=True)
        done = target


def _test_clips(cfg: C.Config):
    from motionduet_lite.dataset import HumanML3D
    root = X.data_root(cfg)
    test = HumanML3D(root, "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, random_crop=False)
    u = cfg.data.unit_length
    clips = [(cid, m[:len(m) // u * u]) for cid, m, _ in test.items if "#" not in cid]
    return clips, test.mean, test.std


@torch.no_grad()
def score(vae, clips, mean: np.ndarray, std: np.ndarray, batch: int = 64) -> dict:
    """rec_mse (normalised), mpjpe_mm (root-aligned), global_mpjpe_mm, root_travel_ratio; posterior mean."""
    from motionduet_lite.features import features_to_joints
    vae.eval()
    order = np.argsort([len(m) for _, m in clips])
    from motionduet_lite.skeleton import LEFT_JOINTS, RIGHT_JOINTS
    left, right = list(LEFT_JOINTS), list(RIGHT_JOINTS)
    sq, n_el, err, err_g, n_j, ratios, travel_src = 0.0, 0, 0.0, 0.0, 0, [], []
    side_xy, side_xx = 0.0, 0.0
    for s in range(0, len(order), batch):
        idx = order[s:s + batch]
        T = max(len(clips[i][1]) for i in idx)
        x = torch.zeros(len(idx), T, 263)
        for k, i in enumerate(idx):
            x[k, :len(clips[i][1])] = torch.from_numpy((clips[i][1] - mean) / std)
        lengths = torch.tensor([len(clips[i][1]) for i in idx])
        mu = vae.encode(x, lengths, sample=False)[1]
        rec = vae.decode(mu, lengths, max_len=T)
        valid = (torch.arange(T)[None] < lengths[:, None])
        sq += float(((rec - x) ** 2 * valid[..., None]).sum())
        n_el += int(valid.sum()) * 263
        m_t, s_t = torch.from_numpy(mean), torch.from_numpy(std)
        j_rec, j_src = features_to_joints(rec * s_t + m_t, check=False), features_to_joints(x * s_t + m_t, check=False)
        err += float(((j_rec - j_rec[..., :1, :] - j_src + j_src[..., :1, :]).norm(dim=-1) * valid[..., None]).sum())
        err_g += float(((j_rec - j_src).norm(dim=-1) * valid[..., None]).sum())
        n_j += int(valid.sum()) * 22
        a_src = (j_src[..., left, 1] - j_src[..., right, 1]) * valid[..., None]      # (B, T, 8) metres
        a_rec = (j_rec[..., left, 1] - j_rec[..., right, 1]) * valid[..., None]
        side_xy += float((a_src * a_rec).sum())
        side_xx += float((a_src * a_src).sum())
        for k, L in enumerate(lengths.tolist()):
            d_src = float((j_src[k, L - 1, 0, [0, 2]] - j_src[k, 0, 0, [0, 2]]).norm())
            d_rec = float((j_rec[k, L - 1, 0, [0, 2]] - j_rec[k, 0, 0, [0, 2]]).norm())
            travel_src.append(d_src)
            if d_src > TRAVEL_MIN_M:
                ratios.append(d_rec / d_src)
    return {"rec_mse": sq / n_el, "mpjpe_mm": 1000 * err / n_j, "global_mpjpe_mm": 1000 * err_g / n_j,
            "root_travel_ratio": float(np.median(ratios)) if ratios else None,
            "side_gain": side_xy / side_xx if side_xx > 0 else None,
            "n_clips": len(clips), "n_travelling": len(ratios)}


def _update_results(name: str, row: dict) -> None:
    data = mio.load_json(RESULTS) if RESULTS.is_file() else {"rows": {}}
    data["about"] = ("Lite VAE study (scripts/vae_study.py): posterior-mean reconstruction of every whole-clip "
                     f"lite test item; root_travel_ratio over clips whose source travels > {TRAVEL_MIN_M} m")
    data["rows"][name] = row
    mio.save_json(RESULTS, data)


def evaluate(names: list[str]) -> None:
    from motionduet_lite.models import MotionVAE
    from motionduet_lite.train import load_checkpoint
    torch.set_num_threads(1)
    for name in names:
        cfg, overrides = _cfg_for(name, None)
        clips, mean, std = _test_clips(cfg)
        vae = MotionVAE(cfg.vae)
        step, hist = load_checkpoint(study_dir(name) / "ckpt", vae)
        row = score(vae, clips, mean, std)
        tail = max(1, len(hist["loss"]) // 10)
        init = study_dir(name) / "init.json"
        row.update(init=mio.load_json(init)["init"] if init.is_file() else None)
        row.update(steps=step, train_seconds=round(hist["seconds"], 1),
                   seconds_per_step=round(hist["seconds"] / max(1, step), 3),
                   train_rec_last10pct=float(np.mean(hist["rec"][-tail:])),
                   train_loss_last10pct=float(np.mean(hist["loss"][-tail:])),
                   overrides=overrides, vae_config=cfg.vae, config_hash=mio.config_hash(cfg.vae))
        _update_results(name, row)
        print(name, json.dumps({k: row[k] for k in ("steps", "rec_mse", "mpjpe_mm", "root_travel_ratio")}))


@torch.no_grad()
def measures(name: str, checks: list[str]) -> None:
    """What the attribute checks (eval/attributes.py) measure on the source and on the reconstruction of every
    whole-clip test item whose first caption states one of `checks`: the stated side's value and the other side's
    (e.g. how far each wrist reaches forward for punch_hand). Written to the study JSON's "measures"[name]."""
    from motionduet_lite.dataset import HumanML3D
    from motionduet_lite.eval import attributes as AT
    from motionduet_lite.features import features_to_joints
    from motionduet_lite.models import MotionVAE
    from motionduet_lite.train import load_checkpoint
    torch.set_num_threads(1)
    cfg, _ = _cfg_for(name, None)
    vae = MotionVAE(cfg.vae)
    load_checkpoint(study_dir(name) / "ckpt", vae)
    vae.eval()
    test = HumanML3D(X.data_root(cfg), "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length,
                     random_crop=False)
    u = cfg.data.unit_length
    out: dict = {k: {"items": []} for k in checks}
    for cid, motion, caps in test.items:
        stated = AT.parse_caption(caps[0].text)
        keys = [k for k in checks if k in stated]
        if "#" in cid or not keys:
            continue
        m = motion[:len(motion) // u * u]
        x = torch.from_numpy(((m - test.mean) / test.std).astype(np.float32))[None]
        lengths = torch.tensor([len(m)])
        rec = vae.decode(vae.encode(x, lengths, sample=False)[1], lengths, max_len=len(m))[0].numpy()
        joints = {"source": features_to_joints(m.astype(np.float32)),
                  "reconstruction": features_to_joints((rec * test.std + test.mean).astype(np.float32))}
        for k in keys:
            side = stated[k]
            item = {"id": cid, "caption": caps[0].text, "stated": side}
            for which, j in joints.items():
                got, raw = AT.measure(j, k, side)
                item[which] = {"shows": got, "stated_side": float(raw[side]), "other_side": float(raw[AT.OTHER[side]])}
            out[k]["items"].append(item)
    train = HumanML3D(X.data_root(cfg), "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length)
    firsts = [AT.parse_caption(caps[0].text) for cid, _, caps in train.items if "#" not in cid]
    for k, v in out.items():
        v["train_share"] = sum(k in st for st in firsts) / len(firsts)     # training clips whose caption states it
        for which in ("source", "reconstruction"):
            v[which] = {f: float(np.mean([it[which][f] for it in v["items"]])) for f in ("stated_side", "other_side")}
            v[which]["passed"] = sum(it[which]["shows"] == it["stated"] for it in v["items"])
        v["n"] = len(v["items"])
    data = mio.load_json(RESULTS)
    data.setdefault("measures", {})[name] = out
    mio.save_json(RESULTS, data)
    for k, v in out.items():
        print(k, v["n"], {w: v[w] for w in ("source", "reconstruction")})


def measures_sentence(d: dict, name: str) -> str:
    """The README's account of the checks the VAE fails, from the study JSON's "measures"[name]."""
    what = {"punch_hand": "the furthest forward reach of each wrist", "lean": "the largest lean of the head to each side"}
    parts = []
    for k, v in d["measures"][name].items():
        s, r = v["source"], v["reconstruction"]
        parts.append(f"`{k}` on {v['n']} clips, {what.get(k, 'its measure')} in metres: the named side "
                     f"{s['stated_side']:.2f} and the other {s['other_side']:.2f} in the source, "
                     f"{r['stated_side']:.2f} and {r['other_side']:.2f} in the reconstruction "
                     f"({s['passed']} and {r['passed']} of {v['n']} pass; {100 * v['train_share']:.1f}% of the "
                     f"training clips' captions state it)")
    return f"On `{name}`: " + "; ".join(parts)


def evaluate_weights(name: str, folder: str) -> None:
    from safetensors.torch import load_file
    from motionduet_lite.models import MotionVAE
    torch.set_num_threads(1)
    cfg = C.load("lite")
    d = json.loads((Path(folder) / "config.json").read_text())
    vcfg = C._build_section(C.VAEConfig, "lite", d["vae"])
    vae = MotionVAE(vcfg)
    vae.load_state_dict(load_file(str(Path(folder) / "vae.safetensors")))
    clips, mean, std = _test_clips(cfg)
    row = score(vae, clips, mean, std)
    row.update(source=str(Path(folder).resolve().relative_to(REPO)), vae_config=vcfg)
    _update_results(name, row)
    print(name, json.dumps({k: row[k] for k in ("rec_mse", "mpjpe_mm", "root_travel_ratio")}))


def export(name: str, overrides: list[str], folder: str, first_cycle: list[str] | None) -> None:
    """The study run's VAE as weights/lite/<folder>/ (experiments.training.ship_vae: the checkpoint, losses.csv
    and config.json with the hashes and this run's scores), which `reproduce --profile lite` (with `overrides`,
    for a folder other than "vae") then reuses. The lite profile plus `overrides` must be this run's config
    (vae.steps, or vae.finetune_steps for a second cycle, = the steps it reached). A second cycle (a run started
    with --init) also needs `first_cycle`, the first cycle's checkpoint folder (its losses are shipped beside);
    a later restart (vae.finetune_cycles > 1) every earlier cycle's, first cycle first."""
    from motionduet_lite.experiments import training
    cfg = C.load("lite", overrides)
    row = mio.load_json(RESULTS)["rows"][name]
    scores = {k: row.get(k) for k in ("rec_mse", "mpjpe_mm", "global_mpjpe_mm", "root_travel_ratio", "side_gain")}
    dst = training.ship_vae(cfg, study_dir(name) / "ckpt", {"study_run": name, "overrides": overrides,
                                                            "scores": scores},
                            first_cycle=[REPO / f for f in first_cycle] if first_cycle else None, name=folder)
    print(f"exported {name} to {dst}")


def readme_sentence(d: dict) -> str:
    """The README's account of the second VAE cycle, from results/lite/vae_study.json: the rows named in its
    "readme" entry (the shipped first cycle, rescored, the second cycles and any third, fourth or fifth cycle, each
    started from the last cycle before it)."""
    spec = d["readme"]
    first = d["rows"][spec["first_cycle"]]

    def part(r):
        return (f"MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, global MPJPE {r['global_mpjpe_mm']:.0f} mm, "
                f"side gain {r['side_gain']:.2f}")
    out = [f"The shipped VAE (4,000 steps) keeps almost none of a motion's left/right difference: {part(first)}"]
    for name in spec["second_cycles"]:
        r = d["rows"][name]
        out.append(f"a second cycle of {r['steps']:,} steps from it (`{name}`): {part(r)}")
    before = spec["second_cycles"][-1]
    for ordinal in ("third", "fourth", "fifth"):             # each later restart starts from the last of the one before
        names = spec.get(f"{ordinal}_cycles", [])
        for name in names:
            r = d["rows"][name]
            out.append(f"a {ordinal} cycle of {r['steps']:,} steps from `{before}` (`{name}`): {part(r)}")
        before = names[-1] if names else before
    early = [(n, d["rows"][n]) for n in spec.get("early", [])]
    if early:
        out.append("runs from scratch stopped early score side gain "
                   + ", ".join(f"{round(r['side_gain'], 2) + 0.0:.2f} (`{n}`, {r['steps']:,} steps)" for n, r in early))
    return "; ".join(out) + " (`results/lite/vae_study.json`)."


def _token_part(rows: dict, name: str, fallback: str) -> str:
    r = rows[name]
    n = r["vae_config"]["latent_tokens"]
    train = r.get("train_rec_last10pct") or rows[fallback]["train_rec_last10pct"]
    return (f"{n} token{'s' if n > 1 else ''} (`{name}`): MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, "
            f"global MPJPE {r['global_mpjpe_mm']:.0f} mm, side gain {r['side_gain']:.2f}, training "
            f"reconstruction loss {train:.3f} over the last 10% of steps")


def tokens_sentence(d: dict) -> str:
    """The README's account of the latent-token runs, from the study JSON's "readme"["tokens"]: rows trained from
    scratch on one schedule that differ only in vae.latent_tokens (the first the shipped one-token VAE, its
    number of steps and training loss in the row named by "readme"["tokens_time"])."""
    spec, rows = d["readme"], d["rows"]
    steps = rows[spec["tokens_time"]]["steps"]
    timed = [n for n in spec["tokens"] if rows[n].get("seconds_per_step")]
    return (f"From scratch on the same {steps:,}-step schedule, a latent of "
            + "; ".join(_token_part(rows, n, spec["tokens_time"]) for n in spec["tokens"])
            + " (`results/lite/vae_study.json`; "
            + " and ".join(f"{rows[n]['seconds_per_step']:.2f}" for n in timed) + " s a step for "
            + " and ".join(f"`{n}`" for n in timed) + ", trained side by side on two cores).")


def tokens_second_sentence(d: dict) -> str:
    """The same for "readme"["tokens_second"]: a second cycle (warm restart) of one length from each of the
    "tokens" runs, in the same order."""
    spec, rows = d["readme"], d["rows"]
    names = spec["tokens_second"]
    steps = {rows[n]["steps"] for n in names}
    assert len(steps) == 1, f"tokens_second: the restarts differ in length ({sorted(steps)})"
    return (f"A second cycle of {steps.pop():,} steps from each of them (a warm restart, as above): "
            + "; ".join(_token_part(rows, n, n) for n in names) + " (`results/lite/vae_study.json`).")


def balance_sentence(d: dict) -> str:
    """The README's account of the action-balanced restart, from "readme"["balance"] = [control, balanced]: two
    restarts of one length from the same VAE that differ only in vae.finetune_balance, with what the side-named
    checks that the VAE fails measure on each ("measures")."""
    control, balanced = d["readme"]["balance"]
    rows, meas = d["rows"], d["measures"]
    r0, r1 = rows[control], rows[balanced]
    a1 = r1["vae_config"]["finetune_balance"]

    def scores(r):
        return f"MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, side gain {r['side_gain']:.2f}"

    def checks(name):
        return ", ".join(f"`{k}` named side {v['reconstruction']['stated_side']:.2f} m against the other's "
                         f"{v['reconstruction']['other_side']:.2f} ({v['reconstruction']['passed']} of {v['n']} pass)"
                         for k, v in meas[name].items())
    return (f"A further restart of {r0['steps']:,} steps from `{r0['init']}` drawing every clip once an epoch "
            f"(`{control}`): {scores(r0)}; {checks(control)}. The same restart drawing clips with weight "
            f"n_a^-{a1:g} by their action's count n_a (`vae.finetune_balance={a1:g}`, `{balanced}`): {scores(r1)}; "
            f"{checks(balanced)} (`results/lite/vae_study.json`).")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("name")
    t.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. vae.kl_reduction=sum")
    t.add_argument("--until", default=None, help="UTC HH:MM after which no new chunk starts")
    t.add_argument("--max-steps", type=int, default=20000)
    t.add_argument("--chunk", type=int, default=100)
    t.add_argument("--init", default=None, help="a saved pipeline folder (its vae.safetensors) or a VAE checkpoint folder (its model.safetensors) that starts the run")
    e = sub.add_parser("eval")
    e.add_argument("names", nargs="+")
    ms = sub.add_parser("measures")
    ms.add_argument("name")
    ms.add_argument("--checks", nargs="+", default=["punch_hand", "lean"])
    w = sub.add_parser("eval-weights")
    w.add_argument("name")
    w.add_argument("folder")
    x = sub.add_parser("export")
    x.add_argument("name")
    x.add_argument("--set", nargs="*", default=[], help="the lite overrides that give this run's config")
    x.add_argument("--folder", default="vae", help="weights/lite/<folder>: vae (the profile's) or vae-<name>")
    x.add_argument("--first-cycle", nargs="+", default=None,
                   help="a second cycle's first-cycle checkpoint folder (a later restart: every earlier cycle's)")
    a = p.parse_args(argv)
    if a.cmd == "train":
        train(a.name, a.set, a.until, a.max_steps, a.chunk, a.init)
    elif a.cmd == "eval":
        evaluate(a.names)
    elif a.cmd == "measures":
        measures(a.name, a.checks)
    elif a.cmd == "eval-weights":
        evaluate_weights(a.name, a.folder)
    else:
        export(a.name, a.set, a.folder, a.first_cycle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
