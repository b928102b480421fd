"""How long a lite denoiser must train: one run of the grid trained in stages of growing length, each stage
evaluated with the T2M protocol, the loss slope of its last 20% of steps recorded.

    motionduet-lite study convergence baseline --steps 2000 4000 8000 16000
    motionduet-lite study convergence baseline --steps 2000 4000 8000 16000 --set diffusion.prediction=epsilon
    motionduet-lite study convergence --report     # rewrite the JSON's summary from the rows it holds
    motionduet-lite study convergence baseline --steps 2000 4000 --out results/lite/time_to_quality.json

Each stage is the grid's own run (repro.run_task, the lite profile with denoiser.steps = the stage's
length) in its own cache folder. A stage starts from the previous stage's checkpoint when the learning rate is
constant (no warm-up): every batch, noise draw and timestep is a function of (seed, step), so a run grown
in stages takes the same batches as one run of the final length. Under a cosine schedule or a warm-up (both
depend on the length) each stage trains from scratch (grows). Stop the study any time and rerun it: a
finished stage is read back, a started one resumes.

Writes results/lite/convergence.json: {"rows": {"<run key>": {run, overrides, steps, folder, training (loss
slope, seconds), trained_s, metrics of each evaluated row (mean, interval)}}}, each row named by its
repro.keys.RunKey, <run>[<section.field=value>]...@<steps>, and holding the key of the VAE it decodes with ("vae",
the VAE's cache folder). A key's overrides are relative to the profile of the day the row was written: the
rows of results/lite/convergence.json were trained before the lite profile's VAE became the walks-first one, so
there `baseline@2000` decodes with the one-cycle VAE; results/lite/time_to_quality.json (`--out`) holds the
rows on the profile's present VAE. The lite rule for "converged": the loss falls by
under 2% per 1,000 steps over the last 20% of its steps (train.loss_slope).
"""
from __future__ import annotations

from pathlib import Path

import torch

from .. import config as C
from .. import io as mio
from .. import paths
from .. import repro as X
from ..repro.evaluation import training_summary
from ..repro.keys import ResultKey, RunKey, main_row, row_key, seed_rows
from ..repro.runs import find_run
from ..repro.training import copy_checkpoint, plan_run

RESULTS = paths.REPO_ROOT / "results" / "lite" / "convergence.json"
TIME_TO_QUALITY = paths.REPO_ROOT / "results" / "lite" / "time_to_quality.json"   # the rows on the present lite VAE
METRICS = ("R_precision_top3", "FID", "MM_Dist", "Diversity", "MultiModality")


def _folder(cfg: C.Config, name: str):
    vae, vae_folder, _ = X.train_vae(cfg, progress=False)
    bank = X.build_bank(cfg, vae, vae_folder, progress=False)
    run, weights = find_run(cfg, name)
    den_cfg, folder, _video, _stats = plan_run(cfg, weights, bank)      # the grid's own folder and config
    return folder, den_cfg, Path(vae_folder).name


def _seed_from(prev: Path, folder: Path, den_cfg) -> None:
    """Start `folder` from the checkpoint of the previous (shorter) stage, with this stage's config."""
    if not (folder / "ckpt" / "state.json").is_file() and not (folder / "pipeline" / "config.json").is_file():
        copy_checkpoint(prev / "ckpt", folder / "ckpt", den_cfg)     # the same run, a longer length


def results_file(profile: str) -> Path:
    return RESULTS if profile == "lite" else paths.cache_root() / profile / "convergence.json"


def grows(den_cfg) -> bool:
    """Whether a longer stage may start from the shorter one's checkpoint: only under a constant rate with no
    warm-up, where the first n steps of any length are the same steps. A cosine schedule or a warm-up depends on
    the run's length, so each stage of one trains from scratch (the moving average, kept in the checkpoint,
    grows with the run either way)."""
    return den_cfg.schedule == "constant" and not den_cfg.warmup


def study(name: str, steps: list[int], overrides: list[str], profile: str = "lite", out: Path | None = None) -> dict:
    torch.set_num_threads(1)
    out_file = Path(out) if out is not None else results_file(profile)
    data, prev = {"rows": {}}, None
    for n in sorted(steps):
        cfg = C.load(profile, [*overrides, f"denoiser.steps={n}", f"exp.runs={name}"])
        folder, den_cfg, vae_key = _folder(cfg, name)
        if prev is not None and grows(den_cfg):
            _seed_from(prev, folder, den_cfg)
        stage = RunKey.of(name, overrides, n)
        print(f"[convergence] {stage.label} in {folder.name}", flush=True)
        out = X.run_task(cfg, name)
        run, _ = find_run(cfg, name)
        rows = {}
        for key, _setting in run.rows:
            res = mio.load_json(X.result_path(cfg, key))
            rows[key.key] = {m: {"mean": res["metrics"][m]["mean"], "interval": res["metrics"][m]["interval"]}
                             for m in METRICS if m in res["metrics"]}
        data = mio.load_json(out_file) if out_file.is_file() else {"rows": {}}   # another study may have written
        data["rows"][stage.key] = {
            "run": name, "overrides": overrides, "steps": n, "folder": folder.name, "vae": vae_key,
            "training": training_summary(folder), "trained_s": out.get("trained_s"), "rows": rows}
        mio.save_json(out_file, _summarise(data))
        prev = folder
    return data


def _summarise(data: dict) -> dict:
    data["about"] = ("Lite denoisers trained in stages of growing length (motionduet-lite study convergence); "
                     "training.slope_pct_per_1000: the loss's least-squares slope over the last 20% of steps, "
                     "% of its mean per 1,000 steps; converged: above -2 (falls by under 2% per 1,000 steps)")
    return data


def readme_sentence(data: dict, run: str = "baseline", row: str = "baseline_auto") -> str:
    """The README's sentence on convergence, generated from the JSON (tests/test_readme_numbers.py checks it)."""
    def series(tag: str):
        rows = sorted((v for v in data["rows"].values() if v["run"] == run and row_key(v).tag == tag),
                      key=lambda v: v["steps"])
        return rows, [v["rows"][row] for v in rows]

    out = []
    for tag, label in (("", "x0-prediction"), ("[diffusion.prediction=epsilon]", "ε-prediction")):
        rows, res = series(tag)
        if not rows:
            continue
        steps = "/".join(f"{v['steps']:,}" for v in rows)
        r3 = " → ".join(f"{m['R_precision_top3']['mean']:.3f}" for m in res)
        fid = " → ".join(f"{m['FID']['mean']:.2f}" for m in res)
        last = rows[-1]["training"]
        out.append(f"{label}, {steps} steps: R@3 {r3}, FID {fid}; over the last 20% of {rows[-1]['steps']:,} steps "
                   f"the loss changes by {last['slope_pct_per_1000']:+.1f}% per 1,000 steps")
    return "; ".join(out)


def recipe_keys(data: dict, run: str = "baseline") -> list[str]:
    """The rows of `run` (any training seed) in a time-to-quality JSON, in the docs' order: the grid's own recipe
    first, then each other recipe, shorter runs first, the training seeds of one recipe and length together."""
    def order(k):
        key = RunKey.from_key(k)
        return (key.tag != "", key.tag, key.steps, key.seed)
    return sorted((k for k, v in data["rows"].items() if RunKey.from_key(k).base_run == run), key=order)


def time_to_quality_table(data: dict, keys: list[str], row: str = "baseline") -> str:
    """The docs' time-to-quality table: for each convergence row of `keys` (RunKey strings, one training recipe
    and length each), its training seconds on this machine and the result row `row`'s R@3 and FID (mean and
    Student-t interval over the protocol's replications), from the convergence JSON."""
    lines = ["| run (recipe, length) | training s | R@3 | FID |", "|---|---|---|---|"]
    for k in keys:
        r, seed = data["rows"][k], RunKey.from_key(k).seed
        m = r["rows"][f"{row}@seed{seed}" if seed else row]              # a training-seed replica's own row
        lines.append(f"| {RunKey.from_key(k).label} | {r['training']['seconds']:,.0f} | "
                     f"{m['R_precision_top3']['mean']:.3f} ± {m['R_precision_top3']['interval']:.3f} | "
                     f"{m['FID']['mean']:.3f} ± {m['FID']['interval']:.3f} |")
    return "\n".join(lines) + "\n"


def full_model_sentence(data: dict, run: str = "ours_filtered") -> str:
    """The docs' account of the full model in a time-to-quality JSON: each recipe's FID and R@3 with video and
    from text alone (the protocol's mean and interval), from the JSON."""
    def fmt(m):
        return (f"FID {m['FID']['mean']:.3f} ± {m['FID']['interval']:.3f}, "
                f"R@3 {m['R_precision_top3']['mean']:.3f}")
    parts = []
    for k in recipe_keys(data, run):
        r = data["rows"][k]["rows"]
        parts.append(f"{RunKey.from_key(k).label}: {fmt(r[run])} with video, {fmt(r[run + '_text_only'])} "
                     f"from text alone")
    return "; ".join(parts)


def recipe_attributes_sentence(data: dict, quality: dict, keys: list[str]) -> str:
    """The attribute accuracy (per test item, text only; `study quality --no-protocol`) of each convergence row of
    `keys`, found in the quality JSON by its run folder, and the VAE reconstruction's, the ceiling of every model
    that VAE decodes."""
    rows = quality["rows"]
    parts = []
    for k in keys:
        folder = data["rows"][k]["folder"]
        got = [r for r in rows.values() if str(r.get("weights", "")).endswith(f"/{folder}/pipeline")
               and r is not rows.get("vae_reconstruction")]
        if got:
            parts.append(f"{RunKey.from_key(k).label}: {got[0]['attribute_accuracy']:.3f}")
    vae = rows["vae_reconstruction"]["attribute_accuracy"]
    return "; ".join(parts) + f"; the VAE's own reconstruction of the test motions: {vae:.3f}"


def _by_seed(res: dict, seeds, metric: str = "FID", fmt: str = ".2f") -> str:
    """One metric of seed_rows' result for each of `seeds`, comma-separated."""
    return ", ".join(format(res[k][metric]["mean"], fmt) for k in seeds)


def _paired(after: dict, before: dict, seeds, metric: str = "FID", fmt: str = "+.2f") -> str:
    """after minus before for each of `seeds` (the same training seed on both sides), comma-separated."""
    return ", ".join(format(after[k][metric]["mean"] - before[k][metric]["mean"], fmt) for k in seeds)


def seed_sentence(data: dict, tag: str, steps: int,
                  items=(("baseline", None, "baseline (text)"), ("ours", None, "ours (text + video)"),
                         ("ours", "ours_text_only", "ours (text)"))) -> str:
    """The README's comparison of runs trained on the same data over their training seeds, generated from the JSON:
    FID and R@3 per seed, and each model's FID minus the first's, paired by seed."""
    first = seed_rows(data, items[0][0], tag, steps, items[0][1])
    parts = []
    for i, (run, row, label) in enumerate(items):
        res = seed_rows(data, run, tag, steps, row)
        if not res:
            continue
        text = (f"{label}, seeds {', '.join(map(str, res))}: FID {_by_seed(res, res)}, "
                f"R@3 {_by_seed(res, res, 'R_precision_top3', '.3f')}")
        if i and (common := [k for k in res if k in first]):
            text += f" (FID minus {items[0][2]}'s, same seed: {_paired(res, first, common)})"
        parts.append(text)
    return "; ".join(parts)


DASH_ITEMS = (("fusion:duet", None, "DUET without DASH (text + video)"),
              ("ours_filtered", None, "DUET + DASH (text + video)"))        # both on the filtered split, with video


def dash_sentence(data: dict, tag: str, steps: int) -> str:
    """DASH's effect at the full length, paired by training seed: the full model against the same model trained
    without the DASH loss (the grid's `fusion:duet`, λ = 0), both on the cleaning-filtered split."""
    return seed_sentence(data, tag, steps, DASH_ITEMS)


def dash_detail_sentence(data: dict, tag: str, steps: int) -> str:
    """The DASH comparison's R@3 differences (with DASH minus without, same seed) and the full model's FID from its
    text alone against with its video, by seed."""
    off, on = seed_rows(data, "fusion:duet", tag, steps), seed_rows(data, "ours_filtered", tag, steps)
    text = seed_rows(data, "ours_filtered", tag, steps, "ours_filtered_text_only")
    common = [k for k in on if k in off]
    return (f"R@3 with DASH minus without, same seed: {_paired(on, off, common, 'R_precision_top3', '+.3f')}; "
            f"`ours_filtered` from its text alone, seeds {', '.join(map(str, text))}: FID {_by_seed(text, text)}, "
            f"against {_by_seed(on, text)} with its video")


def vae_sentence(data: dict, before: str, after: str, steps: int,
                 items=(("baseline", None, "baseline (text)"), ("ours_filtered", None, "ours_filtered (text + video)"),
                        ("ours_filtered", "ours_filtered_text_only", "ours_filtered (text)"))) -> str:
    """The same runs on two VAEs (tags `before`, `after`), paired by training seed: FID and R@3 on each, and the
    FID difference after minus before."""
    parts = []
    for run, row, label in items:
        a, b = seed_rows(data, run, before, steps, row), seed_rows(data, run, after, steps, row)
        common = [k for k in b if k in a]
        if not common:
            continue
        r3 = lambda res: _by_seed(res, common, "R_precision_top3", ".3f")
        parts.append(f"{label}, seeds {', '.join(map(str, common))}: FID {_by_seed(a, common)} → "
                     f"{_by_seed(b, common)}, R@3 {r3(a)} → {r3(b)} "
                     f"(FID difference, same seed: {_paired(b, a, common)})")
    return "; ".join(parts)


def sweep_sentence(data: dict, key: str) -> str:
    """A guidance sweep's stage (run sweep:<kind>:<p>, the weights of the run it reads) in a sentence: FID and R@3
    with their intervals at each ω, and whether the extremes' intervals are apart."""
    v = data["rows"][key]
    rows = sorted(v["rows"].items(), key=lambda kv: ResultKey.from_key(kv[0]).omega)
    parts = [f"ω {ResultKey.from_key(k).omega:g}: FID {m['FID']['mean']:.2f} ± {m['FID']['interval']:.2f}, "
             f"R@3 {m['R_precision_top3']['mean']:.3f} ± {m['R_precision_top3']['interval']:.3f}" for k, m in rows]

    def apart(metric):
        vals = [m[metric] for _, m in rows]
        lo, hi = min(vals, key=lambda x: x["mean"]), max(vals, key=lambda x: x["mean"])
        return "apart" if hi["mean"] - hi["interval"] > lo["mean"] + lo["interval"] else "overlapping"
    return (f"`{key}`: " + "; ".join(parts) + f" (lowest and highest: FID {apart('FID')}, "
            f"R@3 {apart('R_precision_top3')})")


def row_sentence(data: dict, key: str, row: str | None = None) -> str:
    """One stage of the study in a sentence for the README (tests/test_readme_numbers.py checks it)."""
    v = data["rows"][key]
    row = row or main_row(v)
    m, t = v["rows"][row], v["training"]
    return (f"`{key}`: R@3 {m['R_precision_top3']['mean']:.3f}, FID {m['FID']['mean']:.2f} "
            f"± {m['FID']['interval']:.2f} ({row}); over the last 20% of its {v['steps']:,} steps the loss changes by "
            f"{t['slope_pct_per_1000']:+.1f}% per 1,000 steps")


def add_arguments(p) -> None:
    p.add_argument("run", nargs="?", default="baseline", help="a run of the grid (e.g. baseline, ours_filtered, "
                                                             "sweep:dropout:0.4)")
    p.add_argument("--steps", nargs="+", type=int, default=[2000, 4000, 8000, 16000])
    p.add_argument("--set", nargs="*", default=[], help="config overrides, e.g. diffusion.prediction=epsilon")
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("--report", action="store_true", help="only rewrite the summary of the committed JSON")
    p.add_argument("--out", type=Path, default=None, help="the JSON to add the rows to (default: "
                                                          "results/lite/convergence.json for the lite profile)")


def run(args) -> int:
    if args.report:
        out = args.out or RESULTS
        mio.save_json(out, _summarise(mio.load_json(out)))
        return 0
    study(args.run, args.steps, args.set, args.profile, args.out)
    return 0
