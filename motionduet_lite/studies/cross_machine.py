"""How far a lite rerun on another machine is from the committed results, stage by stage.

    motionduet-lite study cross_machine [--runs fusion:add] [--out results/lite/cross_machine.json]

Run it in a cache where the stages ran again on this machine (`reproduce --profile lite`, with the runs named by
--runs retrained at their committed seed). It compares, with the committed files:

  data        the dataset hash (split lists, Mean/Std) against the one the shipped VAE was trained on
  renders     the digest of every clip (results/lite/renders/videos_sha256.json)
  cleaning    kept.txt, train_filtered.txt and the per-source metrics (results/lite/clean/)
  evaluator   the loss history of the evaluator trained here (results/lite/runs/curves/evaluator.json): the first
              step that differs and the largest relative difference; then the Real rows (test motions scored by
              this evaluator, results/lite/runs/results/real*.json), which differ only through the evaluator
  denoisers   each retrained run's loss curve (results/lite/runs/curves/<run>.csv) and its result row

The answer goes to --out with this machine's CPU model, and `readme_sentence` turns it into the README's words.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

from .. import config as C
from .. import io as mio
from .. import paths
from .. import repro as X
from ..eval.protocol import evaluate
from ..render.job import compare_clip_hashes, videos_digest
from ..repro.common import root_hash
from ..repro.machine import machine

REPO = paths.REPO_ROOT

METRICS = ("R_precision_top3", "FID", "MM_Dist", "Diversity")


def first_difference(a: list[float], b: list[float]) -> dict:
    """The first index where two float sequences differ, the largest relative difference, and the last values."""
    n = min(len(a), len(b))
    first = next((i for i in range(n) if a[i] != b[i]), None)
    rel = max((abs(a[i] - b[i]) / max(abs(b[i]), 1e-12) for i in range(n)), default=0.0)
    at = abs(a[first] - b[first]) / max(abs(b[first]), 1e-12) if first is not None else 0.0
    return {"steps": n, "first_differing_step": first, "relative_difference_there": at,
            "max_relative_difference": rel,
            "last_here": a[n - 1] if n else None, "last_committed": b[n - 1] if n else None}


def _curve(path: Path) -> list[float]:
    with open(path) as f:
        return [float(r["loss"]) for r in csv.DictReader(f)]


def _row(path: Path) -> dict:
    m = json.loads(path.read_text())["metrics"]
    return {k: m[k]["mean"] for k in METRICS if k in m}


def compare(runs: list[str], profile: str = "lite", committed: Path | None = None,
            shipped_vae: Path | None = None) -> dict:
    """This cache's stages against the committed files (default results/<profile>/ and the shipped VAE's
    weights/<profile>/vae/config.json), stage by stage (see the module docstring)."""
    committed = Path(committed) if committed else REPO / "results" / profile
    cache = paths.cache_root() / profile
    cfg = C.load(profile)
    here = machine()
    out = {"machine": {"cpu": here["cpu"], "torch": here["torch"]},
           "committed_machine": "not recorded by the committed runs' logs"}
    data_hash = root_hash(X.data_root(cfg))
    shipped_vae = json.loads(Path(shipped_vae or REPO / "weights" / profile / "vae" / "config.json").read_text())
    out["data"] = {"hash": data_hash, "identical": data_hash == shipped_vae["data"],
                   "of": "split lists and Mean/Std, against the data hash the shipped VAE was trained on"}
    digest = videos_digest(cache / "renders")
    want = json.loads((committed / "renders" / "videos_sha256.json").read_text())
    out["renders"] = {"clips": digest["clips"] if digest else 0,
                      "identical": bool(digest) and digest["digest"] == want["digest"]}
    listing = committed / "renders" / "videos_sha256.txt.gz"
    if digest and listing.is_file():              # which clips differ, where the committed run kept its listing
        c = compare_clip_hashes(cache / "renders", listing)
        out["renders"].update(differing=c["differing"], differing_ids=c["differing_ids"], only_here=c["only_a"],
                              only_committed=c["only_b"])
    clean = {}
    for f in ("kept.txt", "train_filtered.txt"):
        clean[f] = (cache / "clean" / f).read_bytes() == (committed / "clean" / f).read_bytes()
    here = json.loads((cache / "clean" / "metrics.json").read_text())["sources"]
    there = json.loads((committed / "clean" / "metrics.json").read_text())["sources"]

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if "second" not in k and "time" not in k}
        return [strip(v) for v in x] if isinstance(x, list) else x
    clean["sources_identical"] = sorted(s for s in here if s in there and strip(here[s]) == strip(there[s]))
    clean["sources_not_run_here"] = sorted(set(there) - set(here))
    out["cleaning"] = clean

    root = X.data_root(cfg)
    ev_dir = X.evaluator_dir(cfg, root)
    hist = json.loads((ev_dir / "history.json").read_text())
    ref = json.loads((committed / "runs" / "curves" / "evaluator.json").read_text())
    out["evaluator"] = {"shipped": (ev_dir / "shipped.json").is_file(),
                        "loss": first_difference([h["loss"] for h in hist], [h["loss"] for h in ref])}
    evaluator, _ = X.train_or_load_evaluator(cfg, progress=False)
    vec = X.word_vectorizer(cfg)
    reals = {}
    for split, name in (("all", "real"), ("filtered", "real_filtered")):
        res = evaluate({}, X.test_loader(cfg, split, vec), evaluator, cfg.eval, include_real=True)
        row = {k: res["rows"]["Real"][k]["mean"] for k in METRICS if k in res["rows"]["Real"]}
        reals[name] = {"here": row, "committed": _row(committed / "runs" / "results" / f"{name}.json")}
    out["evaluator"]["real_rows"] = reals
    den = {}
    for name in runs:
        run, _ = X.find_run(cfg, name)
        key = X.safe_name(name)
        folder = next((p for p in sorted((cache / "runs" / "denoisers").glob(f"{key}-*"))
                       if (p / "ckpt" / "losses.csv").is_file()), None)
        if folder is None:
            den[name] = {"missing": "not retrained in this cache"}
            continue
        entry = {"loss": first_difference(_curve(folder / "ckpt" / "losses.csv"),
                                          _curve(committed / "runs" / "curves" / f"{key}.csv"))}
        rows = {}
        for k, _ in run.rows:
            f = f"{k.key.replace(':', '__')}.json"
            if (cache / "runs" / "results" / f).is_file():
                rows[k.key] = {"here": _row(cache / "runs" / "results" / f),
                               "committed": _row(committed / "runs" / "results" / f)}
        entry["rows"] = rows
        den[name] = entry
    out["denoisers"] = den
    return out


def readme_sentence(d: dict) -> str:
    """The README's account of a rerun on another machine, from results/lite/cross_machine.json."""
    ev = d["evaluator"]
    r = ev["real_rows"]["real"]
    parts = [f"On another machine ({d['machine']['cpu']}, torch {d['machine']['torch']}), the data, "
             f"the {d['renders']['clips']:,} rendered clips and the cleaning's kept lists came out byte for byte "
             f"the same" if d["data"]["identical"] and d["renders"]["identical"]
             and all(d["cleaning"][f] for f in ("kept.txt", "train_filtered.txt"))
             else f"On another machine ({d['machine']['cpu']}), the data, the renders or the cleaning differed"]
    parts.append(f"training did not: the evaluator's loss first differs at step {ev['loss']['first_differing_step']}"
                 f" (by {ev['loss']['relative_difference_there']:.0e} of its value), and scored with it the real test motions read R@3 "
                 f"{r['here']['R_precision_top3']:.3f}, FID {r['here']['FID']:.4f} and MM Dist "
                 f"{r['here']['MM_Dist']:.3f} against {r['committed']['R_precision_top3']:.3f}, "
                 f"{r['committed']['FID']:.4f} and {r['committed']['MM_Dist']:.3f}")
    for name, e in d["denoisers"].items():
        if "loss" not in e:
            continue
        row = next(iter(e["rows"].values()))
        parts.append(f"`{name}` retrained at its committed seed first differs at step "
                     f"{e['loss']['first_differing_step']} (by {e['loss']['relative_difference_there']:.0e}) and ends at FID {row['here']['FID']:.2f} against "
                     f"{row['committed']['FID']:.2f} (R@3 {row['here']['R_precision_top3']:.3f} against "
                     f"{row['committed']['R_precision_top3']:.3f})")
    return "; ".join(parts) + " (`results/lite/cross_machine.json`)."


def add_arguments(ap) -> None:
    ap.add_argument("--profile", default="lite")
    ap.add_argument("--runs", default="fusion:add", help="comma-separated runs retrained at their committed seed")
    ap.add_argument("--out", default="", help="default results/<profile>/cross_machine.json")
    ap.add_argument("--committed", default="", help="the committed files to compare with (default results/<profile>)")
    ap.add_argument("--shipped-vae", default="", help="the shipped VAE's config.json, whose data hash is compared "
                                                      "(default weights/<profile>/vae/config.json)")


def run(a) -> int:
    d = compare([r for r in a.runs.split(",") if r], a.profile, a.committed or None, a.shipped_vae or None)
    out = Path(a.out) if a.out else REPO / "results" / a.profile / "cross_machine.json"
    mio.save_json(out, d)
    print(readme_sentence(d))
    return 0
