"""Every table of the paper, rebuilt from stored run results, our rows beside the paper's (repro/paper.py).

Results format: one JSON file per evaluated model/setting, anywhere under a results folder:

    {"name": "ours_filtered",                        # the key tables look up (keys: repro/paper.py)
     "aliases": ["loss:dash", "lambda_dash:0.1"],    # optional: other keys this same run stands for
     "setting": {"fusion": "duet", "dash": true},    # optional, free-form: what was run
     "replications": 3,
     "metrics": {"R_precision_top1": {"mean": 0.47, "interval": 0.003, "values": [0.46, 0.47, 0.48]},
                 "R_precision_top2": ..., "R_precision_top3": ..., "FID": ..., "MM_Dist": ...,
                 "Diversity": ..., "MultiModality": ...}}

Metric names and "mean" / "interval" (Student-t 95% over the replications, eval/stats.py) are those eval/protocol.py's `evaluate` writes;
"values" is optional. MultiModality may be missing (Real rows); every other metric is required.
`save_protocol_results(dir, evaluate(...), names={"Real": "real_filtered", "DUET": "fusion:duet"})` writes one
file per row of a protocol result. Two more kinds feed the parameter and inference-time tables:

    {"kind": "params", "name": "params", "modules": [{"module": "denoiser", "component": "Denoiser",
                                                      "params": 301234, "trainable": true}, ...]}
    {"kind": "inference", "name": "inference", "aits_s": 0.41, "poses_per_s": 480.0, "device": "CPU, 2 cores",
     "gflops": null, "gmacs": null}

Keys (which run fills which paper row; repro/paper.py has the helpers; every key is a ResultKey string,
repro/keys.py, and result files with a malformed one are an error):
    real, real_filtered                      the test motions themselves, full / filtered test set
    baseline, baseline_filtered              MLD, text only (fusion "none")
    ours, ours_text_only                     full model on the unfiltered data; † = no video at test time
    ours_filtered, ours_filtered_text_only   the same on the filtered data (= "+ DASH Loss")
    fusion:<name>                            a models/fusion.py FUSIONS variant, filtered data, no DASH
                                             (fusion:concat = "+ Video", fusion:duet = "+ DUET")
    encoder:big_finetuned | big_zeroshot | small_distilled     the video encoder study
    guidance_key(kind, p, omega), guidance:cfg                  e.g. guidance:dropout0.05:omega1.25
    lambda_key(lam) = lambda_dash:<lam>;  loss:infonce | loss:token | loss:dash
One run often stands for several keys: ours_filtered usually has aliases loss:dash, lambda_dash:0.1 and
guidance:dropout0.05:omega1.25 (its own settings). Module names that match the paper's (vae, denoiser, text_encoder, ...) sit beside its rows. Parsing and
checking live in repro/results.py (re-exported here); the claims and their verdicts in repro/claims.py.
    results = load_results("runs/results"); t = comparison_table(results); write_table(t, "figures", "x")
    regenerate_all("runs/results", "figures")        # every table with results + figures/tables.md
Our rows: the mean over training seeds (a row and its `<key>@seed<k>` replicas, claims.seeds_of) ± the Student-t
95% interval over those seeds (eval/stats.py seed_summary), Source "ours (n=5 seeds)", so a table's rows differ as
the claims' paired differences do; a row with one seed prints that model ± its sampling interval, "ours (n=1 seed;
sampling, n=3)". Each seed's model is a detail row (seed k, its sampling interval) in the CSV and JSON only.
Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .. import io as mio
from ..eval import stats
from . import claims, paper
from .keys import ResultKey
from .results import REQUIRED, Result, as_results, load_results, parse_result, save_protocol_results, save_result  # noqa: F401,E501  (re-exported)

METRICS = paper.METRICS
LABELS = paper.LABELS
ARROWS = paper.ARROWS
LATEX_ARROWS = {"↑": r"$\uparrow$", "↓": r"$\downarrow$", "→": r"$\rightarrow$", "": ""}
REAL_KEYS = ("real", "real_filtered")


# ---- tables -------------------------------------------------------------------------------------------------
@dataclass
class Cell:
    mean: float | None = None
    interval: float | None = None
    text: str | None = None          # printed as is (component names, "953 M")


@dataclass
class Column:
    key: str
    label: str
    arrow: str = ""
    digits: int = 3


@dataclass
class Row:
    label: str
    source: str                      # "paper" | "ours"
    key: str | None
    cells: dict[str, Cell]
    replications: int | None = None
    seeds: int | None = None         # ours: the training seeds its numbers are over (the mean row)
    seed: int | None = None          # ours: the training seed of a one-seed line
    interval: str | None = None      # ours: "seeds" (Student-t over training seeds) | "sampling" (over replications)
    basis: str | None = None         # printed in the Source column: "n=5 seeds", "n=1 seed; sampling, n=3"
    detail: bool = False             # a per-seed line: in the CSV and JSON only, not in Markdown / LaTeX


@dataclass
class Table:
    name: str
    title: str
    where: str                       # the paper's table it mirrors
    columns: list[Column]
    rows: list[Row]
    notes: list[str] = field(default_factory=list)          # about our rows (missing runs, ...)
    paper_notes: list[str] = field(default_factory=list)    # the paper's own inconsistencies


def _fmt(cell: Cell | None, col: Column, latex: bool = False) -> str:
    if cell is None or (cell.text is None and cell.mean is None):
        return "--" if latex else "—"
    if cell.text is not None:
        return _tex(cell.text) if latex else cell.text
    m = f"{cell.mean:.{col.digits}f}"
    if cell.interval is None:
        return f"${m}$" if latex else m
    h = f"{cell.interval:.{col.digits}f}"
    return f"${m}^{{\\pm {h}}}$" if latex else f"{m} ± {h}"


def _source(row: Row) -> str:
    if row.basis is not None:
        return f"{row.source} ({row.basis})"
    return row.source if row.replications is None else f"{row.source} (n={row.replications})"


def _shown(t: Table) -> list[Row]:
    """The rows Markdown and LaTeX print: the per-seed lines stay in the CSV and JSON."""
    return [r for r in t.rows if not r.detail]


def _tex(s: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                 ("†", r"$\dagger$"), ("ω", r"$\omega$"), ("λ", r"$\lambda$"), ("ε", r"$\epsilon$")):
        s = s.replace(a, b)
    return s


def to_markdown(t: Table) -> str:
    head = ["Row", "Source"] + [f"{c.label} {c.arrow}".strip() for c in t.columns]
    lines = [f"### {t.title} ({t.where})", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in _shown(t):
        cells = [r.label, _source(r)] + [_fmt(r.cells.get(c.key), c) for c in t.columns]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines += [f"- {n}" for n in t.notes]
    if t.paper_notes:
        lines += ["", "Paper notes (kept as printed):"] + [f"- {n}" for n in t.paper_notes]
    return "\n".join(lines).rstrip() + "\n"


def to_latex(t: Table) -> str:
    head = ["Row", "Source"] + [f"{_tex(c.label)} {LATEX_ARROWS[c.arrow]}".strip() for c in t.columns]
    out = [f"% {t.title} ({t.where}); generated by `motionduet-lite tables`, do not edit",
           *[f"% paper note: {n}" for n in t.paper_notes], *[f"% note: {n}" for n in t.notes],
           r"\begin{tabular}{ll" + "c" * len(t.columns) + "}", r"\toprule", " & ".join(head) + r" \\", r"\midrule"]
    for r in _shown(t):
        cells = [_tex(r.label), _tex(_source(r))] + [_fmt(r.cells.get(c.key), c, latex=True) for c in t.columns]
        out.append(" & ".join(cells) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(out) + "\n"


def to_csv(t: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["row", "source", "key", "seeds", "seed", "interval_over", "replications"]
               + [x for c in t.columns for x in (c.key, c.key + "_interval")])
    for r in t.rows:
        vals = []
        for c in t.columns:
            cell = r.cells.get(c.key)
            if cell is None:
                vals += ["", ""]
            elif cell.text is not None:
                vals += [cell.text, ""]
            else:
                vals += [repr(cell.mean), "" if cell.interval is None else repr(cell.interval)]
        w.writerow([r.label, r.source, r.key or "", "" if r.seeds is None else r.seeds,
                    "" if r.seed is None else r.seed, r.interval or "", r.replications or ""] + vals)
    return buf.getvalue()


def to_json(t: Table) -> dict:
    return {"name": t.name, "title": t.title, "where": t.where,
            "columns": [{"key": c.key, "label": c.label, "arrow": c.arrow} for c in t.columns],
            "rows": [{"label": r.label, "source": r.source, "key": r.key, "replications": r.replications,
                      "seeds": r.seeds, "seed": r.seed, "interval_over": r.interval, "detail": r.detail,
                      "cells": {k: {"mean": v.mean, "interval": v.interval, "text": v.text}
                                for k, v in r.cells.items()}} for r in t.rows],
            "notes": t.notes, "paper_notes": t.paper_notes}


def write_table(t: Table, out_dir, name: str | None = None) -> dict[str, Path]:
    """Write <name>.md, .tex, .csv, .json atomically into out_dir; returns {format: path}."""
    name = name or t.name
    out = Path(out_dir)
    return {"md": mio.atomic_write_text(out / f"{name}.md", to_markdown(t)),
            "tex": mio.atomic_write_text(out / f"{name}.tex", to_latex(t)),
            "csv": mio.atomic_write_text(out / f"{name}.csv", to_csv(t)),
            "json": mio.save_json(out / f"{name}.json", to_json(t))}


# ---- one function per paper table ---------------------------------------------------------------------------
def _family(key: str) -> str | None:
    rk = ResultKey.parse(key)
    return rk.family if rk else None


OURS_NOTE = ("ours: the mean over training seeds (the row and its `<row>@seed<k>` replicas) ± the Student-t 95% "
             "interval over those seeds ('n=5 seeds'), so the rows compare as the claims do (repro/claims.py); a row "
             "trained with one seed prints that model ± its sampling interval (Student-t over its replications, "
             "'n=1 seed; sampling, n=3'); the Real rows are the test motions ± their sampling interval. Each seed's "
             "model, with its sampling interval, is a line of its own in the CSV and JSON.")


def _cells(r: Result, metrics) -> dict[str, Cell]:
    return {m: Cell(*r.metrics[m]) for m in metrics if m in r.metrics}


def _ours_rows(label: str, key: str, results: Mapping[str, Result], metrics) -> list[Row]:
    """Our row of `key`: the mean over its training seeds with the Student-t 95% interval over seeds
    (eval/stats.py seed_summary), then one detail line per seed (its sampling interval); one seed: that model
    with its sampling interval. Real rows (no training): the test motions' sampling interval."""
    r = results[key]
    n_rep = r.replications
    if key in REAL_KEYS:
        return [Row(label, "ours", key, _cells(r, metrics), n_rep, interval="sampling",
                    basis=f"test motions; sampling, n={n_rep}")]
    runs = claims.seeds_of(results, key)
    if len(runs) < 2:
        return [Row(label, "ours", key, _cells(r, metrics), n_rep, seeds=1, seed=0, interval="sampling",
                    basis=f"n=1 seed; sampling, n={n_rep}")]
    over = {}
    for m in metrics:
        by_seed = {s: x.metrics[m][0] for s, x in runs.items() if m in x.metrics}
        if len(by_seed) == len(runs):
            iv = stats.seed_summary(by_seed)
            over[m] = Cell(iv.mean, iv.half)
    rows = [Row(label, "ours", key, over, n_rep, seeds=len(runs), interval="seeds", basis=f"n={len(runs)} seeds")]
    for s, x in sorted(runs.items()):
        rows.append(Row(label, "ours", x.name, _cells(x, metrics), x.replications, seed=s, interval="sampling",
                        basis=f"seed {s}; sampling, n={x.replications}", detail=True))
    return rows


def metric_table(pt: paper.PaperTable, results: Mapping[str, Result]) -> Table | None:
    """Paper rows, each followed by ours where a result exists; None when no non-Real row has a result."""
    cols = [Column(m, LABELS[m], ARROWS[m]) for m in pt.metrics]
    rows, missing, have = [], [], False
    for pr in pt.rows:
        rows.append(Row(pr.label, "paper", pr.key, {m: Cell(*v) for m, v in pr.values.items()}))
        if pr.key is None:
            continue
        r = results.get(pr.key)
        if r is None or r.kind != "metrics":
            missing.append(pr.key)
            continue
        have |= pr.key not in REAL_KEYS
        rows += _ours_rows(pr.label, pr.key, results, pt.metrics)
    known = {pr.key for pr in pt.rows}
    if pt.extra_family:                     # sweep points we ran that the paper did not
        for key in sorted(k for k in results if _family(k) == pt.extra_family and k not in known):
            if results[key].kind == "metrics":
                rows += _ours_rows(key, key, results, pt.metrics)
                have = True
    if not have:
        return None
    notes = [OURS_NOTE] + ([f"not run (no result): {', '.join(dict.fromkeys(missing))}"] if missing else [])
    return Table(pt.name, pt.title, f"{pt.where}, {pt.latex_label}", cols, rows, notes,
                 list(paper.PAPER_NOTES.get(pt.name, [])))


def comparison_table(results): return metric_table(paper.COMPARISON, results)
def fusion_table(results): return metric_table(paper.FUSION, results)
def fusion_full_table(results): return metric_table(paper.FUSION_FULL, results)
def components_table(results): return metric_table(paper.COMPONENTS, results)
def components_full_table(results): return metric_table(paper.COMPONENTS_FULL, results)
def video_encoders_table(results): return metric_table(paper.VIDEO_ENCODERS, results)
def video_encoders_full_table(results): return metric_table(paper.VIDEO_ENCODERS_FULL, results)
def guidance_table(results): return metric_table(paper.GUIDANCE, results)
def guidance_full_table(results): return metric_table(paper.GUIDANCE_FULL, results)
def lambda_dash_table(results): return metric_table(paper.LAMBDA_DASH, results)
def loss_table(results): return metric_table(paper.LOSS, results)


def _special(results: Mapping[str, Result], kind: str) -> Result | None:
    found = list({id(r): r for r in results.values() if r.kind == kind}.values())   # aliases share a Result
    if len(found) > 1:
        raise ValueError(f"more than one {kind} result: {', '.join(r.source or r.name for r in found)}")
    return found[0] if found else None


def params_table(results: Mapping[str, Result]) -> Table | None:
    """App. D.8: parameter count per module, paper beside ours (matched by module name)."""
    r = _special(results, "params")
    if r is None:
        return None
    cols = [Column("component", "Component"), Column("params", "Param. Count"), Column("trainable", "Trainable")]
    ours = {m["module"]: m for m in r.extra["modules"]}

    def our_row(m):
        return Row(m["module"], "ours", m["module"], {
            "component": Cell(text=str(m.get("component", ""))), "params": Cell(text=f"{m['params'] / 1e6:.3g} M"),
            "trainable": Cell(text={True: "yes", False: "no"}.get(m.get("trainable"), "?"))})
    rows = []
    for module, component, printed, _ in paper.PARAMS:
        rows.append(Row(module, "paper", module, {"component": Cell(text=component), "params": Cell(text=printed)}))
        if module in ours:
            rows.append(our_row(ours.pop(module)))
    rows += [our_row(m) for m in ours.values()]
    top = [m for m in r.extra["modules"] if "." not in m["module"]]     # "denoiser.fusion" is part of "denoiser"
    trainable = sum(m["params"] for m in top if m.get("trainable"))
    frozen = sum(m["params"] for m in top if m.get("trainable") is False)
    notes = [f"paper prose: {paper.PARAMS_TEXT['trainable'] / 1e6:.1f} M trainable, "
             f"{paper.PARAMS_TEXT['frozen'] / 1e9:.1f} B frozen; ours: {trainable / 1e6:.3g} M trainable, "
             f"{frozen / 1e6:.3g} M frozen"]
    return Table("params", "Parameters per module", "App. D.8, tab:params", cols, rows, notes,
                 list(paper.PAPER_NOTES["params"]))


def inference_table(results: Mapping[str, Result]) -> Table | None:
    """App. D.7: average inference time per sample, poses per second, operation counts."""
    r = _special(results, "inference")
    if r is None:
        return None
    cols = [Column("aits_s", "AITS (s)", "↓"), Column("poses_per_s", "poses/s", "↑", 2),
            Column("gflops", "GFLOPs", "", 0), Column("gmacs", "GMACs", "", 0), Column("device", "Device")]

    def row(src, d):
        cells = {k: Cell(d[k]) for k in ("aits_s", "poses_per_s", "gflops", "gmacs") if d.get(k) is not None}
        if "aits_interval" in d:
            cells["aits_s"].interval = d["aits_interval"]
        return Row("MotionDuet", src, None if src == "paper" else r.name,
                   cells | {"device": Cell(text=str(d.get("device", "?")))})
    return Table("inference", "Inference time", "App. D.7 (text)", cols, [row("paper", paper.INFERENCE),
                 row("ours", r.extra)], [], list(paper.PAPER_NOTES["inference"]))


def seeds_table(results: Mapping[str, Result]) -> Table | None:
    """Rows with training-seed replicas (`<key>@seed<k>`): the mean over seeds with its Student-t 95% interval
    over seeds, then each seed's model with its sampling interval (Student-t over its replications)."""
    keys = {k: rk for k in results if (rk := ResultKey.parse(k)) is not None}
    bases = sorted({rk.base.key for rk in keys.values() if rk.seed and rk.base.key in results})
    if not bases:
        return None
    cols = [Column(m, LABELS[m], ARROWS[m]) for m in METRICS]
    rows = []
    for key in bases:
        runs = {0: results[key]} | {rk.seed: results[k] for k, rk in keys.items() if rk.seed and rk.base.key == key}
        over = {}
        for m in METRICS:
            vals = [r.metrics[m][0] for r in runs.values() if m in r.metrics]
            if len(vals) == len(runs):
                iv = stats.t_interval(vals)
                over[m] = Cell(iv.mean, iv.half)
        rows.append(Row(f"{key}: over {len(runs)} seeds", "ours", key, over, seeds=len(runs), interval="seeds",
                        basis=f"n={len(runs)} seeds"))
        for seed, r in sorted(runs.items()):
            rows.append(Row(f"{key}, seed {seed}", "ours", r.name,
                            {m: Cell(*r.metrics[m]) for m in METRICS if m in r.metrics}, r.replications, seed=seed,
                            interval="sampling", basis=f"seed {seed}; sampling, n={r.replications}"))
    notes = ["'over N seeds': mean of the seeds' models ± the Student-t 95% interval over seeds (n = seeds); "
             "'seed k': that model ± its sampling interval (Student-t over its replications, n = replications). "
             "Seed 0 is the grid's own run."]
    return Table("seeds", "Training-seed replicas: the interval over seeds vs the sampling interval",
                 "not in the paper", cols, rows, notes)


BUILDERS = {"comparison": comparison_table, "fusion": fusion_table, "fusion_full": fusion_full_table,
            "components": components_table, "components_full": components_full_table,
            "video_encoders": video_encoders_table, "video_encoders_full": video_encoders_full_table,
            "guidance": guidance_table, "guidance_full": guidance_full_table, "lambda_dash": lambda_dash_table,
            "loss": loss_table, "params": params_table, "inference": inference_table, "seeds": seeds_table}


def expected_keys(name: str) -> list[str]:
    """The result keys (or kind) a table needs."""
    if name in ("params", "inference"):
        return [f"a result of kind {name!r}"]
    if name == "seeds":
        return ["<key>@seed<k> seed replicas (exp.seeds)"]
    pt = paper.table(name)
    keys = [r.key for r in pt.rows if r.key is not None]
    return list(dict.fromkeys(keys)) + ([f"{pt.extra_family}:*"] if pt.extra_family else [])
