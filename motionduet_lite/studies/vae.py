"""Lite VAE study: train VAE variants in the background (resumable), score them on the lite test split, ship one.

    motionduet-lite study vae train NAME [--until 07:30] [--max-steps 20000] [--set vae.kl_reduction=sum ...]
                                         [--init weights/lite/ours_filtered]   # start from a saved VAE
                                         [--init weights/lite/vae/ckpt]   # or a VAE checkpoint
    motionduet-lite study vae eval NAME [NAME ...]          # -> results/lite/vae_study.json (one row each)
    motionduet-lite study vae eval-weights NAME FOLDER      # score a saved pipeline's VAE (e.g. weights/lite/...)
    motionduet-lite study vae stride-figure                 # -> figures/vae_stride.png (walk steps, source vs VAE)
    motionduet-lite study vae train-walks NAME CKPT         # does it glide on its own training walks too?
    motionduet-lite study vae export NAME --set ... --first-cycle ...  # -> weights/lite/vae/ (the profile's VAE)
    motionduet-lite study vae park NAME                     # -> weights/lite/vae_training/NAME/ (to commit)

Training uses the reproduce stage's pieces (repro.training.vae_buckets, the training split, the same step loss)
in <cache>/lite/runs/vae_study/NAME/ckpt, one torch thread, in chunks of `--chunk` steps, each a resumed
train.train call: stop the process any time and rerun the same command to continue (at most one chunk is lost;
the learning rate is constant after warm-up, so a run extended in chunks equals one run of the same length).
A run that must go on in another sitting, on another machine: `park NAME` copies its checkpoint and overrides to
weights/<profile>/vae_training/NAME/ (commit it); `train NAME` on a machine without the run in its cache starts
from that parked copy, at its step.

Scores (posterior mean, encode -> decode), on every whole-clip lite test item (no crop):
    rec_mse            mean squared error on normalised features, valid frames
    mpjpe_mm           mean per-joint position error of the rebuilt joints relative to the root (MLD's
                       root-aligned MPJPE; quality.mpjpe_mm), millimetres, frame-weighted over the clips;
                       global_mpjpe_mm: the same on world positions
    root_travel_ratio  median over travelling clips (source net XZ displacement > 0.5 m) of recon / source
                       (quality.travel_ratios)
    side_gain          how much of the left/right difference survives: the least-squares slope of the
                       reconstructed against the source height difference y_left - y_right of the paired joints
                       (skeleton.LEFT_JOINTS / RIGHT_JOINTS), over every frame (1 = kept, 0 = a symmetric average;
                       the "which hand" and "which foot" attribute checks read this difference)

The study JSON also holds the sections of four steps that were removed once their conclusions were recorded
("measures", "breakdown", "fit_walks", "generated_strides"); the sentence functions below still quote them, and
docs/studies.md says what each found.
"""
from __future__ import annotations

import csv
import datetime as dt
import json
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from matplotlib.figure import Figure
from safetensors.torch import load_file, save

from .. import config as C
from .. import io as mio
from .. import paths
from .. import repro as X
from ..dataset import HumanML3D, collate
from ..features import features_to_joints
from ..models import MotionVAE, vae_training_step
from ..repro import training
from ..repro import attributes as AT
from ..repro.attributes import stride
from ..skeleton import LEFT_JOINTS, RIGHT_JOINTS
from ..synth.checks import foot_skating
from ..train import load_checkpoint
from ..train import train as run_train
from ..viz import save_figure
from .quality import TRAVEL_MIN_M, mpjpe_mm, travel_ratios

REPO = paths.REPO_ROOT
RESULTS = REPO / "results" / "lite" / "vae_study.json"


def study_dir(name: str, profile: str = "lite") -> Path:
    return paths.stage_dir(profile, "runs") / "vae_study" / name


def results_file(profile: str = "lite") -> Path:
    """The study JSON: results/lite/vae_study.json for lite, else in the profile's cache."""
    return RESULTS if profile == "lite" else paths.cache_root() / profile / "vae_study.json"


def _cfg_for(name: str, overrides: list[str] | None, profile: str = "lite") -> tuple[C.Config, list[str]]:
    folder = study_dir(name, profile)
    saved = folder / "overrides.json"
    if overrides is None or (not overrides and saved.is_file()):
        if not saved.is_file():
            raise FileNotFoundError(f"{saved}: no such study run; start it with `train {name} --set ...`")
        overrides = mio.load_json(saved)
    elif saved.is_file() and mio.load_json(saved) != list(overrides):
        raise ValueError(f"{saved}: run {name} was started with {mio.load_json(saved)}, not {overrides}; "
                         "pick another name")
    return C.load(profile, list(overrides)), list(overrides)


def stop_time(until: str, now: dt.datetime) -> dt.datetime:
    """The next UTC moment at `until` ("HH:MM") after `now`: a time of day earlier than now means tomorrow's."""
    try:
        h, m = map(int, until.split(":"))
        stop = now.replace(hour=h, minute=m, second=0, microsecond=0)
    except ValueError:
        raise ValueError(f"--until {until!r}: expected a UTC time of day HH:MM, e.g. 07:30") from None
    return stop if stop > now else stop + dt.timedelta(days=1)


def parked_dir(name: str, profile: str = "lite") -> Path:
    """Where `park` puts a run to commit: weights/<profile>/vae_training/NAME (overrides.json and ckpt/)."""
    return paths.weights_dir() / profile / "vae_training" / name


def park(name: str, profile: str = "lite") -> Path:
    """Copy study run NAME's checkpoint, overrides and warm start (init.json) from the cache to parked_dir
    (written beside, then renamed into place), so the run can be committed and resumed elsewhere; the folder. A
    run that has reached the end of its schedule (vae.steps) is parked without its optimiser state, which only a
    resume needs (a third of the size): it stays an earlier cycle a shipped chain can name (ship_vae)."""
    src = study_dir(name, profile)
    if not (src / "ckpt" / "state.json").is_file():
        raise FileNotFoundError(f"{src / 'ckpt' / 'state.json'}: no checkpoint of study run {name} to park "
                                f"(train it first)")
    finished = (mio.load_json(src / "ckpt" / "state.json")["step"]
                >= C.load(profile, mio.load_json(src / "overrides.json")).vae.steps)
    dst = parked_dir(name, profile)
    tmp = dst.with_name(dst.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for extra in ("overrides.json", "init.json"):
        if (src / extra).is_file():
            shutil.copy2(src / extra, tmp / extra)
    shutil.copytree(src / "ckpt", tmp / "ckpt",
                    ignore=shutil.ignore_patterns("optimizer.safetensors") if finished else None)
    shutil.rmtree(dst, ignore_errors=True)
    tmp.rename(dst)
    return dst


def _unpark(name: str, profile: str) -> int | None:
    """A parked run of NAME copied into the cache when the cache has none; its step, or None."""
    folder, parked = study_dir(name, profile), parked_dir(name, profile)
    if (folder / "ckpt" / "state.json").is_file() or not (parked / "ckpt" / "state.json").is_file():
        return None
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy2(parked / "overrides.json", folder / "overrides.json")
    shutil.rmtree(folder / "ckpt", ignore_errors=True)
    shutil.copytree(parked / "ckpt", folder / "ckpt")
    return int(mio.load_json(folder / "ckpt" / "state.json")["step"])


def _vae_weights(src: Path) -> Path:
    """The VAE weights of a saved pipeline (vae.safetensors) or of a checkpoint folder (model.safetensors)."""
    return src / "vae.safetensors" if (src / "vae.safetensors").is_file() else src / "model.safetensors"


def train(name: str, overrides: list[str], until: str | None, max_steps: int, chunk: int,
          init: str | None = None, profile: str = "lite") -> None:
    """Train (or resume) study run NAME of `profile` with `overrides` to `max_steps`, in chunks (module docstring)."""
    torch.set_num_threads(1)
    step = _unpark(name, profile)
    if step is not None:
        print(f"{name}: starting from the parked run in {parked_dir(name, profile)} (step {step})", flush=True)
    cfg, overrides = _cfg_for(name, overrides, profile)
    folder = study_dir(name, profile)
    folder.mkdir(parents=True, exist_ok=True)
    mio.save_json(folder / "overrides.json", overrides)
    root = X.data_root(cfg)
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, seed=cfg.data.seed)
    buckets = X.vae_buckets(cfg, root, ds)
    torch.manual_seed(cfg.data.seed)
    vae = MotionVAE(cfg.vae)
    ckpt = folder / "ckpt"
    if init and not (ckpt / "state.json").is_file():                 # warm start (the step count restarts at 0)
        src = REPO / init
        # a saved pipeline (vae.safetensors) or a training checkpoint folder, e.g. weights/lite/vae/ckpt
        got = vae.load_state_dict(load_file(str(_vae_weights(src))), strict=False)
        # a film decoder from a cross-attention VAE: its zero-initialised film map is new, nothing else may be
        new = [k for k in got.missing_keys if not (cfg.vae.decoder_arch == "film" and k.startswith("film."))]
        if new or got.unexpected_keys:
            raise ValueError(f"{src}: does not fit vae {overrides}: missing {new}, unexpected {got.unexpected_keys}")
        mio.save_json(folder / "init.json", {"init": init})
    vae.set_feature_stats(ds.mean, ds.std)

    def step_loss(step):
        ds.rng.seed(step)
        b = collate([ds[int(i)] for i in buckets.sample(step)])
        return vae_training_step(vae, {"motion": b["motion"], "lengths": b["length"]})

    stop = stop_time(until, dt.datetime.now(dt.timezone.utc)) if until else None
    done = mio.load_json(ckpt / "state.json")["step"] if (ckpt / "state.json").is_file() else 0
    print(f"{name}: {len(ds)} items, {buckets.n_batches} batches an epoch, resuming at step {done}", flush=True)
    while done < max_steps and (stop is None or dt.datetime.now(dt.timezone.utc) < stop):
        target = min(max_steps, done + chunk)
        t0 = time.perf_counter()
        hist = run_train(vae, step_loss, target, cfg.vae.lr, ckpt, cfg.vae, save_every=chunk, seed=cfg.data.seed,
                         warmup=min(100, max_steps // 10), desc=name, progress=False, decay=cfg.vae.decay_steps,
                         schedule_steps=max_steps)   # the warm-up of repro.training.train_vae
        rec = np.mean(hist["rec"][-chunk:])
        print(f"{name}: step {target}, rec {rec:.4f}, joint {np.mean(hist['joint'][-chunk:]):.4f}, "
              f"{(time.perf_counter() - t0) / max(1, target - done):.2f} s/step", flush=True)
        done = target


def _test_clips(cfg: C.Config):
    root = X.data_root(cfg)
    test = HumanML3D(root, "test", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, random_crop=False)
    u = cfg.data.unit_length
    clips = [(cid, m[:len(m) // u * u]) for cid, m, _ in test.items if "#" not in cid]
    return clips, test.mean, test.std


@torch.no_grad()
def _reconstruct(vae, x: torch.Tensor) -> torch.Tensor:
    """The posterior-mean reconstruction (encode -> mu -> decode) of one whole normalised clip x (1, T, F)."""
    lengths = torch.tensor([x.shape[1]])
    return vae.decode(vae.encode(x, lengths, sample=False)[1], lengths, max_len=x.shape[1])


STEPPING_M = 0.15      # a test clip counts as stepping when its source's stride (attributes.stride) exceeds this


def score(vae, clips, mean: np.ndarray, std: np.ndarray, batch: int = 64) -> dict:
    """rec_mse (normalised), mpjpe_mm (root-aligned), global_mpjpe_mm, root_travel_ratio, side_gain; posterior
    mean. The joint errors and travel ratios are quality.mpjpe_mm and quality.travel_ratios of each clip.
    The gait: stride_ratio, the median over stepping clips (source stride > STEPPING_M) of the reconstruction's
    stride over the source's (attributes.stride: the spread of one ankle's lead over the other along the facing;
    1 keeps the steps, 0 is a glide); skate_rec and skate_src, the mean foot-skating ratio (synth.checks) of the
    reconstructions and of the sources over every clip, and contact_speed_rec/_src, the mean speed (m/s) of
    feet in ground contact."""
    vae.eval()
    gait = {"ratio": [], "skate_rec": [], "skate_src": [], "speed_rec": [], "speed_src": []}
    order = np.argsort([len(m) for _, m in clips])
    left, right = list(LEFT_JOINTS), list(RIGHT_JOINTS)
    sq, n_el, err, err_g, n_frames, ratios = 0.0, 0, 0.0, 0.0, 0, []
    side_xy, side_xx = 0.0, 0.0
    m_t, s_t = torch.from_numpy(mean), torch.from_numpy(std)
    for s in range(0, len(order), batch):
        idx = order[s:s + batch]
        T = max(len(clips[i][1]) for i in idx)
        x = torch.zeros(len(idx), T, 263)
        for k, i in enumerate(idx):
            x[k, :len(clips[i][1])] = torch.from_numpy((clips[i][1] - mean) / std)
        lengths = torch.tensor([len(clips[i][1]) for i in idx])
        with torch.no_grad():
            rec = vae.decode(vae.encode(x, lengths, sample=False)[1], lengths, max_len=T)
        valid = (torch.arange(T)[None] < lengths[:, None])
        sq += float(((rec - x) ** 2 * valid[..., None]).sum())
        n_el += int(valid.sum()) * 263
        j_rec, j_src = features_to_joints(rec * s_t + m_t, check=False), features_to_joints(x * s_t + m_t, check=False)
        a_src = (j_src[..., left, 1] - j_src[..., right, 1]) * valid[..., None]      # (B, T, 8) metres
        a_rec = (j_rec[..., left, 1] - j_rec[..., right, 1]) * valid[..., None]
        side_xy += float((a_src * a_rec).sum())
        side_xx += float((a_src * a_src).sum())
        for k, L in enumerate(lengths.tolist()):
            r, src = j_rec[k, :L].numpy(), j_src[k, :L].numpy()
            err += mpjpe_mm(r, src) * L
            err_g += 1000.0 * float(np.linalg.norm(r - src, axis=-1).mean()) * L
            n_frames += L
            ratios += travel_ratios([r], [src], TRAVEL_MIN_M).tolist()
            s_src = stride(src)
            if s_src > STEPPING_M:
                gait["ratio"].append(stride(r) / s_src)
            f_rec, f_src = foot_skating(r), foot_skating(src)
            gait["skate_rec"].append(f_rec["skate_ratio"])
            gait["skate_src"].append(f_src["skate_ratio"])
            gait["speed_rec"].append(f_rec["contact_speed_mean"])
            gait["speed_src"].append(f_src["contact_speed_mean"])
    mean_of = {k: float(np.mean(v)) if v else None for k, v in gait.items()}
    return {"rec_mse": sq / n_el, "mpjpe_mm": err / n_frames, "global_mpjpe_mm": err_g / n_frames,
            "root_travel_ratio": float(np.median(ratios)) if ratios else None,
            "side_gain": side_xy / side_xx if side_xx > 0 else None,
            "stride_ratio": float(np.median(gait["ratio"])) if gait["ratio"] else None,
            "skate_rec": mean_of["skate_rec"], "skate_src": mean_of["skate_src"],
            "contact_speed_rec": mean_of["speed_rec"], "contact_speed_src": mean_of["speed_src"],
            "n_clips": len(clips), "n_travelling": len(ratios), "n_stepping": len(gait["ratio"])}


CURVE_FIELDS = ("steps", "train_seconds", "rec_mse", "mpjpe_mm", "root_travel_ratio", "side_gain", "stride_ratio",
                "skate_rec", "skate_src", "contact_speed_rec", "contact_speed_src")


def _update_results(name: str, row: dict, profile: str = "lite") -> None:
    out = results_file(profile)
    data = mio.load_json(out) if out.is_file() else {"rows": {}}
    data["about"] = ("Lite VAE study (motionduet-lite study vae): posterior-mean reconstruction of every whole-clip "
                     f"lite test item; root_travel_ratio over clips whose source travels > {TRAVEL_MIN_M} m")
    data["rows"][name] = row
    curve = data.setdefault("curves", {}).setdefault(name, [])          # every scoring of a run, by its step
    curve[:] = [c for c in curve if c["steps"] != row.get("steps")] + [
        {k: row.get(k) for k in CURVE_FIELDS}]
    curve.sort(key=lambda c: c["steps"] or 0)
    mio.save_json(out, data)


def evaluate(names: list[str], profile: str = "lite") -> None:
    """Score each study run of `names` (its last checkpoint) on the test split: one row each in the study JSON."""
    torch.set_num_threads(1)
    for name in names:
        cfg, overrides = _cfg_for(name, None, profile)
        clips, mean, std = _test_clips(cfg)
        vae = MotionVAE(cfg.vae)
        step, hist = load_checkpoint(study_dir(name, profile) / "ckpt", vae)
        row = score(vae, clips, mean, std)
        tail = max(1, len(hist["loss"]) // 10)
        init = study_dir(name, profile) / "init.json"
        row.update(init=mio.load_json(init)["init"] if init.is_file() else None)
        row.update(steps=step, train_seconds=round(hist["seconds"], 1),
                   seconds_per_step=round(hist["seconds"] / max(1, step), 3),
                   train_rec_last10pct=float(np.mean(hist["rec"][-tail:])),
                   train_loss_last10pct=float(np.mean(hist["loss"][-tail:])),
                   overrides=overrides, vae_config=cfg.vae, config_hash=mio.config_hash(cfg.vae))
        _update_results(name, row, profile)
        print(name, json.dumps({k: row[k] for k in ("steps", "rec_mse", "mpjpe_mm", "root_travel_ratio",
                                                     "stride_ratio", "skate_rec", "skate_src")}))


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


ANKLES = (7, 8)                                    # left, right ankle (skeleton.JOINT_NAMES)
ANKLE_Z = [4 + 3 * (j - 1) + 2 for j in ANKLES]    # their forward (z) root-relative position features (4:67)
LENGTH_BINS = ((0, 100), (100, 150), (150, 10_000))       # frames at 20 fps: under 5 s, 5-7.5 s, 7.5 s and over


def _bin_names() -> list[str]:
    return [f"{lo}-{hi - 1}" if hi < 10_000 else f"{lo}+" for lo, hi in LENGTH_BINS]


def breakdown_sentence(d: dict, name: str, top: int = 4) -> str:
    """The README's account of where the VAE's error lies, from the study JSON's "breakdown"[name]."""
    b = d["breakdown"][name]
    a = b["all"]["all"]
    acts = sorted(b["action"].items(), key=lambda kv: -kv[1]["mpjpe_mm"])
    low = sorted(b["action"].items(), key=lambda kv: kv[1]["mpjpe_mm"])[:2]
    frames = b["frames"]
    segs = b["segments"]

    def mm(v):
        return f"{v['mpjpe_mm']:.1f}"
    return (f"On `{name}` ({b['source']}) the frame-weighted MPJPE of the test clips is {mm(a)} mm; the clips "
            f"containing " + ", ".join(f"{k} ({mm(v)})" for k, v in acts[:top])
            + " lie highest, " + " and ".join(f"{k} ({mm(v)})" for k, v in low) + " lowest; by length "
            + ", ".join(f"{k} frames {mm(frames[k])}" for k in _bin_names() if k in frames) + "; by segments "
            + ", ".join(f"{k}: {mm(v)}" for k, v in sorted(segs.items())) + ". Given the source's heading the error "
            f"falls to {a['mpjpe_source_heading_mm']:.1f} mm (" + ", ".join(
                f"{k} {v['mpjpe_source_heading_mm']:.1f}" for k, v in acts[:2])
            + "): the rest is pose and timing. The worst tenth of the clips carries "
            f"{100 * b['worst_tenth_error_share']:.0f}% of the error on {100 * b['worst_tenth_frame_share']:.0f}% of "
            f"the frames. {stride_sentence(b)} (`results/lite/vae_study.json`).")


def stride_sentence(b: dict) -> str:
    """What the breakdown's stride_ratio says, in words."""
    r = b["stride_ratio"]
    verdict = ("the root travels but the feet hardly step (a glide)" if r < 0.2 else
               "the steps are there but short" if r < 0.8 else "the steps are kept")
    return (f"Over the {b['stride_clips']} single-action locomotion clips the reconstruction keeps {100 * r:.0f}% of "
            f"the stride (the spread of one ankle's lead over the other along the facing direction): {verdict}")


def restart_sentence(d: dict, control: str, other: str) -> str:
    """Two restarts of one length from the same VAE that differ in one setting: scores and stride ratios."""
    rows, bd = d["rows"], d["breakdown"]
    diff = [o for o in rows[other]["overrides"] if o not in rows[control]["overrides"]]

    def scores(n):
        r = rows[n]
        return (f"MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, side gain {r['side_gain']:.2f}, stride ratio "
                f"{bd[n]['stride_ratio']:.3f}")
    return (f"A {rows[control]['steps']:,}-step restart from `{rows[control]['init']}` (`{control}`): {scores(control)}; "
            f"the same restart with `{', '.join(diff)}` (`{other}`, its new map starting at zero, so at step 0 it is "
            f"the same VAE): {scores(other)} (`results/lite/vae_study.json`).")


def scratch_sentence(d: dict, other: str, control: str = "final_rescored", control_breakdown: str = "one_cycle",
                     reference: str = "weights/lite/vae/first_cycle_losses.csv") -> str:
    """A VAE trained from scratch on the shipped first cycle's schedule and batches with one setting changed,
    against the shipped first cycle (`control`, its test row; `control_breakdown`, its breakdown; `reference`, its
    committed losses.csv): test scores, stride ratios and the training reconstruction loss over the last 10% of
    steps."""
    rows, bd = d["rows"], d["breakdown"]
    r, c = rows[other], rows[control]
    steps = r["steps"]
    first, shipped = _last_tenth(steps, reference)
    return (f"The lite VAE trained from scratch with `{', '.join(r['overrides'])}` (`{other}`, {steps:,} steps, the "
            f"shipped first cycle's schedule and batches): MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, side "
            f"gain {r['side_gain']:.2f}, stride ratio {bd[other]['stride_ratio']:.3f}, training reconstruction loss "
            f"{r['train_rec_last10pct']:.3f} over steps {first:,}-{steps:,}; the shipped first cycle (`{reference}`): "
            f"MSE {c['rec_mse']:.3f}, MPJPE {c['mpjpe_mm']:.1f} mm, side gain {c['side_gain']:.2f}, stride ratio "
            f"{bd[control_breakdown]['stride_ratio']:.3f}, training reconstruction loss {shipped:.3f} "
            "(`results/lite/vae_study.json`).")


def _last_tenth(steps: int, reference: str) -> tuple[int, float]:
    """The first step of the last 10% of `steps`, and the committed losses file `reference`'s mean
    reconstruction loss over those steps."""
    first = steps - max(1, steps // 10)
    return first, _window_mean(REPO / reference, first, steps)


def _window_mean(losses_csv: Path, first: int, last: int, key: str = "rec") -> float:
    """Mean of a losses.csv column over the steps first..last-1 (train.train writes one row a step from 0)."""
    with open(losses_csv, newline="") as f:
        vals = [float(r[key]) for r in csv.DictReader(f) if first <= int(r["step"]) < last]
    if len(vals) != last - first:
        raise ValueError(f"{losses_csv}: steps {first}..{last - 1} not all there ({len(vals)} rows)")
    return float(np.mean(vals))


def network_sentence(d: dict, names: list[str], reference: str = "weights/lite/vae/first_cycle_losses.csv") -> str:
    """The README's account of larger networks trained from scratch on the first cycle of the shipped VAE (its
    schedule and batches), stopped early: each one's training reconstruction loss over its last 10% of steps
    against that cycle's (`reference`, its committed losses) over the same steps, and its time a step."""
    rows = d["rows"]
    ref = mio.load_json(REPO / "weights" / "lite" / "vae" / "ckpt" / "config.json")
    parts = []
    for n in names:
        r = rows[n]
        steps = r["steps"]
        first, shipped = _last_tenth(steps, reference)
        changed = ", ".join(f"{k} {r['vae_config'][k]}" for k in ("n_layers", "d_model", "ff_dim")
                            if r["vae_config"][k] != ref[k])
        parts.append(f"{changed} (`{n}`, stopped at step {steps:,}): training reconstruction loss "
                     f"{r['train_rec_last10pct']:.3f} over steps {first:,}-{steps:,} against that cycle's "
                     f"{shipped:.3f}, {r['seconds_per_step']:.2f} s a step")
    return ("Larger networks from scratch, on the schedule and batches of the shipped VAE's first cycle (its "
            f"{ref['n_layers']} layers, width {ref['d_model']}, feed-forward {ref['ff_dim']}): " + "; ".join(parts)
            + " (`results/lite/vae_study.json`, that cycle's `" + reference + "`; trained beside "
            "other jobs on two cores).")


def generated_strides_sentence(d: dict, names: list[str]) -> str:
    """The README's account of the "generated_strides" rows `names`."""
    rows = d["generated_strides"]
    r0 = rows[names[0]]
    parts = [f"`{r['folder']}` reconstructs them with a median stride of {r['reconstruction_median_m']:.3f} m and "
             f"generates {r['generated_median_m']:.3f} m from their captions" for r in (rows[n] for n in names)]
    return (f"On the {r0['clips']} single-action locomotion test clips ({', '.join(r0['actions'])}) the real "
            f"motions have a median stride of {r0['real_median_m']:.2f} m (the spread of one ankle's lead over the "
            "other along the facing, `repro.attributes.stride`); " + "; ".join(parts)
            + " (`results/lite/vae_study.json`, `generated-strides`, a step of the VAE study since removed: docs/studies.md).")


def _walk_scores(vae, clips, mean: np.ndarray, std: np.ndarray) -> dict:
    """On clips [(id, features (T, 263))]: the median ratio, reconstruction over source, of the spread of the left
    ankle's lead over the right along the facing (the root-relative forward positions ANKLE_Z: 1 keeps the steps,
    0 is a glide), and the root-aligned MPJPE in mm (quality.mpjpe_mm); posterior mean."""
    m_t, s_t = torch.from_numpy(mean).float(), torch.from_numpy(std).float()
    ratios, err, n = [], 0.0, 0
    with torch.no_grad():
        for _, m in clips:
            x = ((torch.from_numpy(m).float() - m_t) / s_t)[None]
            rec, src = _reconstruct(vae, x) * s_t + m_t, x * s_t + m_t
            swing = [float((f[0, :, ANKLE_Z[0]] - f[0, :, ANKLE_Z[1]]).std()) for f in (src, rec)]
            if swing[0] > 0:
                ratios.append(swing[1] / swing[0])
            j_rec, j_src = (features_to_joints(f, check=False)[0].numpy() for f in (rec, src))
            err += mpjpe_mm(j_rec, j_src) * len(m)
            n += len(m)
    return {"stride_ratio": float(np.median(ratios)) if ratios else None, "mpjpe_mm": err / n if n else None}


def _check_scores(vae, clips, mean: np.ndarray, std: np.ndarray, root: Path) -> list[int]:
    """[passed, checked]: the attribute checks (repro/attributes.py, all of them: each passes >= 95% of ground truth,
    results/lite/attribute_checks.json) that the first caption of each clip states, run on its posterior-mean
    reconstruction."""
    m_t, s_t = torch.from_numpy(mean).float(), torch.from_numpy(std).float()
    passed = checked = 0
    with torch.no_grad():
        for cid, m in clips:
            caption = (root / "texts" / f"{cid}.txt").read_text(encoding="utf-8").split("\n")[0].split("#")[0]
            stated = AT.parse_caption(caption)
            if not stated:
                continue
            x = ((torch.from_numpy(m).float() - m_t) / s_t)[None]
            joints = features_to_joints(_reconstruct(vae, x) * s_t + m_t, check=False)[0].numpy()
            got = AT.score(joints, stated)
            passed, checked = passed + sum(got.values()), checked + len(got)
    return [passed, checked]


def _training_clips(cfg: C.Config, what: str):
    """(dataset, {clip id: its generator actions}, [(id, features cut to the unit length)]) for the whole clips
    of the training split that the generator's metadata describes (the actions cover every clip it lists, so
    test clips too). `what` names the command in the error when there is no metadata."""
    root = X.data_root(cfg)
    meta_path = root / "metadata.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path}: {what} needs the generator's metadata (the embedded data)")
    meta = mio.load_json(meta_path)["clips"]
    acts = {c: [sg["action"] for sg in v["segments"]] for c, v in meta.items()}
    ds = HumanML3D(root, "train", cfg.data.min_frames, cfg.data.max_frames, cfg.data.unit_length, random_crop=False)
    u = cfg.data.unit_length
    return ds, acts, [(c, m[:len(m) // u * u]) for c, m, _ in ds.items if "#" not in c and c in acts]


def fit_walks(name: str, overrides: list[str], n_clips: int = 64, steps: int = 800, batch: int = 16,
              every: int = 200, profile: str = "lite", init: str | None = None, action: str = "walk") -> dict:
    """Can a VAE architecture fit walking steps at all, and how soon? A fresh VAE (the profile plus `overrides`)
    trained on the first `n_clips` single-action walk clips of the training split only (AdamW at vae.lr, batches
    of `batch` drawn without replacement by a generator seeded from data.seed), scored every `every` steps on
    those same clips (_walk_scores), and on the test split's lone walks, which it never saw (test_stride_ratio,
    test_mpjpe_mm: do the steps it learned carry to unseen walks?). A fit test, not a benchmark: the walks are
    few and seen many times. Written to the study JSON's "fit_walks"[name].

    init: a VAE checkpoint folder (or saved pipeline) to start from instead of a fresh VAE: does a VAE trained on
    everything learn the steps from the walks alone, and sooner? The fitted weights are kept as a checkpoint
    folder, study_dir(name)/fit (model.safetensors, config.json), which `train --init` can continue on the whole
    data (a curriculum: walks first). action: fit the lone clips of another generator action (run, jog, ...), or
    of several at once ("punch+stretch"). Each scoring also runs the attribute checks on the reconstructions of the
    fitted clips and of the test split's (_check_scores: "checks", "test_checks", [passed, checked]), from step 0
    (the starting VAE) when there is `init`."""
    cfg = C.load(profile, overrides)
    ds, acts, whole = _training_clips(cfg, "fit-walks")
    meta_path = X.data_root(cfg) / "metadata.json"
    lone = lambda c: training.is_lone(acts, c, action)
    clips = [(c, m) for c, m in whole if lone(c)][:n_clips]
    test_walks = [(c, m) for c, m in _test_clips(cfg)[0] if lone(c)]
    if len(clips) < n_clips:
        print(f"{name}: the training split holds {len(clips)} single-action {action} clips; fitting all of them "
              f"(--clips {n_clips})", flush=True)
    if len(clips) < batch:
        raise ValueError(f"{meta_path}: {len(clips)} single-action {action} clips in the training split; "
                         f"fit-walks needs at least --batch {batch}")
    torch.manual_seed(cfg.data.seed)
    vae = MotionVAE(cfg.vae)
    if init:
        src = REPO / init
        vae.load_state_dict(load_file(str(_vae_weights(src))))
    vae.set_feature_stats(ds.mean, ds.std)
    opt = torch.optim.AdamW(vae.parameters(), lr=cfg.vae.lr)
    rng = np.random.default_rng(cfg.data.seed)
    normed = [torch.from_numpy(((m - ds.mean) / ds.std).astype(np.float32)) for _, m in clips]
    curve, t0 = [], time.perf_counter()
    root = X.data_root(cfg)

    def scores(step, out=None):
        vae.eval()
        sc = _walk_scores(vae, clips, ds.mean, ds.std)
        held = _walk_scores(vae, test_walks, ds.mean, ds.std) if test_walks else {}
        sc.update({f"test_{k}": v for k, v in held.items()})
        sc["checks"] = _check_scores(vae, clips, ds.mean, ds.std, root)
        if test_walks:
            sc["test_checks"] = _check_scores(vae, test_walks, ds.mean, ds.std, root)
        vae.train()
        loss = {"rec": float(out["rec"]), "joint": float(out["joint"])} if out is not None else {}
        curve.append({"step": step, **loss, **sc})
        ratio = "-" if sc["stride_ratio"] is None else f"{sc['stride_ratio']:.3f}"
        print(f"{name}: step {step}, stride ratio {ratio}, MPJPE {sc['mpjpe_mm']:.1f} mm, checks passed "
              f"{sc['checks'][0]}/{sc['checks'][1]}"
              + (f" ({sc['test_checks'][0]}/{sc['test_checks'][1]} on the test clips)" if test_walks else ""),
              flush=True)

    if init:
        scores(0)
    for step in range(1, steps + 1):
        idx = rng.choice(len(clips), batch, replace=False)
        T = max(len(normed[i]) for i in idx)
        x = torch.zeros(batch, T, normed[0].shape[1])
        for k, i in enumerate(idx):
            x[k, :len(normed[i])] = normed[i]
        out = vae_training_step(vae, {"motion": x, "lengths": torch.tensor([len(normed[i]) for i in idx])})
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        if step % every == 0 or step == steps:
            scores(step, out)
    res = {"overrides": list(overrides), **({"action": action} if action != "walk" else {}), "clips": len(clips), "test_walks": len(test_walks), "steps": steps, "batch": batch,
           "seconds": round(time.perf_counter() - t0, 1), "curve": curve, **({"init": init} if init else {})}
    fit = study_dir(name, profile) / "fit"
    tmp = fit.with_name("fit.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    mio.atomic_write_bytes(tmp / "model.safetensors", save(dict(vae.state_dict())))
    mio.save_json(tmp / "config.json", cfg.vae)
    shutil.rmtree(fit, ignore_errors=True)
    tmp.rename(fit)
    if profile == "lite":
        data = mio.load_json(RESULTS)
        data.setdefault("fit_walks", {})[name] = res
        mio.save_json(RESULTS, data)
    return res


def train_walks(name: str, ckpt: str, n_clips: int = 40, profile: str = "lite") -> dict:
    """Does a VAE glide on the walks it was trained on too? The checkpoint folder `ckpt` (repository-relative or
    absolute) scored with _walk_scores on the training split's first `n_clips` single-action walk clips and on
    its first `n_clips` clips that start with a walk and go on to another action. A VAE that glides on its own
    training walks underfits them (and a longer or larger model is the remedy); one that steps there but not on
    the test split's walks fails to generalise. Written to the study JSON's "train_walks"[name]."""
    torch.set_num_threads(1)
    cfg = C.load(profile)
    ds, acts, whole = _training_clips(cfg, "train-walks")
    sets = {"lone_walks": [(c, m) for c, m in whole if acts[c] == ["walk"]][:n_clips],
            "walk_then_other": [(c, m) for c, m in whole if len(acts[c]) > 1 and acts[c][0] == "walk"][:n_clips]}
    vae = _load_vae(ckpt, profile=profile)
    res = {"ckpt": str(ckpt), "clips": {k: len(v) for k, v in sets.items()},
           **{k: _walk_scores(vae, v, ds.mean, ds.std) for k, v in sets.items() if v}}
    if profile == "lite":
        data = mio.load_json(RESULTS)
        data.setdefault("train_walks", {})[name] = res
        mio.save_json(RESULTS, data)
    print(name, json.dumps(res))
    return res


def fit_walks_sentence(d: dict, names: list[str]) -> str:
    """The README's account of the fit-walks runs `names` (the study JSON's "fit_walks"), the first the lite
    architecture: each one's stride ratio and MPJPE on its own training walks at its last step."""
    runs = d["fit_walks"]
    first = runs[names[0]]

    def part(n):
        r = runs[n]
        c = r["curve"]
        what = ", ".join(o.removeprefix("vae.") for o in r["overrides"]) or "the lite VAE"
        mid = next((p for p in c if p["step"] == 800), c[len(c) // 2])
        over = next((p["step"] for p in c if p["stride_ratio"] > 0.5), None)
        return (f"{what} (`{n}`): stride ratio {mid['stride_ratio']:.2f} at step {mid['step']:,}, "
                + (f"first above 0.5 at step {over:,}, " if over else "never above 0.5, ")
                + f"{c[-1]['stride_ratio']:.2f} at step {c[-1]['step']:,} (MPJPE {c[-1]['mpjpe_mm']:.1f} mm)")
    return (f"Trained only on {first['clips']} walk clips of the training split for {first['steps']:,} steps "
            f"(batches of {first['batch']}, each clip seen about {first['steps'] * first['batch'] // first['clips']} "
            "times; `motionduet-lite study vae fit-walks`) and scored on those same clips: "
            + "; ".join(part(n) for n in names) + " (`results/lite/vae_study.json`).")


def _load_vae(ckpt, vcfg=None, profile: str = "lite"):
    """A VAE from a checkpoint folder (model.safetensors; its VAE config `vcfg`, else the folder's config.json),
    relative to the repository or absolute, in eval mode."""
    folder = REPO / ckpt
    vae = MotionVAE(vcfg or C._build_section(C.VAEConfig, profile, mio.load_json(folder / "config.json")))
    if (folder / "state.json").is_file():
        load_checkpoint(folder, vae)
    else:                                  # weights without a training state (fit-walks' fit/)
        vae.load_state_dict(load_file(str(folder / "model.safetensors")))
    return vae.eval()


@torch.no_grad()
def stride_figure(ckpts: dict[str, str], path: Path, n_clips: int = 3, profile: str = "lite") -> Path:
    """figures/vae_stride.png: for the first `n_clips` single-action walk clips of the test split, the left
    ankle's lead over the right along the facing direction (metres; its spread is repro.attributes.stride) over
    time, in the source and in each VAE's reconstruction (ckpts: label -> checkpoint folder)."""
    torch.set_num_threads(1)
    cfg = C.load(profile)
    meta = mio.load_json(X.data_root(cfg) / "metadata.json")["clips"]
    clips, mean, std = _test_clips(cfg)
    walks = [(c, m) for c, m in clips if [sg["action"] for sg in meta[c]["segments"]] == ["walk"]][:n_clips]
    if not walks:
        raise ValueError(f"{X.data_root(cfg) / 'metadata.json'}: no single-action walk clip in the test split")
    vaes = {label: _load_vae(ck, profile=profile) for label, ck in ckpts.items()}
    z = ANKLE_Z
    fig = Figure(figsize=(7.5, 1.9 * len(walks)), dpi=100)
    axes = fig.subplots(len(walks), 1, sharex=True)
    for ax, (cid, m) in zip(np.atleast_1d(axes), walks):
        t = np.arange(len(m)) / 20.0
        ax.plot(t, m[:, z[0]] - m[:, z[1]], color="k", lw=1.6, label="source")
        x = torch.from_numpy(((m - mean) / std).astype(np.float32))[None]
        for label, vae in vaes.items():
            rec = _reconstruct(vae, x)[0].numpy() * std + mean
            ax.plot(t, rec[:, z[0]] - rec[:, z[1]], lw=1.2, label=label)
        ax.set_ylabel("left ankle ahead\nof right (m)", fontsize=7)
        ax.set_title(f"test clip {cid}: walk", fontsize=8)
        ax.tick_params(labelsize=7)
    np.atleast_1d(axes)[0].legend(fontsize=7, ncol=len(vaes) + 1, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time (s)", fontsize=8)
    fig.suptitle("Walking steps in the source and in the VAE's reconstruction", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def evaluate_weights(name: str, folder: str, profile: str = "lite") -> None:
    """Score the VAE of the saved pipeline in `folder` (its vae.safetensors), or of a VAE training checkpoint
    folder (model.safetensors, e.g. weights/lite/vae/ckpt), on the test split: row `name` of the study
    JSON."""
    torch.set_num_threads(1)
    cfg = C.load(profile)
    d = json.loads((Path(folder) / "config.json").read_text())
    if (Path(folder) / "model.safetensors").is_file() and not (Path(folder) / "vae.safetensors").is_file():
        vae = _load_vae(folder, profile=profile)
        vcfg = vae.cfg
    else:
        vcfg = C._build_section(C.VAEConfig, profile, d["vae"])
        vae = MotionVAE(vcfg)
        vae.load_state_dict(load_file(str(Path(folder) / "vae.safetensors")))
    clips, mean, std = _test_clips(cfg)
    row = score(vae, clips, mean, std)
    src = Path(folder).resolve()
    row.update(source=str(src.relative_to(REPO) if src.is_relative_to(REPO) else src), vae_config=vcfg)
    _update_results(name, row, profile)
    print(name, json.dumps({k: row[k] for k in ("rec_mse", "mpjpe_mm", "root_travel_ratio")}))


def export(name: str, overrides: list[str], first_cycle: list[str] | None, profile: str = "lite") -> Path:
    """The study run's VAE as weights/<profile>/vae/ (repro.training.ship_vae: the checkpoint, losses.csv
    and config.json with the hashes and this run's scores), which `reproduce --profile <profile>` then reuses
    when the profile is this run's config (move the profile to it first). The profile plus `overrides` must be this run's config
    (vae.steps, or vae.finetune_steps for a second cycle, = the steps it reached). A second cycle (a run started
    with --init) also needs `first_cycle`, the first cycle's checkpoint folder (its losses are shipped beside);
    a later restart (vae.finetune_cycles > 1, vae.restarts) every earlier cycle's, first cycle first, where a
    shipped VAE folder stands for all of its own cycles. A run started with --init from the cycle before is the
    reproduce stage's restart of the same length and gait weight, weight for weight (tests/test_experiments.py)."""
    cfg = C.load(profile, overrides)
    row = mio.load_json(results_file(profile))["rows"][name]
    scores = {k: row.get(k) for k in ("rec_mse", "mpjpe_mm", "global_mpjpe_mm", "root_travel_ratio", "side_gain")}
    dst = training.ship_vae(cfg, study_dir(name, profile) / "ckpt", {"study_run": name, "overrides": overrides,
                                                            "scores": scores},
                            first_cycle=[REPO / f for f in first_cycle] if first_cycle else None)
    print(f"exported {name} to {dst}")
    return dst


def readme_sentence(d: dict) -> str:
    """The README's account of the second VAE cycle, from results/lite/vae_study.json: the rows named in its
    "readme" entry (the shipped first cycle, rescored, the second cycles and any third, fourth or fifth cycle, each
    started from the last cycle before it)."""
    spec = d["readme"]
    first = d["rows"][spec["first_cycle"]]

    def part(r):
        return (f"MSE {r['rec_mse']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, global MPJPE {r['global_mpjpe_mm']:.0f} mm, "
                f"side gain {r['side_gain']:.2f}")
    out = [f"The first cycle of the shipped VAE (4,000 steps) keeps almost none of a motion's left/right difference: {part(first)}"]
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




def long_run_sentence(d: dict, name: str) -> str:
    """The docs' account of a long study run from its curve (the study JSON's "curves"[name]): the gait scores
    at each scoring, against the shipped VAE's row `shipped_gait` when there is one."""
    curve = d["curves"][name]
    last = curve[-1]
    steps = ", ".join(f"{c['steps']:,}" for c in curve)
    strides = ", ".join(f"{c['stride_ratio']:.3f}" for c in curve)
    out = (f"`{name}` (overrides {', '.join(d['rows'][name]['overrides'])}): at steps {steps} the stride ratio over "
           f"the {d['rows'][name]['n_stepping']} stepping test clips is {strides}; MPJPE {curve[0]['mpjpe_mm']:.1f} "
           f"-> {last['mpjpe_mm']:.1f} mm; foot skate {last['skate_rec']:.3f} against the sources' "
           f"{last['skate_src']:.3f}")
    ref = d["rows"].get("shipped_gait")
    if ref:
        out += (f". The shipped models' VAE (`{ref['source']}`): stride ratio {ref['stride_ratio']:.3f}, MPJPE "
                f"{ref['mpjpe_mm']:.1f} mm, skate {ref['skate_rec']:.3f}")
    return out + " (`results/lite/vae_study.json`)."


def fit_walks_more_sentence(d: dict, names: list[str]) -> str:
    """The docs' account of further fit-walks runs: stride ratio by step on the fitted walks (and on the test
    split's lone walks, which the fit never saw, where the run scored them)."""
    parts = []
    for n in names:
        r = d["fit_walks"][n]
        curve = ", ".join(f"{c['step']:,}: {c['stride_ratio']:.2f}"
                          + (f" ({c['test_stride_ratio']:.2f} unseen)" if c.get("test_stride_ratio") is not None
                             else "") for c in r["curve"])
        over = ", ".join(r["overrides"]) or ("the lite VAE" if not r.get("init") else "")
        over += f"{', ' if over else ''}from {r['init']}" if r.get("init") else ""
        unseen = f", {r['test_walks']} unseen test walks" if r.get("test_walks") else ""
        parts.append(f"`{n}` ({over}; {r['clips']} walks{unseen}) {curve}")
    return "; ".join(parts) + " (`results/lite/vae_study.json`)."


def fit_checks_sentence(d: dict, name: str) -> str:
    """The docs' account of a fit-walks run scored with the attribute checks (its curve's "checks" and
    "test_checks", [passed, checked] by step): what the reconstructions of the fitted clips, and of the test
    split's clips of the same actions, show of what their captions state."""
    r = d["fit_walks"][name]
    fmt = lambda key: ", ".join(f"{c['step']:,}: {c[key][0]}/{c[key][1]}" for c in r["curve"] if key in c)
    over = ", ".join(r["overrides"])
    start = f"from {r['init']}" if r.get("init") else "from scratch"
    acts = r.get("action", "walk").replace("+", ", ")
    return (f"`{name}` ({over + ', ' if over else ''}{start}; the training split's {r['clips']} lone clips of "
            f"{acts}, batch {r['batch']}): attribute checks passed on their reconstructions by step {fmt('checks')}; "
            f"on the test split's {r['test_walks']} lone clips of those actions {fmt('test_checks')}; the median "
            "stride ratio of the fitted clips by step "
            + ", ".join(f"{c['step']:,}: {c['stride_ratio']:.2f}" for c in r["curve"] if c.get("stride_ratio") is not None)
            + " (`results/lite/vae_study.json`).")


def gait_rows_sentence(d: dict, names: list[str]) -> str:
    """The docs' gait comparison of study rows `names` (each scored with stride_ratio): stride ratio, foot skate
    against the sources' and MPJPE on the test split."""
    parts = []
    for n in names:
        r = d["rows"][n]
        what = r.get("source") or ", ".join(o for o in r.get("overrides", [])
                                            if not o.startswith(("vae.steps=", "vae.decay_steps="))) or "the lite VAE"
        start = f", {r['steps']:,} steps from {r['init']}" if r.get("init") else ""
        parts.append(f"`{n}` ({what}{start}): stride ratio {r['stride_ratio']:.3f}, skate {r['skate_rec']:.3f} "
                     f"(sources {r['skate_src']:.3f}), MPJPE {r['mpjpe_mm']:.1f} mm")
    return "; ".join(parts) + " (`results/lite/vae_study.json`)."


def contact_sentence(d: dict, pairs: list[tuple[str, str]], tail: str = " without") -> str:
    """The docs' comparison of study rows trained with the foot-contact term against the same round without it
    (`pairs`: (with, without); `tail` says what the second is): skate against the sources', stride ratio, MPJPE and
    root travel ratio."""
    def part(n):
        r = d["rows"][n]
        return (f"`{n}`: skate {r['skate_rec']:.3f} ({r['skate_rec'] / r['skate_src']:.1f}x the sources' "
                f"{r['skate_src']:.3f}), stride ratio {r['stride_ratio']:.3f}, MPJPE {r['mpjpe_mm']:.1f} mm, root travel "
                f"ratio {r['root_travel_ratio']:.2f}")
    return "; ".join(f"{part(a)}, against {part(b)}{tail}" for a, b in pairs) + " (`results/lite/vae_study.json`)."


def _attrs(row: dict) -> str:
    """", attribute accuracy 0.904 (jump count 0.67, kick count 1.00, kicking foot 1.00)" of a chain cycle scored
    with the ladder's checks, else ""."""
    a = row.get("attributes")
    return (f", attribute accuracy {a['accuracy']:.3f} (jump count {a['jump_count']:.2f}, kick count "
            f"{a['kick_count']:.2f}, kicking foot {a['kick_foot']:.2f})" if a else "")


def chain_sentence(d: dict, rounds: dict[str, str] | None = None) -> str:
    """The docs' account of the walks-first chain trained by the reproduce stage (the study JSON's "chain": the
    base VAE and, per cycle, its vae.restarts entries and test-split scores): stride ratio, skate and MPJPE
    after each cycle on the whole data, beside the study round of the same recipe (`rounds`: {entries: study
    row name})."""
    c = d["chain"]
    parts = []
    for row in c["cycles"]:
        last = row["restarts"].split(",")[-1]
        if ":" in last:
            continue
        n = row["restarts"].count(":")
        twin = (rounds or {}).get(row["restarts"])
        other = (f" (the study's `{twin}`: {d['rows'][twin]['stride_ratio']:.3f}, {d['rows'][twin]['mpjpe_mm']:.1f} mm)"
                 if twin else "")
        parts.append(f"after round {n} (`{last}`): stride ratio {row['stride_ratio']:.3f}, skate "
                     f"{row['skate_rec']:.3f}, MPJPE {row['mpjpe_mm']:.1f} mm{_attrs(row)}{other}")
    tried = [r for r in c.get("tried", []) if ":" not in r["restarts"].split(",")[-1]]
    for k, row in enumerate(tried):                       # cycles measured after the shipped one, not shipped
        parts.append(f"{'tried after it, not shipped' if k == 0 else 'then'}: `{row['restarts'].split(',')[-1]}`"
                     f"{' (after one more walk fit)' if ':' in row['restarts'].split(',')[-2] else ''}: stride ratio "
                     f"{row['stride_ratio']:.3f}, skate {row['skate_rec']:.3f}, MPJPE {row['mpjpe_mm']:.1f} mm, root "
                     f"travel ratio {row['root_travel_ratio']:.2f}{_attrs(row)}")
    hours = sum(r["train_seconds"] for r in c["cycles"]) / 3600
    base_h = c["base_train_seconds"] / 3600
    return (f"From {c['base']} (itself {base_h:.1f} h of training{_attrs({'attributes': c.get('base_attributes')})}), {len(c['cycles'])} cycles ({hours:.1f} h on one "
            "thread): " + "; ".join(parts)
            + f"; the sources' skate {c['cycles'][-1]['skate_src']:.3f} (`results/lite/vae_study.json`, \"chain\").")


def shipped_sentence(d: dict, row: str = "lite_vae") -> str:
    """The docs' account of the shipped lite VAE (weights/lite/vae/, the chain's last cycle): its test-split row of
    the study JSON against the goals, and what `--retrain vae` costs (its config.json's training seconds)."""
    r = d["rows"][row]
    meta = mio.load_json(REPO / "weights" / "lite" / "vae" / "config.json")
    skate = r["skate_rec"] / r["skate_src"]
    return (f"The shipped VAE (`weights/lite/vae/`, `{row}`): stride ratio {r['stride_ratio']:.3f} over the "
            f"{r['n_stepping']} stepping test clips (goal 0.8), skate {r['skate_rec']:.3f}, {skate:.1f}x the sources' "
            f"{r['skate_src']:.3f} (goal 1.5x), MPJPE {r['mpjpe_mm']:.1f} mm (goal 30), root travel ratio "
            f"{r['root_travel_ratio']:.2f}, side gain {r['side_gain']:.2f}; {meta['steps']:,} steps in "
            f"{len(meta['vae']['restarts']) + meta['vae']['finetune_cycles'] + 1} cycles, "
            f"{meta['train_seconds'] / 3600:.1f} h of training on one thread, which is what `reproduce --retrain vae` "
            f"costs (`results/lite/vae_study.json`, `weights/lite/vae/config.json`).")


def train_walks_sentence(d: dict, names: list[str]) -> str:
    """The docs' account of `train-walks` (the study JSON's "train_walks"): each checkpoint's stride ratio and MPJPE
    on the training split's own lone walks and walk-then-other clips."""
    parts = []
    for n in names:
        r = d["train_walks"][n]
        got = [f"{k.replace('_', ' ')} ({r['clips'][k]} clips): stride ratio {r[k]['stride_ratio']:.2f}, "
               f"MPJPE {r[k]['mpjpe_mm']:.0f} mm" for k in ("lone_walks", "walk_then_other") if k in r]
        parts.append(f"`{r['ckpt']}` on its training walks, {'; '.join(got)}")
    return "; ".join(parts) + " (`results/lite/vae_study.json`, \"train_walks\")."


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train (or resume) the study run NAME")
    t.add_argument("name")
    t.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. vae.kl_reduction=sum")
    t.add_argument("--until", default=None, help="UTC HH:MM after which no new chunk starts")
    t.add_argument("--max-steps", type=int, default=20000)
    t.add_argument("--chunk", type=int, default=100)
    t.add_argument("--init", default=None, help="a saved pipeline folder (its vae.safetensors) or a VAE checkpoint "
                                                "folder (its model.safetensors) that starts the run")
    t.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    e = sub.add_parser("eval", help="score study runs on the test split, one row each in the study JSON")
    e.add_argument("names", nargs="+")
    e.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    sf = sub.add_parser("stride-figure", help="the walk-stride figure: source against each VAE")
    sf.add_argument("--ckpt", nargs="+", default=["the lite VAE=weights/lite/vae/ckpt"],
                    help="LABEL=FOLDER of each VAE checkpoint to draw")
    sf.add_argument("--out", default=str(REPO / "figures" / "vae_stride.png"))
    sf.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    w = sub.add_parser("eval-weights", help="score a saved pipeline's VAE, or a VAE checkpoint folder's")
    w.add_argument("name")
    w.add_argument("folder")
    w.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    f = sub.add_parser("fit-walks", help="train a fresh VAE on 64 training walks only: how soon do its steps appear?")
    f.add_argument("name")
    f.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. vae.decoder_arch=all_encoder")
    f.add_argument("--steps", type=int, default=800)
    f.add_argument("--batch", type=int, default=16)
    f.add_argument("--clips", type=int, default=64)
    f.add_argument("--every", type=int, default=200)
    f.add_argument("--action", default="walk", help="fit the lone clips of this generator action, or of several "
                   "joined by + (punch+stretch)")
    f.add_argument("--init", default=None, help="start from this VAE checkpoint folder or saved pipeline "
                                                "(e.g. weights/lite/vae/ckpt) instead of a fresh VAE")
    f.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    tw = sub.add_parser("train-walks", help="score a VAE checkpoint on the training split's own walks: "
                                            "does it glide there too (underfitting) or only on unseen walks?")
    tw.add_argument("name")
    tw.add_argument("ckpt", help="a VAE checkpoint folder, e.g. weights/lite/vae/ckpt")
    tw.add_argument("--clips", type=int, default=40)
    tw.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    k = sub.add_parser("park", help="copy a run's checkpoint to weights/<profile>/vae_training/NAME to commit it")
    k.add_argument("name")
    k.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    pc = sub.add_parser("park-cycles", help="commit the reproduce stage's VAE chain of these settings between "
                                            "sittings: weights/<profile>/vae_cycles/ (train_vae goes on from it)")
    pc.add_argument("--set", nargs="*", default=[], help="the settings of the chain's last cycle, e.g. "
                                                         "vae.restarts=walk:400/16,2000/1000/4")
    pc.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    x = sub.add_parser("export", help="ship a study run's VAE as weights/<profile>/vae")
    x.add_argument("name")
    x.add_argument("--set", nargs="*", default=[], help="the lite overrides that give this run's config")
    x.add_argument("--first-cycle", nargs="+", default=None,
                   help="a second cycle's first-cycle checkpoint folder (a later restart: every earlier cycle's)")
    x.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)


def run(a) -> int:
    torch.set_num_threads(1)
    if a.cmd == "train":
        train(a.name, a.set, a.until, a.max_steps, a.chunk, a.init, a.profile)
    elif a.cmd == "eval":
        evaluate(a.names, a.profile)
    elif a.cmd == "stride-figure":
        print(stride_figure(dict(c.split("=", 1) for c in a.ckpt), Path(a.out), profile=a.profile))
    elif a.cmd == "fit-walks":
        C.check_option("--steps", a.steps, 1)
        C.check_option("--every", a.every, 1)
        fit_walks(a.name, a.set, a.clips, a.steps, a.batch, a.every, a.profile, a.init, a.action)
    elif a.cmd == "train-walks":
        C.check_option("--clips", a.clips, 1)
        train_walks(a.name, a.ckpt, a.clips, a.profile)
    elif a.cmd == "park":
        print(f"parked {a.name} in {park(a.name, a.profile)}")
    elif a.cmd == "park-cycles":
        for f in training.park_vae_cycles(C.load(a.profile, a.set)):
            print(f"parked {f}")
    elif a.cmd == "eval-weights":
        evaluate_weights(a.name, a.folder, a.profile)
    else:
        export(a.name, a.set, a.first_cycle, a.profile)
    return 0
