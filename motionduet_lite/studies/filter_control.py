"""The control for "filtering helps": the baseline trained on the filtered split against the same baseline trained
on a seeded random drop of as many training clips, both evaluated on the filtered test set, paired by training
seed (seed k of the random-drop arm also draws its own drop). If filtering helps only because the model sees
fewer clips, or by chance, the random drop does as well.

    motionduet-lite study filter_control                    # lite, seeds 0, 1, 2: train the arms (resumes), report
    motionduet-lite study filter_control --seeds 1,2,3,4    # five seeds per arm (the committed run: 15 denoisers
                                                            # in 2,061 s on 2 cores, the shipped VAE reused)
    motionduet-lite study filter_control --report-only      # the report from results/lite/filter_control/results

The arms are ordinary runs of the grid (`baseline`, `baseline_filtered`, `baseline_random_drop` and their
`@seed<k>` replicas), trained by `reproduce --only data vae evaluator denoisers` with `exp.runs` limited to them.
Their result files are copied beside the report, so the report is rebuilt from committed files.
Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import shutil
from pathlib import Path

from .. import config as config_mod
from .. import io as mio
from .. import paths
from ..repro import claims
from ..repro.reproduce import run_stages
from ..repro.results import load_results
from .clean_rules import filter_composition

ARMS = ("baseline", "baseline_filtered", "baseline_random_drop")
METRICS = ("FID", "MM_Dist", "R_precision_top3")
TRAINED_BY = ("data", "text", "vae", "denoiser", "diffusion", "guidance", "eval")   # the sections the arms depend on
# the committed arms were trained on the lite profile of their time: its VAE's first cycle alone, the denoiser reading
# the video tokens raw (the arms read no video, but the setting is part of the config they are keyed by); the report
# keys them by that config until they are retrained (pass () to key a run on the profile as it is)
TRAINED_ON = ("vae.finetune_steps=0", "vae.finetune_decay=0", "vae.finetune_cycles=1", "vae.restarts=",
              "denoiser.video_input=tokens")
FOLDER = paths.REPO_ROOT / "results" / "lite" / "filter_control"


def run_names(seeds: tuple[int, ...]) -> list[str]:
    """The grid's run names of the three arms for training seeds 0 and `seeds`."""
    names = list(ARMS)
    for s in seeds:
        names += [f"{a}@seed{s}" for a in ARMS]
    return names


def overrides(seeds: tuple[int, ...]) -> list[str]:
    """The `--set` overrides that train exactly the arms (seed replicas of the baselines, one drop per seed)."""
    s = ",".join(str(k) for k in seeds)
    return [f"exp.runs={','.join(run_names(seeds))}", f"exp.seeds={s}", "exp.seed_runs=baseline,baseline_filtered"]


def train(profile: str = "lite", seeds: tuple[int, ...] = (1, 2), extra: list[str] | None = None) -> dict:
    """Train and evaluate the arms in the profile's cache (resumes; cached runs are skipped). The filtered split is
    the cleaning stage's; for lite, when the cache has none, the committed one (results/lite/clean) is used."""
    clean = paths.stage_dir(profile, "clean")
    committed = paths.REPO_ROOT / "results" / "lite" / "clean"
    if profile == "lite" and not (clean / "train_filtered.txt").is_file():
        for name in ("train_filtered.txt", "kept.txt", "clean_config.json", "metrics.json"):
            shutil.copy2(committed / name, clean / name)
    return run_stages(profile, overrides(seeds) + list(extra or []),
                      only=["data", "vae", "evaluator", "denoisers"])


def collect(profile: str = "lite", out: Path = FOLDER) -> list[str]:
    """Copy the arms' result files from the profile's cache to `out`/results. Returns the keys copied."""
    src = paths.cache_root() / profile / "runs" / "results"
    dst = Path(out) / "results"
    dst.mkdir(parents=True, exist_ok=True)
    got = []
    for p in sorted(src.glob("*.json")):
        key = p.stem
        if key.split("@")[0] in ARMS:
            mio.atomic_write_bytes(dst / p.name, p.read_bytes())
            got.append(key)
    if not got:
        raise FileNotFoundError(f"{src}: no result files of {', '.join(ARMS)} (train them first: "
                                f"motionduet-lite study filter_control)")
    return got


def report(results_dir: Path = FOLDER / "results", profile: str = "lite", trained_on=TRAINED_ON) -> dict:
    """The verdict of "filtering helps" against the random drop (and, beside it, against the unfiltered baseline,
    the paper's reading), with every seed's numbers and what each split removes."""
    res = load_results(results_dir)
    rows = {}
    for key in ARMS:
        try:
            by_seed = claims.seeds_of(res, key)
        except claims.Missing:
            continue
        rows[key] = {str(s): {m: r.metrics[m][0] for m in METRICS if m in r.metrics} for s, r in sorted(by_seed.items())}

    def outcome(a, b):
        try:
            o = claims.beats(res, a, b, ["FID", "MM_Dist"], context=["R_precision_top3"])
        except claims.Missing as e:
            return {"verdict": "not run", "why": f"missing {e}"}
        return {"verdict": o.verdict, "numbers": o.ours, "why": o.why,
                "comparisons": [c.to_dict() for c in o.comparisons]}

    cfg = config_mod.load(profile, list(trained_on))
    return {"claim": "filtering helps the baseline (lower FID and MM Dist)",
            "against_random_drop": outcome("baseline_filtered", "baseline_random_drop"),
            "against_unfiltered": outcome("baseline_filtered", "baseline"),
            "rows": rows, "composition": filter_composition(profile),
            "config": {"profile": profile, "hash": config_mod.section_hash(cfg, *TRAINED_BY),
                       "sections": list(TRAINED_BY)},
            "note": "baseline_filtered and baseline_random_drop are evaluated on the filtered test set, baseline on "
                    "the full one; the paired difference is over the training seeds both arms have"}


def write_report(results_dir: Path = FOLDER / "results", profile: str = "lite", out: Path = FOLDER) -> Path:
    path = Path(out) / "control.json"
    mio.save_json(path, report(results_dir, profile))
    return path


def readme_sentence(r: dict) -> str:
    """The README's sentence on the control, from its report (tests/test_clean_control.py checks it)."""
    def diffs(name):
        out = []
        for c in r[name]["comparisons"]:
            d = c["diff"]
            out.append(f"{c['metric'].replace('_', ' ')} {d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]")
        return " and ".join(out)

    n = min(len(v) for v in r["rows"].values())
    return (f"over {n} training seeds per arm the filtered baseline against the random drop is "
            f"*{r['against_random_drop']['verdict']}*: {diffs('against_random_drop')} (paired differences, "
            f"filtered minus random drop, lower is better); against the unfiltered baseline (the paper's "
            f"comparison) it is *{r['against_unfiltered']['verdict']}*: {diffs('against_unfiltered')}")


def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite", choices=config_mod.PROFILE_NAMES)
    p.add_argument("--seeds", default="1,2", help="extra training seeds (seed 0 is always trained)")
    p.add_argument("--report-only", action="store_true", help="only rebuild the report from the copied result files")


def run(args) -> int:
    out = FOLDER if args.profile == "lite" else paths.stage_dir(args.profile, "filter_control")
    if not args.report_only:
        train(args.profile, tuple(int(s) for s in args.seeds.split(",") if s.strip()))
        print(f"copied {len(collect(args.profile, out))} result files to {out / 'results'}")
    path = write_report(out / "results", args.profile, out)
    r = mio.load_json(path)                        # the report just written (not computed a second time)
    for name in ("against_random_drop", "against_unfiltered"):
        print(f"{name}: {r[name]['verdict']} ({r[name].get('why', '')})")
    print(f"wrote {path}")
    return 0
