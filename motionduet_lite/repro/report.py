"""Generated prose: the README's claims summary and the protocol-differences table, from results and config.

    blocks = readme_blocks(load_results("results/lite/runs/results"))   # {"claims": md, "protocol": md}
    update_readme("README.md", blocks)      # rewrites the text between <!-- generated:NAME --> markers
    stale_blocks("README.md", blocks)       # [] when the README is current (tests/test_readme_numbers.py)

Every number in these blocks comes from the results (through repro/claims.py and eval/stats.py) or from the
config profiles; the tables stage writes them to figures/ and, for the lite profile, into the README.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import config
from .. import io as mio
from ..eval import stats
from . import claims as C
from .keys import ResultKey
from .paper import lambda_key
from .results import Result

PROFILES = ("paper", "lite", "smoke")


# ---- protocol differences -------------------------------------------------------------------------------------
def _word_vectors(cfg) -> str:
    if cfg.eval.word_dim == 300:
        return "GloVe 300-d (T2M's)"
    return f"MiniLM input-token embeddings ({cfg.eval.word_dim}-d)"


def _text_encoder(cfg) -> str:
    return {"clip": "CLIP ViT-L/14 text tower", "minilm": "all-MiniLM-L6-v2 (384-d)",
            "hash": "hashed random word vectors (tests only)"}.get(cfg.text.name, cfg.text.name) + \
        f", {cfg.text.max_tokens} tokens"


def protocol_rows(profiles=PROFILES) -> list[tuple[str, list[str]]]:
    """(what, [value per profile]) for every setting in which the runs' evaluation differs."""
    cfgs = [config.load(p) for p in profiles]

    def row(label, f):
        return label, [f(c) for c in cfgs]
    return [
        row("sampling replications (protocol)", lambda c: str(c.eval.replications)),
        row("extra training seeds (runs replicated)", lambda c: f"{', '.join(map(str, c.exp.seeds))} "
            f"({', '.join(c.exp.seed_runs)})" if c.exp.seeds else "none"),
        row("test set", lambda c: "all test items" if c.exp.test_items == 0
            else f"fixed subset of {c.exp.test_items} items"),
        row("DDIM steps at evaluation", lambda c: str(c.exp.sample_steps)),
        row("evaluator widths (text / motion / movement / latent / embedding)",
            lambda c: " / ".join(str(x) for x in (c.eval.text_hidden, c.eval.motion_hidden, c.eval.movement_hidden,
                                                  c.eval.movement_latent, c.eval.embed_dim))),
        row("evaluator word vectors", _word_vectors),
        row("text encoder (conditioning)", _text_encoder),
        row("R-precision batch; Diversity pairs", lambda c: f"{c.eval.r_precision_batch}; {c.eval.diversity_pairs}"),
        row("MultiModality texts × generations × pairs",
            lambda c: f"{c.eval.mm_texts} × {c.eval.mm_repeats} × {c.eval.mm_pairs}"),
    ]


def protocol_table(profiles=PROFILES) -> str:
    """Markdown: the evaluation protocol of each profile side by side (`paper` = the paper's sizes)."""
    head = "| setting | " + " | ".join(f"`{p}` profile" for p in profiles) + " |"
    lines = [head, "|---|" + "---|" * len(profiles)]
    for label, vals in protocol_rows(profiles):
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    lines.append("")
    lines.append("The paper reports one trained model per row and prints T2M's ± (1.96 · population std / √n over "
                 "its 20 replications). Every profile here prints the Student-t 95% interval of the replications, "
                 "t(0.975, n-1) · s / √n (for n = 3 about 2.7 times wider than T2M's formula), and the claims use "
                 "the interval over training seeds where a row has several (`repro/claims.py`).")
    return "\n".join(lines) + "\n"


# ---- the claims summary -----------------------------------------------------------------------------------------
def seed_spread(results: Mapping[str, Result], metric: str = "FID") -> dict[str, dict]:
    """Per row with seed replicas: {row: {"n", "seed_sd", "sampling_half_min", "sampling_half_max"}}."""
    out = {}
    for key in sorted(k for k in results if not C.is_replica(k) and results[k].kind == "metrics"
                      and results[k].name == k):
        runs = C.seeds_of(results, key)
        if len(runs) < 2 or any(metric not in r.metrics for r in runs.values()):
            continue
        means = [r.metrics[metric][0] for r in runs.values()]
        halves = [r.metrics[metric][1] for r in runs.values()]
        iv = stats.t_interval(means)
        out[key] = {"n": len(runs), "mean": iv.mean, "seed_half": iv.half,
                    "seed_sd": float(np.std(means, ddof=1)),
                    "sampling_half_min": min(halves), "sampling_half_max": max(halves)}
    return out


def basis_kind(v: dict) -> str:
    """"seeds" (every comparison over seeds of both rows), "partly" (some row has one seed only), "single seed"."""
    bases = [c["basis"] for c in v.get("comparisons", []) if c["basis"] != "same run"]
    if not bases:
        return "none"
    if all(b.startswith(("paired over", "unpaired", "over ")) for b in bases):      # "over N seeds": a per-seed gap
        return "seeds"
    return "single seed" if all(b == "single seed" for b in bases) else "partly"


def claims_block(verdicts: list[dict], results: Mapping[str, Result]) -> str:
    h = C.headline(verdicts)
    rep = [v["claim"] for v in verdicts if v["verdict"] == C.REPRODUCED]
    kinds = [basis_kind(v) for v in verdicts]
    not_run = f", {h['not run']} not run" if h["not run"] else ""
    lines = [f"**{h[C.REPRODUCED]} of {h['claims']} claims reproduce**, {h[C.NOT_REPRODUCED]} do not and "
             f"{h[C.INCONCLUSIVE]} are inconclusive{not_run}. {kinds.count('seeds')} are judged on training seeds "
             f"of both rows, {kinds.count('partly')} partly (some rows have one seed: their own training spread is "
             f"not covered) and {kinds.count('single seed')} on one seed's sampling interval only "
             f"(`figures/claims.json`, `figures/tables.md`)."]
    if rep:
        lines.append("Reproduced: " + "; ".join(rep) + ".")
    paper_ok = sum(v["paper_verdict"] == C.REPRODUCED for v in verdicts)
    lines.append(f"The same rule on the paper's own printed numbers: {paper_ok} of {h['claims']} hold.")
    spread = seed_spread(results)
    if spread:
        sds = [s["seed_sd"] for s in spread.values()]
        halves = [x for s in spread.values() for x in (s["sampling_half_min"], s["sampling_half_max"])]
        lines.append(f"Retraining with other seeds moves FID with a standard deviation of {min(sds):.2f}–"
                     f"{max(sds):.2f} ({', '.join(f'`{k}`' for k in spread)}, {max(s['n'] for s in spread.values())}"
                     f" seeds each), against sampling intervals of ±{min(halves):.2f}–{max(halves):.2f} "
                     f"within one trained model.")
    lam = lambda_line(results)
    if lam:
        lines.append(lam)
    ctl = ("ours", "baseline_auto", "ours_text_only")
    if all(k in results and "FID" in results[k].metrics for k in ctl):
        video, text = C.compare(results, "ours", "baseline_auto", "FID"), \
            C.compare(results, "ours_text_only", "baseline_auto", "FID")
        lines.append(f"A control the paper does not print, the same auto-guidance for both (unfiltered): the "
                     f"video-trained model against the baseline, {video.text} ({video.basis}); the same model used "
                     f"with text only, {text.text} ({text.basis}).")
    return "\n".join(lines) + "\n"


def lambda_line(results: Mapping[str, Result]) -> str:
    """The λ_DASH sweep in one line: FID and R@3 of every λ row, over its seeds where it has several (λ = 0 is
    DUET without DASH, `fusion:duet`)."""
    lams = sorted({rk.value for k in results if (rk := ResultKey.parse(k)) and rk.family == "lambda_dash"
                   and not rk.seed})
    rows = ([(0.0, "fusion:duet")] if "fusion:duet" in results else []) + [(v, lambda_key(v)) for v in lams]
    if len(rows) < 3:
        return ""
    parts = []
    for v, key in rows:
        try:
            parts.append(f"λ {v:g}: FID {C._pm(results, key, 'FID')}, R@3 {C._pm(results, key, 'R_precision_top3')}")
        except C.Missing:
            continue
    return "The λ_DASH sweep (λ 0 is DUET without DASH; `figures/table_lambda_dash.md`): " + "; ".join(parts) + "."


def readme_blocks(results: Mapping[str, Result], verdicts: list[dict] | None = None) -> dict[str, str]:
    verdicts = C.evaluate_claims(results) if verdicts is None else verdicts
    return {"claims": claims_block(verdicts, results), "protocol": protocol_table()}


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- generated:{name} -->\n)(.*?)(<!-- /generated:{name} -->)", re.S)


def stale_blocks(readme, blocks: Mapping[str, str]) -> list[str]:
    """Names of blocks whose text in `readme` differs from `blocks` (or whose markers are missing)."""
    text = Path(readme).read_text()
    out = []
    for name, body in blocks.items():
        m = _pattern(name).search(text)
        if m is None or m[2] != body:
            out.append(name)
    return out


def update_readme(readme, blocks: Mapping[str, str]) -> list[str]:
    """Rewrite every generated block of `readme` that has markers; returns the names rewritten."""
    path = Path(readme)
    text = path.read_text()
    done = []
    for name, body in blocks.items():
        pat = _pattern(name)
        if pat.search(text):
            text = pat.sub(lambda m: m[1] + body + m[3], text)
            done.append(name)
    mio.atomic_write_text(path, text)
    return done


def write_blocks(out_dir, blocks: Mapping[str, str]) -> None:
    for name, body in blocks.items():
        mio.atomic_write_text(Path(out_dir) / f"readme_{name}.md", body)
