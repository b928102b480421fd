"""Each notebook's key figure, drawn from committed files only, with a sidecar of the numbers it draws.

    make_all()                 # every figure into figures/, each with figures/<stem>.figure.json
    check()                    # [] when every sidecar still matches the committed sources; else one line per figure
    course_block(times)        # the README's course table (minutes from results/notebook_times.tsv)

A figure is a `KeyFigure`: the committed files it reads (`sources`, repository-relative), a function that turns
them into the numbers the figure draws ({source: numbers}), and a function that draws those numbers and nothing
else. The sidecar holds the numbers, the sha256 of every source and of the PNG. `check` recomputes the numbers
from the sources and names the first source whose numbers no longer match, so a committed figure cannot go
stale unnoticed (tests/test_key_figures.py; `motionduet-lite figures --check`). Two key figures are made
elsewhere (the gallery study's animation, notebook 02's appearances) and are only required to exist.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .. import config
from .. import io as mio
from .. import paths
from ..features import FEATURE_GROUPS
from ..repro import report
from ..repro import runs as grid_runs

FIGURES = "figures"
TIMES = "results/notebook_times.tsv"
TIMES_COLUMNS = ("path", "wall_s", "user_s", "sys_s", "load_avg_1_5_15")


# ---- numbers -------------------------------------------------------------------------------------------------
def _clean(x):
    """JSON-ready numbers: floats to 6 significant digits, NaN and inf to None, tuples to lists."""
    if isinstance(x, Mapping):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)) or x is None or isinstance(x, str):
        return bool(x) if isinstance(x, np.bool_) else x
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    return None if not math.isfinite(x) else float(f"{x:.6g}")


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _json(root: Path, rel: str):
    path = root / rel
    if not path.is_file():
        raise FileNotFoundError(f"{rel}: not found (a key figure reads it)")
    return json.loads(path.read_text())


def _table_rows(table: Mapping, source: str, metric: str) -> dict[str, list]:
    """{row key: [mean, interval, seeds]} of one table's rows from `source` (ours: the means over seeds, without
    the per-seed lines)."""
    out = {}
    for r in table["rows"]:
        if r["source"] == source and not r["detail"] and r["key"] and "@" not in r["key"] and metric in r["cells"]:
            c = r["cells"][metric]
            out[r["key"]] = [c["mean"], c["interval"], r["seeds"] or 1]
    return out


def _curve(root: Path, rel: str, column: str, points: int = 80) -> list[list[float]]:
    """[[step, mean of `column` over the window]] in `points` equal windows of a losses CSV."""
    path = root / rel
    if not path.is_file():
        raise FileNotFoundError(f"{rel}: not found (a key figure reads it)")
    rows = list(csv.DictReader(path.open()))
    if not rows or column not in rows[0]:
        raise ValueError(f"{rel}: expected a CSV with columns step and {column}")
    step = np.array([float(r["step"]) for r in rows])
    y = np.array([float(r[column]) for r in rows])
    edges = np.linspace(0, len(y), min(points, len(y)) + 1).astype(int)
    return [[float(step[a:b].mean()), float(y[a:b].mean())] for a, b in zip(edges[:-1], edges[1:]) if b > a]


# ---- drawing helpers -----------------------------------------------------------------------------------------
def _figure(w: float, h: float, cols: int = 1, rows: int = 1):
    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(rows * cols)]
    return fig, axes


def _save(fig: Figure, path: Path) -> None:
    fig.tight_layout()
    with mio.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})


# ---- 01: HumanML3D's feature groups on its own example clip ----------------------------------------------------
CLIP = "tests/data/humanml3d/new_joint_vecs/012314.npy"
MEAN, STD = "tests/data/humanml3d/Mean.npy", "tests/data/humanml3d/Std.npy"


def features_numbers(root: Path) -> dict:
    x = np.load(root / CLIP, allow_pickle=False)
    z = (x - np.load(root / MEAN, allow_pickle=False)) / np.load(root / STD, allow_pickle=False)
    groups = {name: {"width": sl.stop - sl.start, "rms_by_frame": np.sqrt((z[:, sl] ** 2).mean(1))}
              for name, sl in FEATURE_GROUPS.items()}
    return {CLIP: {"frames": int(x.shape[0]), "width": int(x.shape[1]), "groups": groups},
            MEAN: {"width": int(np.load(root / MEAN).shape[0])}, STD: {"width": int(np.load(root / STD).shape[0])}}


def features_draw(n: Mapping, path: Path) -> None:
    clip = n[CLIP]
    fig, (a, b) = _figure(10, 3.2, cols=2)
    names = list(clip["groups"])
    a.barh(names, [clip["groups"][g]["width"] for g in names], color="#4c72b0")
    for i, g in enumerate(names):
        a.text(clip["groups"][g]["width"] + 2, i, str(clip["groups"][g]["width"]), va="center", fontsize=8)
    a.invert_yaxis()
    a.set_xlim(0, 1.12 * max(clip["groups"][g]["width"] for g in names))
    a.set(title=f"{clip['width']} features per frame, in {len(names)} groups", xlabel="features")
    t = np.arange(clip["frames"]) / 20
    for g in names:
        b.plot(t, clip["groups"][g]["rms_by_frame"], lw=1.2, label=g)
    b.set(title="HumanML3D's clip 012314, group by group", xlabel="seconds (20 fps)",
          ylabel="RMS of (x - Mean) / Std")
    b.legend(fontsize=7, ncol=2)
    _save(fig, path)


# ---- 03: the cleaning rules against graded anomalies -------------------------------------------------------------
STUDY = "results/lite/clean/study.json"
GRADED = {"head_turn": "backface:corrected", "head_pitch": "head:ears", "toe_raise": "foot_knee",
          "knee_flip": "foot_knee"}


def cleaning_numbers(root: Path) -> dict:
    s = _json(root, STUDY)["sources"]["skinned"]
    out = {}
    for kind, rule in GRADED.items():
        g = [x for x in s[rule]["grades"] if x["kind"] == kind and x["scope"] == "clip"]
        out[kind] = {"rule": rule, "grade": [float(x["grade"]) for x in g], "recall": [x["recall"] for x in g],
                     "clean_rate": s[rule]["clean"]["rate"]}
    return {STUDY: out}


def cleaning_draw(n: Mapping, path: Path) -> None:
    d = n[STUDY]
    fig, axes = _figure(12, 3.0, cols=len(d))
    for ax, (kind, r) in zip(axes, d.items()):
        ax.plot(r["grade"], r["recall"], "o-", label="anomalous clips rejected")
        ax.axhline(r["clean_rate"], c="k", ls=":", lw=1, label="clean clips rejected")
        ax.set(title=f"{kind} → rule {r['rule']}", xlabel="grade of the anomaly (degrees)", ylim=(-0.02, 1.02))
    axes[0].set_ylabel("share of clips rejected")
    axes[0].legend(fontsize=7, loc="center right")
    _save(fig, path)


# ---- 04: the video encoders' linear probes ---------------------------------------------------------------------
PROBE = "results/lite/encoders/probe.json"
ENCODERS = {"pretrained": "teacher, pretrained\n(ViT-G frozen)", "finetuned": "teacher, fine-tuned\n(ViT-G fine-tuned)",
            "distilled": "student, distilled\n(ViT-B)"}


PROBE_HELD_OUT = "results/lite/encoders/probe_held_out.json"   # the same probe on the held-out appearances


def probe_numbers(root: Path) -> dict:
    p = _json(root, PROBE)
    out = {PROBE: {k: {m: p[k][m] for m in ("r2", "r_at_1", "chance_r_at_1", "params", "n_test")} for k in ENCODERS}}
    if (root / PROBE_HELD_OUT).is_file():
        h = _json(root, PROBE_HELD_OUT)
        out[PROBE_HELD_OUT] = {k: {m: h[k][m] for m in ("r2", "r_at_1", "chance_r_at_1", "n_test")} for k in ENCODERS}
    return out


def probe_draw(n: Mapping, path: Path) -> None:
    p, h = n[PROBE], n.get(PROBE_HELD_OUT)
    fig, (a, b) = _figure(9, 3.0, cols=2)
    labels = [ENCODERS[k] for k in p]
    x = np.arange(len(labels))
    w = 0.4 if h else 0.8
    for ax, m, title in ((a, "r2", "motion from video features: linear probe R² (test)"),
                         (b, "r_at_1", f"motion retrieval R@1 among {p['pretrained']['n_test']} test clips")):
        ax.bar(x - (w / 2 if h else 0), [p[k][m] for k in p], w, color="#4c72b0" if m == "r2" else "#dd8452",
               label="training appearances" if h else None)
        if h:
            vals = [h[k][m] for k in p]
            floor = -0.45 if m == "r2" else 0.0               # a negative R^2 (worse than the mean) is cut here
            ax.bar(x + w / 2, [max(v, floor) for v in vals], w, color="#8c8c8c", label="held-out appearances")
            for xi, v in zip(x, vals):
                ax.annotate(f"{v:.2f}" if m == "r2" else f"{v:.3f}", (xi + w / 2, max(v, floor)), ha="center", fontsize=7,
                            va="top" if v < 0 else "bottom", xytext=(0, -2 if v < 0 else 2),
                            textcoords="offset points")
        ax.set_xticks(x, labels)
        ax.set(title=title, ylim=((-0.5 if h else 0), 1) if m == "r2" else (0, None))
        if h and m == "r2":
            ax.axhline(0, c="k", lw=0.6)
    b.axhline(p["pretrained"]["chance_r_at_1"], c="k", ls=":", label="chance")
    b.legend(fontsize=8)
    if h:
        a.legend(fontsize=8)
    for ax in (a, b):
        ax.tick_params(axis="x", labelsize=8)
    _save(fig, path)


# ---- 05: the fusion ablation, ours beside the paper's --------------------------------------------------------------
FUSION = "figures/table_fusion_full.json"


def fusion_numbers(root: Path) -> dict:
    t = _json(root, FUSION)
    out = {}
    for metric in ("FID", "R_precision_top3"):
        ours = {k: v for k, v in _table_rows(t, "ours", metric).items() if k.startswith("fusion:")}
        paper = {k: v for k, v in _table_rows(t, "paper", metric).items() if k in ours}
        out[metric] = {"ours": ours, "paper": paper}
    return {FUSION: out}


def _span(rows: Mapping) -> str:
    vals = [v[0] for v in rows.values()]
    return f"{min(vals):.2f}–{max(vals):.2f}" if vals else "–"


def fusion_draw(n: Mapping, path: Path) -> None:
    d = n[FUSION]
    fig, axes = _figure(11, 3.8, cols=2)
    for ax, (metric, label, lower) in zip(axes, (("FID", "FID (lower is better)", True),
                                                 ("R_precision_top3", "R@3 (higher is better)", False))):
        ours, paper = d[metric]["ours"], d[metric]["paper"]
        keys = sorted(ours, key=lambda k: ours[k][0], reverse=not lower)      # the best on top
        y = np.arange(len(keys))
        ax.barh(y - 0.2, [ours[k][0] for k in keys], 0.4, xerr=[ours[k][1] for k in keys], capsize=2,
                color=["#c44e52" if k == "fusion:duet" else "#4c72b0" for k in keys],
                label="ours (mean over seeds, 95% interval; red: DUET)")
        has = [i for i, k in enumerate(keys) if k in paper]
        if metric == "R_precision_top3" and has:
            ax.barh(y[has] + 0.2, [paper[keys[i]][0] for i in has], 0.4, color="#999999", label="paper")
        ax.set_yticks(y, [f"{k.split(':', 1)[1]} ({ours[k][2]} seed{'s' if ours[k][2] > 1 else ''})" for k in keys],
                      fontsize=8)
        ax.invert_yaxis()
        ax.set(title=label, xlabel=label.split(" (")[0])
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False)
    axes[0].set_title(f"FID (lower is better; the paper's: {_span(d['FID']['paper'])}, off this scale)", fontsize=10)
    _save(fig, path)


# ---- 06: how much of the loss DASH takes ---------------------------------------------------------------------------
SHARE = "results/lite/dash_share.json"
SHARE_RUNS = ("ours_filtered", "loss:token", "lambda_dash:0.5", "lambda_dash:1", "lambda_dash:10", "lambda_dash:100")


def dash_share_numbers(root: Path) -> dict:
    runs = _json(root, SHARE)["runs"]
    return {SHARE: {r: {k: runs[r][k] for k in ("lambda", "share_first_10pct", "share_last_20pct")}
                    for r in SHARE_RUNS if r in runs}}


def dash_share_draw(n: Mapping, path: Path) -> None:
    d = n[SHARE]
    fig, (ax,) = _figure(8, 3.4)
    x = np.arange(len(d))
    ax.bar(x - 0.2, [100 * v["share_first_10pct"] for v in d.values()], 0.4, label="first 10% of training")
    ax.bar(x + 0.2, [100 * v["share_last_20pct"] for v in d.values()], 0.4, label="last 20% of training")
    ax.set_xticks(x, [f"{r}\nλ = {v['lambda']:g}" for r, v in d.items()], fontsize=8)
    ax.set(yscale="log", ylabel="% of the training loss", title="the weighted DASH term's share of the loss (lite grid)")
    ax.axhline(1, c="k", ls=":", lw=1)
    ax.legend(fontsize=8)
    _save(fig, path)


# ---- 07 and the sweeps: auto-guidance over ω ----------------------------------------------------------------------
GUIDANCE = "figures/table_guidance_full.json"
WEAK = {"dropout0.05": "dropout 5%", "noise0.1": "noise 10%", "dropout0.1": "dropout 10%", "noise0.05": "noise 5%",
        "dropout0.4": "dropout 40% (not in the paper)"}


def _omega_curves(rows: Mapping) -> dict:
    out = {}
    for key, v in rows.items():
        if key.startswith("guidance:") and ":omega" in key:
            _, weak, omega = key.split(":")
            out.setdefault(weak, []).append([float(omega[len("omega"):]), *v])
    return {w: sorted(c) for w, c in out.items()}


def guidance_numbers(root: Path) -> dict:
    t = _json(root, GUIDANCE)
    out = {}
    for metric in ("FID", "R_precision_top3"):
        ours, paper = _table_rows(t, "ours", metric), _table_rows(t, "paper", metric)
        out[metric] = {"ours": _omega_curves(ours), "paper": _omega_curves(paper),
                       "cfg": {"ours": ours.get("guidance:cfg"), "paper": paper.get("guidance:cfg")}}
    return {GUIDANCE: out}


def guidance_draw(n: Mapping, path: Path) -> None:
    d = n[GUIDANCE]
    fig, axes = _figure(11, 3.6, cols=2)
    for ax, metric, label in zip(axes, ("FID", "R_precision_top3"), ("FID", "R@3")):
        for i, (weak, c) in enumerate(sorted(d[metric]["ours"].items())):
            c = np.array(c, dtype=float)
            seeds = int(c[:, 3].min())
            ax.errorbar(c[:, 0], c[:, 1], c[:, 2], marker="o", capsize=2, color=f"C{i}",
                        label=f"ours, {WEAK.get(weak, weak)}, {seeds} seed{'s' if seeds > 1 else ''}")
        cfg = d[metric]["cfg"]["ours"]
        if cfg:
            ax.axhline(cfg[0], c="k", ls="--", lw=1, label="ours, CFG")
        ax.set_title(f"auto-guidance: {label} over ω\n(lite grid; mean over training seeds, 95% interval)", fontsize=10)
        ax.set_xlabel("ω")
        if metric == "R_precision_top3":
            for i, (weak, c) in enumerate(sorted(d[metric]["paper"].items())):
                c = np.array(c, dtype=float)
                ax.plot(c[:, 0], c[:, 1], "s:", color="#999999", ms=3, lw=1, label="paper" if i == 0 else None)
        ax.legend(fontsize=7)
    paper_fid = {f"{w}{c[0]}": c[1:] for w, cs in d["FID"]["paper"].items() for c in cs}
    axes[0].text(0.99, 0.02, f"the paper's FID: {_span(paper_fid)}, off this scale", transform=axes[0].transAxes,
                 ha="right", fontsize=7, color="#555555")
    _save(fig, path)


LAMBDA = "figures/table_lambda_dash.json"


def sweeps_numbers(root: Path) -> dict:
    g = guidance_numbers(root)[GUIDANCE]
    lam, fus = _json(root, LAMBDA), _json(root, FUSION)
    lam_rows = {m: {s: {k: v for k, v in _table_rows(lam, s, m).items() if k.startswith("lambda_dash:")}
                    for s in ("ours", "paper")} for m in ("FID", "R_precision_top3")}
    fus_rows = {m: {k: v for k, v in _table_rows(fus, "ours", m).items() if k.startswith("fusion:")}
                for m in ("FID", "R_precision_top3")}
    return {GUIDANCE: {m: {"ours": g[m]["ours"], "cfg": g[m]["cfg"]["ours"]} for m in g},
            LAMBDA: lam_rows, FUSION: fus_rows}


def sweeps_draw(n: Mapping, path: Path) -> None:
    fig, axes = _figure(15, 7, cols=3, rows=2)
    for row, (metric, label) in enumerate((("FID", "FID"), ("R_precision_top3", "R@3"))):
        ax = axes[3 * row]
        for i, (weak, c) in enumerate(sorted(n[GUIDANCE][metric]["ours"].items())):
            c = np.array(c, dtype=float)
            ax.errorbar(c[:, 0], c[:, 1], c[:, 2], marker="o", capsize=2, color=f"C{i}", label=WEAK.get(weak, weak))
        if n[GUIDANCE][metric]["cfg"]:
            ax.axhline(n[GUIDANCE][metric]["cfg"][0], c="k", ls="--", lw=1, label="CFG")
        ax.set(title=f"auto-guidance: {label} (ours)", xlabel="ω")
        ax.legend(fontsize=7)
        ax = axes[3 * row + 1]
        ours = n[LAMBDA][metric]["ours"]
        lams = sorted(ours, key=lambda k: float(k.split(":")[1]))
        ax.errorbar([float(k.split(":")[1]) for k in lams], [ours[k][0] for k in lams], [ours[k][1] for k in lams],
                    marker="o", capsize=2, label="ours")
        for k in lams:
            ax.annotate(f"{ours[k][2]}", (float(k.split(":")[1]), ours[k][0]), textcoords="offset points",
                        xytext=(5, 3), fontsize=7, color="C0")
        paper = n[LAMBDA][metric]["paper"]
        plams = sorted(paper, key=lambda k: float(k.split(":")[1]))
        ax2 = ax.twinx()
        ax2.plot([float(k.split(":")[1]) for k in plams], [paper[k][0] for k in plams], "s:", color="#999999",
                 label="paper (right axis)")
        ax.set(xscale="log", title=f"λ_DASH: {label} (ours: number of seeds beside each point)", xlabel="λ_DASH")
        ax.legend(loc="upper left", fontsize=7)
        ax2.legend(loc="upper right", fontsize=7)
        ax = axes[3 * row + 2]
        fus = n[FUSION][metric]
        keys = sorted(fus)
        ax.barh(range(len(keys)), [fus[k][0] for k in keys], xerr=[fus[k][1] for k in keys], capsize=2,
                color=["#c44e52" if k == "fusion:duet" else "#4c72b0" for k in keys])
        ax.set_yticks(range(len(keys)), [f"{k.split(':', 1)[1]} ({fus[k][2]})" for k in keys], fontsize=8)
        ax.set(title=f"fusions: {label} (ours; seeds in brackets)")
    _save(fig, path)


# ---- 08: the loss curves of the lite run ------------------------------------------------------------------------
CURVES = "results/lite/runs/curves"
LOSS_RUNS = ("baseline", "fusion__duet", "ours_filtered")


def loss_numbers(root: Path) -> dict:
    out = {f"{CURVES}/vae.csv": {"rec": _curve(root, f"{CURVES}/vae.csv", "rec")}}
    for run in LOSS_RUNS:
        rel = f"{CURVES}/{run}.csv"
        out[rel] = {"mld": _curve(root, rel, "mld")}
    ev = _json(root, f"{CURVES}/evaluator.json")
    stages = {}
    for stage, key in (("movement", "loss_rec"), ("contrastive", "loss")):
        y = np.array([h[key] for h in ev if h["stage"] == stage])
        edges = np.linspace(0, len(y), min(80, len(y)) + 1).astype(int)
        stages[stage] = [[int(a), float(y[a:b].mean())] for a, b in zip(edges[:-1], edges[1:]) if b > a]
    out[f"{CURVES}/evaluator.json"] = stages
    return out


def loss_draw(n: Mapping, path: Path) -> None:
    fig, axes = _figure(14, 3.4, cols=3)
    c = np.array(n[f"{CURVES}/vae.csv"]["rec"])
    axes[0].plot(c[:, 0], c[:, 1])
    axes[0].set(title="VAE: reconstruction loss", xlabel="step", yscale="log")
    for stage, c in n[f"{CURVES}/evaluator.json"].items():
        c = np.array(c)
        axes[1].plot(c[:, 0], c[:, 1], label=stage)
    axes[1].set(title="T2M evaluator: its two stages", xlabel="step within the stage", yscale="log")
    axes[1].legend(fontsize=8)
    for run in LOSS_RUNS:
        c = np.array(n[f"{CURVES}/{run}.csv"]["mld"])
        axes[2].plot(c[:, 0], c[:, 1], label=run.replace("__", ":"))
    axes[2].set(title="denoisers: the denoising loss (Eq. 14)", xlabel="step", yscale="log")
    axes[2].legend(fontsize=8)
    _save(fig, path)


# ---- 09: the quality ladder -------------------------------------------------------------------------------------------
QUALITY = "results/lite/quality.json"
LADDER = {"real": "real motions", "vae_reconstruction": "VAE reconstruction",
          "baseline[x0, 12000 steps]_text_only": "baseline, text", "ours_filtered_text_only": "ours (grid), text"}


def quality_numbers(root: Path) -> dict:
    rows = _json(root, QUALITY)["rows"]
    return {QUALITY: {k: {m: rows[k][m] for m in ("r3", "r3_ci", "fid", "fid_ci", "attribute_accuracy",
                                                  "attribute_accuracy_ci")} for k in LADDER if k in rows}}


def quality_draw(n: Mapping, path: Path) -> None:
    d = n[QUALITY]
    fig, axes = _figure(12, 3.0, cols=3)
    labels = [LADDER[k] for k in d]
    for ax, (m, title) in zip(axes, (("r3", "R-precision@3 (higher is better)"), ("fid", "FID (lower is better)"),
                                     ("attribute_accuracy", "attribute accuracy (higher is better)"))):
        ax.barh(labels, [d[k][m] for k in d], xerr=[d[k][m + "_ci"] for k in d], capsize=2,
                color=["#55a868", "#8172b2", "#4c72b0", "#c44e52"][:len(d)])
        ax.invert_yaxis()
        ax.set_title(title, fontsize=10)
        ax.tick_params(axis="y", labelsize=8)
    _save(fig, path)


# ---- 10: the headline verdicts ---------------------------------------------------------------------------------------
HEADLINE = "figures/headline.json"
VERDICT_COLOUR = {"reproduced": "#55a868", "not reproduced": "#c44e52", "inconclusive": "#999999"}


def headline_numbers(root: Path) -> dict:
    h = _json(root, HEADLINE)
    out = {}
    for c in h["claims"]:
        p = c.get("primary")
        if not p or not p.get("diff"):
            continue
        d = p["diff"]
        out[c["tag"]] = {"claim": c["claim"], "verdict": c["verdict"], "holm": c["holm_verdict"],
                         "paper": c["paper_verdict"], "a": p["a"], "b": p["b"], "metric": p["metric"],
                         "diff": [d["mean"], d["low"], d["high"]], "counts": c["counts"]}
    return {HEADLINE: out}


def headline_draw(n: Mapping, path: Path) -> None:
    d = n[HEADLINE]
    fig, (ax,) = _figure(11, 0.7 * len(d) + 1.8)
    tags = list(d)
    for i, t in enumerate(tags):
        m, lo, hi = d[t]["diff"]
        ax.errorbar([m], [i], xerr=[[m - lo], [hi - m]], fmt="o", color=VERDICT_COLOUR.get(d[t]["verdict"], "k"),
                    capsize=4)
        c = d[t]["counts"]
        ax.annotate(f"{d[t]['verdict']} ({c['reproduced']} / {c['not reproduced']} / {c['inconclusive']})",
                    (1.01, i), xycoords=("axes fraction", "data"), va="center", fontsize=7)
    ax.axvline(0, c="k", lw=1)
    ax.set_yticks(range(len(tags)), [f"({t}) {d[t]['claim']}\n{d[t]['metric']} {d[t]['a']} − {d[t]['b']}"
                                     for t in tags], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("the main comparison's difference, 95% interval over training seeds (FID: below 0 is better)",
                  fontsize=8)
    ax.set_title("the paper's headline claims on the lite grid; right: the verdict over all of a claim's comparisons\n"
                 "(reproduced / reversed / inconclusive comparisons)", fontsize=9)
    _save(fig, path)


# ---- the unseen-appearance study ---------------------------------------------------------------------------------------
UNSEEN = "results/lite/unseen_appearance.json"


def unseen_numbers(root: Path) -> dict:
    u = _json(root, UNSEEN)
    return {UNSEEN: {"clips": u["clips"], "rows": {k: {m: r[m] for m in ("r3", "attribute_accuracy",
                                                                          "attribute_accuracy_ci")}
                                                    for k, r in u["rows"].items()}}}


def unseen_draw(n: Mapping, path: Path) -> None:
    d = n[UNSEEN]
    fig, (ax,) = _figure(8, 3.2)
    keys = list(d["rows"])
    x = np.arange(len(keys))
    ax.bar(x - 0.2, [d["rows"][k]["r3"] for k in keys], 0.4, label="motion R@3 among 32")
    ax.bar(x + 0.2, [d["rows"][k]["attribute_accuracy"] for k in keys], 0.4,
           yerr=[d["rows"][k]["attribute_accuracy_ci"] for k in keys], capsize=2, label="attribute accuracy")
    ax.set_xticks(x, [k.replace("_", " ") for k in keys])
    ax.set(ylim=(0, 1), title=f"the shipped model on {d['clips']} test clips, by the video it is given")
    ax.legend(fontsize=8)
    _save(fig, path)


# ---- the registry -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KeyFigure:
    name: str                                    # file in figures/
    notebook: str | None                         # the notebook it is the key figure of (None: projected only)
    title: str
    numbers: Callable[[Path], dict] | None = None     # root -> {source: numbers}; None: made elsewhere
    draw: Callable[[Mapping, Path], None] | None = None
    made_by: str = "motionduet-lite figures"
    fallback: str | None = None                  # shown while a figure made elsewhere is missing

    @property
    def sidecar(self) -> str:
        return f"{FIGURES}/{Path(self.name).stem}.figure.json"


KEY_FIGURES: list[KeyFigure] = [
    KeyFigure("gallery.gif", "00_quickstart", "twelve prompts generated by the shipped models",
              made_by="motionduet-lite study gallery", fallback="00_keyframes.png"),
    KeyFigure("01_feature_groups.png", "01_motion_data", "HumanML3D's 263 features in seven groups, on its example clip",
              features_numbers, features_draw),
    KeyFigure("02_appearances.png", "02_render_skinned_videos", "the skinned body in sampled and held-out appearances",
              made_by="notebook 02", fallback="render_four_cameras.png"),
    KeyFigure("clean_study_grades.png", "03_cleaning_geometry", "what each cleaning rule sees of a graded anomaly",
              cleaning_numbers, cleaning_draw),
    KeyFigure("04_probe.png", "04_video_encoder", "how much motion the video features hold (linear probes)",
              probe_numbers, probe_draw),
    KeyFigure("05_fusions.png", "05_duet", "the fusion ablation (Tab. 2), ours beside the paper's",
              fusion_numbers, fusion_draw),
    KeyFigure("09_dash_share.png", "06_dash", "how much of the training loss DASH takes, by λ",
              dash_share_numbers, dash_share_draw),
    KeyFigure("07_guidance.png", "07_auto_guidance", "auto-guidance over ω for each weak model, and CFG (Tab. 5)",
              guidance_numbers, guidance_draw),
    KeyFigure("08_loss_curves.png", "08_training", "the loss curves of the lite run", loss_numbers, loss_draw),
    KeyFigure("09_quality_ladder.png", "09_metrics", "the quality ladder: real, the VAE's ceiling, the models",
              quality_numbers, quality_draw),
    KeyFigure("10_headline.png", "10_tables", "the headline claims' verdicts with their intervals",
              headline_numbers, headline_draw),
    KeyFigure("09_sweeps.png", None, "the guidance, λ_DASH and fusion sweeps of the lite grid",
              sweeps_numbers, sweeps_draw),
    KeyFigure("unseen_appearance.png", None, "motion from videos of an unseen appearance",
              unseen_numbers, unseen_draw),
]


def by_name(name: str) -> KeyFigure:
    for f in KEY_FIGURES:
        if f.name == name or Path(f.name).stem == name:
            return f
    raise ValueError(f"no key figure {name!r}; expected one of {', '.join(f.name for f in KEY_FIGURES)}")


def shown(fig: KeyFigure, root: Path | None = None) -> str:
    """The file the course table shows: the figure, or its fallback while a figure made elsewhere is missing."""
    root = paths.REPO_ROOT if root is None else Path(root)
    if fig.fallback and not (root / FIGURES / fig.name).is_file():
        return fig.fallback
    return fig.name


# ---- make and check --------------------------------------------------------------------------------------------------
def make(fig: KeyFigure, root: Path | None = None) -> Path | None:
    """Draw one figure from its sources and write it with its sidecar; None for a figure made elsewhere."""
    if fig.numbers is None:
        return None
    root = paths.REPO_ROOT if root is None else Path(root)
    numbers = _clean(fig.numbers(root))
    png = root / FIGURES / fig.name
    fig.draw(numbers, png)
    side = {"figure": f"{FIGURES}/{fig.name}", "title": fig.title, "made_by": fig.made_by, "notebook": fig.notebook,
            "png_sha256": _sha256(png),
            "sources": {src: {"sha256": _sha256(root / src), "numbers": nums} for src, nums in numbers.items()}}
    mio.atomic_write_text(root / fig.sidecar, json.dumps(side, indent=1, ensure_ascii=False) + "\n")
    return png


def make_all(root: Path | None = None) -> list[Path]:
    return [p for p in (make(f, root) for f in KEY_FIGURES) if p is not None]


def check_one(fig: KeyFigure, root: Path | None = None) -> str | None:
    """None when `fig` matches its committed sources, else one line naming the figure and the source."""
    root = paths.REPO_ROOT if root is None else Path(root)
    where = f"{FIGURES}/{fig.name}"
    if fig.numbers is None:
        if (root / FIGURES / fig.name).is_file() or (fig.fallback and (root / FIGURES / fig.fallback).is_file()):
            return None
        return f"{where}: missing (made by {fig.made_by})"
    if not (root / fig.sidecar).is_file():
        return f"{where}: no sidecar {fig.sidecar}; run `motionduet-lite figures`"
    side = json.loads((root / fig.sidecar).read_text())
    try:
        now = _clean(fig.numbers(root))
    except (FileNotFoundError, KeyError, ValueError) as e:
        return f"{where}: cannot read its sources ({e})"
    now = json.loads(json.dumps(now))
    for src in sorted(set(now) | set(side["sources"])):
        if src not in side["sources"] or src not in now or side["sources"][src]["numbers"] != now[src]:
            return f"{where}: its numbers from {src} changed; run `motionduet-lite figures`"
    if not (root / FIGURES / fig.name).is_file() or _sha256(root / FIGURES / fig.name) != side["png_sha256"]:
        return f"{where}: the PNG is not the one {fig.sidecar} records; run `motionduet-lite figures`"
    return None


def check(root: Path | None = None) -> list[str]:
    return [line for line in (check_one(f, root) for f in KEY_FIGURES) if line]


# ---- the course table and the figure index -------------------------------------------------------------------------
@dataclass(frozen=True)
class Lesson:
    notebook: str
    idea: str
    paper: str


COURSE: list[Lesson] = [
    Lesson("00_quickstart", "text → motion from the shipped weights", "–"),
    Lesson("01_motion_data", "HumanML3D's 263 features; the embedded generator", "App. E"),
    Lesson("02_render_skinned_videos", "skinned four-camera videos of the motions", "App. E.2"),
    Lesson("03_cleaning_geometry", "the cleaning rules and what they can see", "App. C, E.3"),
    Lesson("04_video_encoder", "a VideoMAE-style encoder: pretrain, fine-tune, distil", "Sec. 3.1.1, Tab. 4"),
    Lesson("05_duet", "DUET fuses the text and video streams", "Sec. 3.2, Tab. 2"),
    Lesson("06_dash", "DASH aligns hidden states with video statistics", "Sec. 3.4"),
    Lesson("07_auto_guidance", "auto-guidance against classifier-free guidance", "Sec. 3.3, Tab. 5"),
    Lesson("08_training", "the training stages, loss curves, resuming", "Sec. 4"),
    Lesson("09_metrics", "the T2M metrics and their intervals", "App. A"),
    Lesson("10_tables", "every table regenerated; the verdicts", "Sec. 4, App. D"),
]


def read_times(path) -> dict[str, dict]:
    """{notebook path: row} of a notebook_times.tsv (comment lines start with #; TIMES_COLUMNS, tab-separated)."""
    path = Path(path)
    if not path.is_file():
        return {}
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines:
        return {}
    header = lines[0].split("\t")
    if tuple(header[:len(TIMES_COLUMNS)]) != TIMES_COLUMNS:
        raise ValueError(f"{path}: expected a tab-separated header {' '.join(TIMES_COLUMNS)}, got {' '.join(header)}")
    out = {}
    for k, ln in enumerate(lines[1:], 2):
        cells = ln.split("\t")
        if len(cells) < len(TIMES_COLUMNS):
            raise ValueError(f"{path}: row {k} has {len(cells)} columns, expected {len(TIMES_COLUMNS)}")
        row = dict(zip(header, cells))
        try:
            row["wall_s"] = float(row["wall_s"])
        except ValueError:
            raise ValueError(f"{path}: row {k}: wall_s {row['wall_s']!r} is not a number of seconds") from None
        out[row["path"]] = row
    return out


def minutes(times: Mapping[str, dict], notebook: str) -> str:
    row = times.get(f"notebooks/{notebook}.ipynb")
    return "–" if row is None else f"{row['wall_s'] / 60:.1f}"


PLANS: dict[str, list[tuple[str, int]]] = {      # (notebook, minutes of the session it gets)
    "A · the method, text to motion": [("00_quickstart", 10), ("05_duet", 20), ("06_dash", 20),
                                        ("07_auto_guidance", 20), ("10_tables", 15)],
    "B · the data, to a verdict": [("01_motion_data", 15), ("02_render_skinned_videos", 15),
                                   ("03_cleaning_geometry", 20), ("04_video_encoder", 15), ("09_metrics", 20)],
}
SESSION_MIN = 90


def minutes_block(times: Mapping[str, dict]) -> str:
    """docs/teaching.md's two 90-minute plans: each notebook's session minutes beside its measured run time."""
    lines = []
    for name, plan in PLANS.items():
        used = sum(m for _, m in plan)
        run = [times.get(f"notebooks/{nb}.ipynb") for nb, _ in plan]
        measured = sum(r["wall_s"] for r in run if r) / 60
        lines += [f"**Plan {name}** ({used} min of notebooks, {SESSION_MIN - used} min to open and close)", "",
                  "| notebook | session minutes | runs in (smoke, measured) |", "|---|---|---|"]
        lines += [f"| [{nb}](../notebooks/{nb}.ipynb) | {m} | {minutes(times, nb)} |" for nb, m in plan]
        missing = sum(r is None for r in run)
        if missing == len(run):
            said = "Its notebooks' run times are not measured yet (–)."
        elif missing:
            said = f"Its measured notebooks run in {measured:.1f} min in all; {missing} not measured yet (–)."
        else:
            said = f"Its notebooks run in {measured:.1f} min in all, of the {used} min they get."
        lines += ["", said, ""]
    return "\n".join(lines)


def course_block(times: Mapping[str, dict], root: Path | None = None, width: int = 150) -> str:
    """The README's course table: one row per notebook, its idea, paper section, smoke minutes and key figure."""
    figs = {f.notebook: f for f in KEY_FIGURES if f.notebook}
    lines = ["| notebook | the idea | paper | min | key figure |", "|---|---|---|---|---|"]
    for les in COURSE:
        fig = figs[les.notebook]
        img = f"{FIGURES}/{shown(fig, root)}"
        lines.append(f"| [{les.notebook}](notebooks/{les.notebook}.ipynb) | {les.idea} | {les.paper} | "
                     f"{minutes(times, les.notebook)} | <img src=\"{img}\" width=\"{width}\"> |")
    return "\n".join(lines) + "\n"


def figures_block(root: Path | None = None) -> str:
    """The tutor's index of the figures to project (docs/teaching.md)."""
    lines = ["| figure | notebook | what it shows | made by |", "|---|---|---|---|"]
    for f in KEY_FIGURES:
        by = f"`{f.made_by}`" if f.made_by.startswith("motionduet-lite") else f.made_by
        lines.append(f"| [`{shown(f, root)}`](../{FIGURES}/{shown(f, root)}) | {f.notebook or '–'} | {f.title} | {by} |")
    return "\n".join(lines) + "\n"


STAGES_LOG = "results/lite/reproduce/stages.json"
SHARD_LOGS = "results/lite/shards"            # stages-shard-<i>-of-<n>.json of a grid run in shards, then merged
STAGE_WHAT = {
    "data": "procedural motions in HumanML3D's format",
    "render": "the skinned body from four cameras, headless pyvista",
    "clean": "the cleaning rules on three landmark sources",
    "encoders": "the video encoders (pretrain, fine-tune, distil), their features and probes",
    "vae": "the MLD motion VAE",
    "evaluator": "the T2M evaluator (movement autoencoder, then contrastive)",
    "denoisers": "the grid's denoisers, each evaluated with the T2M protocol",
    "extras": "parameter counts, inference time",
    "tables": "every paper table and the claims' verdicts into `figures/`",
    "release": "the grid's seed-0 `ours_filtered` and `baseline` exported as `weights/lite/`",
}


def duration(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 60 else f"{seconds:.1f} s"


def _logged_runs(entry: Mapping) -> list[str]:
    for o in entry.get("overrides", []):
        if o.startswith("exp.runs="):
            return [r for r in o[len("exp.runs="):].split(",") if r]
    return []


def shard_logs(root: Path, log: Mapping) -> dict[str, dict]:
    """{file name: its denoisers entry} of the shard logs a merged stage log's grid came from: when the log's
    denoisers stage merged shards (reproduce --merge), the grid was trained by `reproduce --shard i/n`, each shard's
    log in SHARD_LOGS; they must hold as many shards as the merge read and the same config hash."""
    den = log.get("denoisers", {})
    if not den.get("merge"):
        return {}
    found = {}
    for f in sorted((root / SHARD_LOGS).glob("stages-shard-*-of-*.json")):
        entry = json.loads(f.read_text()).get("denoisers")
        if entry is not None:
            found[f.name] = entry
    want = den.get("summary", {}).get("shards")
    if want is not None and len(found) != want:
        raise ValueError(f"{SHARD_LOGS}: {len(found)} shard logs with a denoisers stage, but {STAGES_LOG}'s merge "
                         f"read {want} shards")
    other = sorted(n for n, e in found.items() if e.get("config") != den.get("config"))
    if other:
        raise ValueError(f"{SHARD_LOGS}/{other[0]}: config {found[other[0]].get('config')} is not the merged "
                         f"run's {den.get('config')}")
    return found


def main_job(root: Path | None = None) -> dict:
    """The committed stage log's total and the lite grid's size (repro/runs.py `grid` on the lite profile). A log
    whose grid was trained in shards counts each shard's denoisers stage (`shards`, `grid_s`) with the merge."""
    root = paths.REPO_ROOT if root is None else Path(root)
    log = _json(root, STAGES_LOG)
    grid = grid_runs.grid(config.load("lite"))
    logged = _logged_runs(log.get("denoisers", {}))
    shards = shard_logs(root, log)
    grid_s = sum(e["seconds"] for e in shards.values())
    return {"log": log, "total_s": sum(e["seconds"] for e in log.values()) + grid_s, "shards": shards,
            "grid_s": grid_s, "grid": len(grid), "grid_sweeps": sum(r.name.startswith("sweep:") for r in grid),
            "grid_replicas": sum("@seed" in r.name for r in grid),
            "logged": logged, "logged_sweeps": sum(r.startswith("sweep:") for r in logged)}


def _machines(m: Mapping) -> set:
    entries = [*m["log"].values(), *m["shards"].values()]
    return {(e["machine"].get("cpu"), e["machine"].get("cores")) for e in entries if "machine" in e}


def _shards_phrase(m: Mapping) -> str:
    times = " + ".join(f"{e['seconds'] / 60:.0f}" for e in m["shards"].values())
    return f"its grid in {len(m['shards'])} shards run one after another, {times} min"


def main_job_sentence(root: Path | None = None) -> str:
    """The README's one sentence on what the main job costs, from the committed stage log."""
    m = main_job(root)
    machines = _machines(m)
    on = (", on " + "; ".join(f"{cpu}, {cores} cores" for cpu, cores in sorted(machines, key=str)) if machines
          else "; that run's log names no machine")
    sharded = f" ({_shards_phrase(m)})" if m["shards"] else ""
    return (f"The committed stage log of the last lite run (`{STAGES_LOG}`) adds up to "
            f"{m['total_s'] / 60:.0f} min{on}{sharded}.\n")


def stages_block(root: Path | None = None) -> str:
    """docs/reproduce.md's stage table: each stage's time in the committed stage log, and the grid's size."""
    root = paths.REPO_ROOT if root is None else Path(root)
    m = main_job(root)
    vae = _json(root, "weights/lite/vae/config.json")
    enc = _json(root, "weights/lite/encoders/shipped.json")["seconds"]
    retrain = {"vae": f"; `--retrain vae`: {vae['train_seconds']:,.0f} s of training (`weights/lite/vae/config.json`)",
               "encoders": f"; `--retrain encoders`: {sum(enc.values()):,.0f} s of training "
                           f"(`weights/lite/encoders/shipped.json`)"}
    lines = ["| stage | what | time in the committed log |", "|---|---|---|"]
    if m["shards"]:
        each = ", ".join(duration(e["seconds"]) for e in m["shards"].values())
        retrain["denoisers"] = (f" (the merge; the {len(m['shards'])} shards' own denoisers stages: {each}, "
                                f"`{SHARD_LOGS}/stages-shard-*.json`)")
    for stage, entry in m["log"].items():
        lines.append(f"| `{stage}` | {STAGE_WHAT.get(stage, '')} | {duration(entry['seconds'])}"
                     f"{retrain.get(stage, '')} |")
    sharded = (f", counting the shards' denoisers stages ({_shards_phrase(m)}; the stages before the grid, which "
               f"each shard also ran from its cache, are not counted twice)" if m["shards"] else "")
    lines += ["", f"That is {m['total_s'] / 60:.0f} min in all (`{STAGES_LOG}`{sharded}). "
              + (f"Its denoisers stage ran {len(m['logged'])} runs of the grid, {m['logged_sweeps']} of them "
                 f"guidance sweeps that sample another run's weights (`exp.runs` in the log). " if m["logged"] else "")
              + (f"Its shards ran {m['log']['denoisers'].get('summary', {}).get('runs', '?')} runs of the grid. "
                 if m["shards"] else "")
              + f"The lite profile's own grid has {m['grid']} runs: {m['grid_replicas']} training-seed replicas "
              f"and {m['grid_sweeps']} guidance sweeps among them (`repro/runs.py` `grid`)."]
    return "\n".join(lines) + "\n"


def quickstart_block(times: Mapping[str, dict]) -> str:
    """The README's sentence on what notebook 00 shows and how long it runs (results/notebook_times.tsv)."""
    m = minutes(times, "00_quickstart")
    took = (f"One headless run of it took {m} min in the smoke profile (`{TIMES}`)." if m != "–" else
            f"Its run time is not measured yet (`{TIMES}` has no row for it).")
    return ("Notebook 00 loads the shipped full model (`weights/lite/ours_filtered`), generates motions from text\n"
            "prompts on the CPU and shows them as stick figures, on the skinned body and as an HTML page; nothing is\n"
            "trained. " + took + "\n")


def objectives(notebook: Path) -> list[str]:
    """The numbered points of a notebook's "What you will learn" cell, each joined onto one line."""
    nb = json.loads(Path(notebook).read_text())
    for cell in nb["cells"]:
        text = "".join(cell["source"]) if cell["cell_type"] == "markdown" else ""
        if "What you will learn" not in text:
            continue
        points, started = [], False
        for line in text.split("What you will learn", 1)[1].splitlines()[1:]:
            head = line.strip().split(" ", 1)
            if head[0][:-1].isdigit() and head[0].endswith(".") and len(head) == 2:
                points.append(head[1].strip())
                started = True
            elif started and line.startswith("   ") and line.strip():
                points[-1] += " " + line.strip()
            elif started:
                break
        return points
    return []


def objectives_block(root: Path | None = None) -> str:
    """docs/teaching.md's objectives: each notebook's "What you will learn" points."""
    root = paths.REPO_ROOT if root is None else Path(root)
    lines = []
    for les in COURSE:
        path = root / "notebooks" / f"{les.notebook}.ipynb"
        points = objectives(path) if path.is_file() else []
        lines.append(f"**[{les.notebook}](../notebooks/{les.notebook}.ipynb)**: {les.idea} ({les.paper})")
        lines += [""] + [f"{k}. {p}" for k, p in enumerate(points, 1)] if points else ["", "(no objectives cell yet)"]
        lines.append("")
    return "\n".join(lines)


WARMUP = "results/smoke_warmup.json"


def warm_block(root: Path | None = None) -> str:
    """docs/teaching.md's sentence on warming the smoke cache, from the committed measurement."""
    root = paths.REPO_ROOT if root is None else Path(root)
    if not (root / WARMUP).is_file():
        return "Warm it with `.venv/bin/motionduet-lite reproduce --profile smoke` (its time is not measured yet).\n"
    w = _json(root, WARMUP)
    return (f"`{w['command']}` builds the smoke data, renders, cleaning, encoders, VAE, evaluator and the tiny "
            f"grid: from an empty cache it took {w['wall_s'] / 60:.1f} min of wall time and "
            f"{(w['user_s'] + w['sys_s']) / 60:.1f} CPU-minutes ({w['machine']}; `{WARMUP}`). The tiny models of "
            f"notebooks 05–07 are trained by those notebooks the first time they run; run the plan's notebooks "
            f"once before the session (`.venv/bin/python -m pytest -q --nbmake notebooks/05_duet.ipynb ...`) and "
            f"the \"runs in\" minutes above hold.\n")


def blocks(root: Path | None = None) -> dict[str, dict[str, str]]:
    """{file: {block name: text}} of the generated blocks `motionduet-lite figures` writes."""
    root = paths.REPO_ROOT if root is None else Path(root)
    times = read_times(root / TIMES)
    return {"README.md": {"quickstart": quickstart_block(times), "course": course_block(times, root),
                          "main_job": main_job_sentence(root)},
            "docs/reproduce.md": {"stages": stages_block(root)},
            "docs/teaching.md": {"objectives": objectives_block(root), "minutes": minutes_block(times),
                                 "warm": warm_block(root), "figures": figures_block(root)}}


def stale(root: Path | None = None) -> list[str]:
    root = paths.REPO_ROOT if root is None else Path(root)
    return [f"{doc}: the generated block {name} is stale; run `motionduet-lite figures`"
            for doc, bl in blocks(root).items() for name in report.stale_blocks(root / doc, bl)]


# ---- CLI: motionduet-lite figures -------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Draw each notebook's key figure from the committed results into figures/ (with a sidecar "
                          "of its numbers and sources), and the README's course table; --check only compares.")
    parser.add_argument("--check", action="store_true",
                        help="recompute every figure's numbers from its sources; exit 1 naming the first stale one")
    parser.add_argument("names", nargs="*", help="only these figures (file names or stems; default: all)")


def run(args) -> int:
    figs = [by_name(n) for n in args.names] if args.names else KEY_FIGURES
    if args.check:
        bad = [line for line in (check_one(f) for f in figs) if line]
        if not args.names:
            bad += stale()
        for line in bad:
            print(line)
        if not bad:
            print(f"figures: {len(figs)} key figures match their committed sources")
        return 1 if bad else 0
    for f in figs:
        png = make(f)
        print(f"  {f.name}: " + (f"{png.relative_to(paths.REPO_ROOT)}" if png else f"made by {f.made_by}"))
    for doc, bl in blocks().items():
        if (paths.REPO_ROOT / doc).is_file():
            report.update_readme(paths.REPO_ROOT / doc, bl)
    return 0
