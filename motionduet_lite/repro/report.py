"""Generated prose: the headline claims (the README's short table, docs/findings.md's full one), the claims
summary and the protocol-differences table, from results and config.

    blocks = readme_blocks(load_results("results/lite/runs/results"), convergence=load_json(...convergence.json))
                                            # {"headline": md, "verdicts": md, "claims": md, "protocol": md}
    update_readme("README.md", blocks)      # rewrites the text between <!-- generated:NAME --> markers
    stale_blocks("README.md", blocks)       # [] when the README is current (tests/test_readme_numbers.py)

The headline block (`headline_block`) adds one sentence on DASH in the grid and in the convergence study
(`dash_reconcile`, `dash_sentence`: the same paired FID comparison from both committed sources); `headline_doc`
is figures/headline.md. Every number in these blocks comes from the results (through repro/claims.py and
eval/stats.py), the convergence study's JSON or the config profiles; the tables stage writes them to figures/
and, for the lite profile, between the markers of the README (verdicts) and docs/findings.md (the others).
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
from .keys import ResultKey, row_key, seed_rows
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


def _video_path(cfg) -> str:
    looks = {"fixed": "one look", "varied": "a look per clip"}.get(cfg.render.appearance, cfg.render.appearance)
    frames = {"rgb": "the frames (RGB)", "delta": "frame differences"}.get(cfg.video.frames, cfg.video.frames)
    tokens = {"tokens": "as they are", "centred": "centred over the clip"}.get(cfg.denoiser.video_input,
                                                                              cfg.denoiser.video_input)
    return f"{looks}{' + a held-out set' if cfg.render.held_out else ''}; {frames}; {tokens}"


def protocol_rows(profiles=PROFILES) -> list[tuple[str, list[str]]]:
    """(what, [value per profile]) for every setting in which the runs' evaluation differs."""
    cfgs = [config.load(p) for p in profiles]

    def row(label, f):
        return label, [f(c) for c in cfgs]
    return [
        row("sampling replications (protocol)", lambda c: str(c.eval.replications)),
        row("extra training seeds (runs replicated)", lambda c: f"{', '.join(map(str, c.exp.seeds))} "
            f"({', '.join(c.exp.seed_runs)})" if c.exp.seeds else
            ("none (one trained model per row, as the paper)" if c.profile == "paper" else "none")),
        row("test set", lambda c: "all test items" if c.exp.test_items == 0
            else f"fixed subset of {c.exp.test_items} items"),
        row("DDIM steps at evaluation", lambda c: str(c.exp.sample_steps)),
        row("evaluator widths (text / motion / movement / latent / embedding)",
            lambda c: " / ".join(str(x) for x in (c.eval.text_hidden, c.eval.motion_hidden, c.eval.movement_hidden,
                                                  c.eval.movement_latent, c.eval.embed_dim))),
        row("evaluator word vectors", _word_vectors),
        row("text encoder (conditioning)", _text_encoder),
        row("renders; what the video encoder reads; what the fusion reads of its tokens", _video_path),
        row("R-precision batch; Diversity pairs", lambda c: f"{c.eval.r_precision_batch}; {c.eval.diversity_pairs}"),
        row("MultiModality texts × generations × pairs",
            lambda c: f"{c.eval.mm_texts} × {c.eval.mm_repeats} × {c.eval.mm_pairs}"),
    ]


def results_seeds(results: Mapping[str, Result]) -> str:
    """What the given results hold: how many rows have training-seed replicas, how many seeds each, and whether
    that is more than the lite profile replicates (an `exp.seeds` override)."""
    counts, seeds = {}, set()
    for key, r in results.items():
        rk = ResultKey.parse(key)
        if r.kind == "metrics" and rk is not None and not rk.seed:
            of = C.seeds_of(results, key)
            if len(of) > 1:
                counts[key] = len(of)
                seeds |= set(of)
    if not counts:
        return "The results these tables were built from hold one trained model per row."
    lite = config.load("lite").exp.seeds
    extra = sorted(seeds - {0})
    how = (f"training seeds {', '.join(map(str, extra))} beyond each row's own run: more than the lite profile "
           f"replicates ({', '.join(map(str, lite))}), so they were trained with "
           f"`--set exp.seeds={','.join(map(str, extra))} exp.seed_runs=claims`") if set(extra) - set(lite) else \
        f"training seeds {', '.join(map(str, extra))} beyond each row's own run, the lite profile's `exp.seeds`"
    by_n = sorted(set(counts.values()))
    return (f"The results these tables were built from hold {' or '.join(map(str, by_n))} trained models of each of "
            f"{len(counts)} rows ({how}) and one trained model of every other row.")


def protocol_table(profiles=PROFILES, results: Mapping[str, Result] | None = None) -> str:
    """Markdown: the evaluation protocol of each profile side by side (`paper` = the paper's sizes); with
    `results`, a sentence on the training seeds they hold."""
    head = "| setting | " + " | ".join(f"`{p}` profile" for p in profiles) + " |"
    lines = [head, "|---|" + "---|" * len(profiles)]
    for label, vals in protocol_rows(profiles):
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    lines.append("")
    lines.append("The paper reports one trained model per row and prints T2M's ± (1.96 · population std / √n over "
                 "its 20 replications). Every profile here prints the Student-t 95% interval of the replications, "
                 "t(0.975, n-1) · s / √n (for n = 3 about 2.7 times wider than T2M's formula), and the claims use "
                 "the interval over training seeds where a row has several (`repro/claims.py`).")
    if results is not None:
        lines.append("")
        lines.append(results_seeds(results))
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
    distinct, shared = C.distinct_comparisons(results)
    lines = [f"The detailed claims, one per statement of a table or section: **{h[C.REPRODUCED]} of {h['claims']} "
             f"detailed claims reproduce**, {h[C.NOT_REPRODUCED]} do not and {h[C.INCONCLUSIVE]} are "
             f"inconclusive{not_run}. They overlap ({shared} of their {distinct} distinct comparisons belong to two "
             f"or more of them) and each comparison is judged at 95% on its own, so this count is no headline: the "
             f"headline claims above count each comparison once and add Holm's family-wise view. "
             f"{kinds.count('seeds')} are judged on training seeds "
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


# ---- the headline claims ----------------------------------------------------------------------------------------
DASH_ON, DASH_OFF = "ours_filtered", "fusion:duet"          # DUET with and without the DASH loss (λ = 0)


def _iv(d: Mapping | None, digits: int = 3) -> str:
    """'+m [+lo, +hi]' of an Interval's dict (claims' comparison dicts), 'm (no interval)' without one."""
    if d is None:
        return "—"
    if d["half"] is None:
        return f"{d['mean']:+.{digits}f} (no interval)"
    return f"{d['mean']:+.{digits}f} [{d['low']:+.{digits}f}, {d['high']:+.{digits}f}]"


def _effect(e: Mapping | None) -> str:
    if e is None or e["value"] is None:
        return "—"
    if e["low"] is None:
        return f"{e['kind']} {e['value']:+.2f}"
    return f"{e['kind']} {e['value']:+.2f} [{e['low']:+.2f}, {e['high']:+.2f}]"


def _way(metric: str) -> str:
    return "closer to Real is better" if metric in C.TO_REAL else \
        "higher is better" if metric in C.HIGHER else "lower is better"


def _primary(c: Mapping) -> str:
    p = c["primary"]
    if p is None:
        return "—"
    return f"{C.LABELS[p['metric']]} `{p['a']}` − `{p['b']}` {_iv(p['diff'])} ({_way(p['metric'])})"


def _convergence_pairs(data: Mapping) -> dict[tuple[str, int], dict[str, dict[int, dict]]]:
    """{(tag, steps): {run: {seed: metrics}}} of the convergence study's DASH arms (studies/convergence.py)."""
    keys = {(row_key(v).tag, row_key(v).steps) for v in data["rows"].values()}
    return {k: {run: seed_rows(data, run, k[0], k[1]) for run in (DASH_ON, DASH_OFF)} for k in sorted(keys)}


def _conv_rows(data: Mapping, run: str, tag: str, steps: int) -> list[dict]:
    return [v for v in data["rows"].values()
            if (k := row_key(v)).base_run == run and k.tag == tag and k.steps == steps]


def dash_reconcile(results: Mapping[str, Result], headline: Mapping, convergence: Mapping | None) -> dict | None:
    """The DASH comparison (FID of ours_filtered minus fusion:duet, paired by training seed) in the grid and in
    the convergence study (its training length with the most seeds of both arms, the longest on a tie), with
    the numbers that say why the two verdicts differ; None when either side is missing."""
    try:
        g = C.compare(results, DASH_ON, DASH_OFF, "FID")
    except C.Missing:
        return None
    if convergence is None or g.diff is None or g.diff.half is None:
        return None
    arms = {k: v for k, v in _convergence_pairs(convergence).items()
            if len(set(v[DASH_ON]) & set(v[DASH_OFF])) >= 2}
    if not arms:
        return None
    (tag, steps), pair = max(arms.items(), key=lambda kv: (len(set(kv[1][DASH_ON]) & set(kv[1][DASH_OFF])),
                                                           kv[0][1], kv[0][0]))
    seeds = sorted(set(pair[DASH_ON]) & set(pair[DASH_OFF]))
    on = {s: pair[DASH_ON][s]["FID"]["mean"] for s in seeds}
    off = {s: pair[DASH_OFF][s]["FID"]["mean"] for s in seeds}
    c = stats.paired_difference(on, off)
    runs = [r for run in (DASH_ON, DASH_OFF) for r in C.seeds_of(results, run).values()]
    g_steps = sorted({r.setting.get("training", {}).get("steps") for r in runs} - {None})
    conv_runs = [v for run in (DASH_ON, DASH_OFF) for v in _conv_rows(convergence, run, tag, steps)
                 if ResultKey.from_key(v["run"]).seed in seeds]
    row = next((x for x in headline["claims"] for x in x["comparisons"]
                if (C._canon(results, x["a"]), C._canon(results, x["b"]), x["metric"]) == (DASH_ON, DASH_OFF, "FID")),
               None)
    g_level = stats.seed_summary({s: r.metrics["FID"][0] for s, r in C.seeds_of(results, DASH_OFF).items()}).mean
    c_level = float(np.mean(list(off.values())))
    halves = [pair[r][s]["FID"]["interval"] for r in (DASH_ON, DASH_OFF) for s in seeds]
    return {"grid": {"steps": g_steps, "seeds": g.diff.n, "basis": g.basis, "diff": g.diff.to_dict(),
                     "duet_fid": g_level, "relative": g.diff.mean / g_level,
                     "converged": sum(bool(r.setting.get("training", {}).get("converged")) for r in runs),
                     "runs": len(runs), "p": None if row is None else row["p"],
                     "p_holm": None if row is None else row["p_holm"],
                     "holm_verdict": None if row is None else row["holm_verdict"], "verdict": g.verdict},
            "convergence": {"tag": tag, "steps": steps, "seeds": seeds, "diff": c.to_dict(),
                            "by_seed": {str(s): on[s] - off[s] for s in seeds}, "duet_fid": c_level,
                            "relative": c.mean / c_level, "t": stats.t_quantile(len(seeds) - 1),
                            "overrides": sorted({o for v in conv_runs for o in v["overrides"]
                                                 if not o.startswith("exp.")}),
                            "converged": sum(bool(v["training"].get("converged")) for v in conv_runs),
                            "runs": len(conv_runs), "sampling_half": [min(halves), max(halves)]},
            "scaled": g.diff.mean / g_level * c_level, "m": headline["m"], "alpha": headline["alpha"]}


def _lower_verdict(iv: stats.Interval) -> str:
    """The claims' verdict of a difference whose better side is lower (FID)."""
    if not iv.excludes_zero():
        return C.INCONCLUSIVE
    return C.REPRODUCED if iv.mean < 0 else C.NOT_REPRODUCED


def dash_sentence(d: Mapping | None) -> str:
    """One sentence: the DASH comparison in the grid and in the convergence study, and why their verdicts differ
    (the FID level each length reaches, the share of it DASH moves, and the half-width the study's seeds give)."""
    if d is None:
        return ""
    g, c = d["grid"], d["convergence"]
    steps = "/".join(f"{s:,}" for s in g["steps"]) or "?"
    gi, ci = (stats.Interval(**{k: x["diff"][k] for k in ("mean", "half", "n", "df", "level")}) for x in (g, c))
    c_verdict = _lower_verdict(ci)
    inside = abs(d["scaled"]) < ci.half
    head = (f"DASH at two training lengths, the same comparison (FID of `{DASH_ON}` minus `{DASH_OFF}`, DUET with "
            f"and without the DASH loss, paired by training seed): the grid, {steps} steps, {gi.n} seeds "
            f"({g['converged']} of {g['runs']} runs converged): Δ {gi.text()}, {100 * g['relative']:+.1f}% of "
            f"DUET's FID {g['duet_fid']:.2f}, {g['verdict']}; the convergence study, {c['steps']:,} steps, "
            f"{ci.n} seeds ({', '.join(c['overrides']) or 'the lite VAE'}; {c['converged']} of {c['runs']} runs "
            f"converged): Δ {ci.text()}, {100 * c['relative']:+.1f}% of DUET's FID {c['duet_fid']:.2f}, by seed "
            f"{', '.join(f'{v:+.3f}' for v in c['by_seed'].values())}, {c_verdict}.")
    if c_verdict == g["verdict"]:
        return head[:-1] + f": both read {c_verdict}."
    why = (f" They differ because the longer-trained models sit at {100 * c['duet_fid'] / g['duet_fid']:.0f}% of the "
           f"grid's FID and DASH's share of it goes from {100 * g['relative']:+.1f}% to {100 * c['relative']:+.1f}%, "
           f"and because {ci.n} seeds (t(0.975, {ci.n - 1}) = {c['t']:.2f}) give a half-width of ±{ci.half:.3f}: "
           f"the grid's relative effect at that FID ({d['scaled']:+.3f}) would "
           + ("lie inside it, so that study could not have resolved even the grid's effect"
              if inside else "lie outside it, so that study would have resolved an effect of the grid's size"))
    if g["p"] is not None and g["verdict"] != C.INCONCLUSIVE:
        edge = min(abs(gi.low), abs(gi.high))
        kept = g["holm_verdict"] == g["verdict"]
        why += (f"; and the grid's interval ends {edge:.3f} from 0 (p = {g['p']:.3f}), which Holm's step-down over "
                f"the {d['m']} headline comparisons " + (f"keeps (adjusted p {g['p_holm']:.3f})" if kept else
                                                         f"does not keep (adjusted p {g['p_holm']:.2f}): "
                                                         f"family-wise it is inconclusive there too"))
    return head + why + "."


def headline_block(h: Mapping, dash: Mapping | None = None) -> str:
    """The README's headline table: one verdict per headline claim, per claim and family-wise (Holm)."""
    n, cnt, holm = h["judged"], h["counts"], h["holm_counts"]
    skipped = [c for c in h["claims"] if c["not_judged"] is not None]
    tags = ", ".join("(" + c["tag"] + ")" for c in skipped)
    lines = [f"**Headline claims: {cnt[C.REPRODUCED]} of {n} reproduce**, {cnt[C.NOT_REPRODUCED]} do not and "
             f"{cnt[C.INCONCLUSIVE]} are inconclusive, each judged on all its comparisons' 95% intervals of the "
             f"difference over training seeds; "
             + (f"{tags} {'is' if len(skipped) == 1 else 'are'} not judged here. " if skipped else "")
             + f"Each of their {h['m']} comparisons counts once, in one claim. Family-wise, with Holm's step-down over "
             f"those {h['m']} comparisons at α = {h['alpha']:g}: {holm[C.REPRODUCED]} reproduced, "
             f"{holm[C.NOT_REPRODUCED]} not reproduced, {holm[C.INCONCLUSIVE]} inconclusive. The same per-claim rule "
             f"on the paper's own printed numbers: {h['paper_counts'][C.REPRODUCED]} of {n} hold "
             f"(`figures/headline.md`, `figures/headline.json`).", "",
             f"| | Headline claim | Verdict (95% per claim) | Holm ({h['m']} comparisons, α = {h['alpha']:g}) | "
             f"Effect: Δ [95% interval] | Effect size | Comparisons reproduced / reversed / inconclusive | Basis | "
             f"Paper's numbers |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in h["claims"]:
        if c["not_judged"] is not None:
            lines.append(f"| ({c['tag']}) | {c['claim']} ({c['where']}) | {c['not_judged']} | — | — | — | — | — | — |")
            continue
        k = c["counts"]
        verdict = f"**{c['verdict']}**" + (" (not run)" if c["not_run"] else
                                           f" ({len(c['missing'])} of {len(c['claims'])} not run)" if c["missing"]
                                           else "")
        rows = ", ".join(f"`{r}`" for r in c["rows"]) or "none"
        lines.append(f"| ({c['tag']}) | {c['claim']} ({c['where']}) | {verdict} | {c['holm_verdict']} | "
                     f"{_primary(c)} | {_effect(c['primary'] and c['primary']['effect'])} | "
                     f"{k[C.REPRODUCED]} / {k[C.NOT_REPRODUCED]} / {k[C.INCONCLUSIVE]} | {rows} ({c['basis']}) | "
                     f"{c['paper_verdict']} |")
    sentence = dash_sentence(dash)
    if sentence:
        lines += ["", sentence]
    return "\n".join(lines) + "\n"


def verdicts_block(h: Mapping) -> str:
    """The README's short headline table: one line per headline claim (its verdict per claim and family-wise, its
    main comparison, the paper's own numbers); the full table is `headline_block` (docs/findings.md)."""
    n, cnt, holm = h["judged"], h["counts"], h["holm_counts"]
    lines = [f"**Headline claims: {cnt[C.REPRODUCED]} of {n} reproduce**, {cnt[C.NOT_REPRODUCED]} do not and "
             f"{cnt[C.INCONCLUSIVE]} are inconclusive at 95% per claim; family-wise (Holm, {h['m']} comparisons): "
             f"{holm[C.REPRODUCED]} reproduced, {holm[C.NOT_REPRODUCED]} not reproduced, {holm[C.INCONCLUSIVE]} "
             f"inconclusive.", "",
             "| | the paper claims | 95% per claim | Holm | main comparison: Δ [95% interval] | the paper's own numbers |",
             "|---|---|---|---|---|---|"]
    for c in h["claims"]:
        if c["not_judged"] is not None:
            lines.append(f"| ({c['tag']}) | {c['claim']} | not judged here | — | — | — |")
            continue
        p = c["primary"]
        main = "—" if p is None else f"{C.LABELS[p['metric']]} {_iv(p['diff'])}"
        lines.append(f"| ({c['tag']}) | {c['claim']} | **{c['verdict']}** | {c['holm_verdict']} | {main} | "
                     f"{c['paper_verdict']} |")
    lines += ["", "A claim is reproduced when every one of its comparisons is, and not reproduced when any reverses;",
              "the table shows its main comparison only. The last column applies the same rule to the paper's",
              "printed numbers."]
    return "\n".join(lines) + "\n"


def headline_doc(h: Mapping, dash: Mapping | None = None) -> str:
    """figures/headline.md: the headline table, every comparison with its p and Holm-adjusted p, and the rule."""
    lines = ["# Headline claims", "", "Generated by `motionduet-lite tables` (repro/claims.py `evaluate_headline`, "
             "repro/report.py); do not edit.", "", headline_block(h, dash).rstrip("\n"), "",
             "## Every comparison, once", "",
             "| Claim | A − B | Metric | Δ [95% interval] | Effect size | Basis | p | Holm-adjusted p | "
             "Verdict (95%) | Holm verdict |", "|---|---|---|---|---|---|---|---|---|---|"]
    for c in h["claims"]:
        for x in c["comparisons"]:
            p = "—" if x["p"] is None else f"{x['p']:.4f}"
            pa = "—" if x["p_holm"] is None else f"{x['p_holm']:.4f}"
            lines.append(f"| ({c['tag']}) | `{x['a']}` − `{x['b']}` | {C.LABELS.get(x['metric'], x['metric'])} "
                         f"({_way(x['metric'])}) | {_iv(x['diff'])} | {_effect(x['effect'])} | {x['basis']} | {p} | "
                         f"{pa} | {x['verdict']} | {x['holm_verdict']} |")
    lines += ["", "## Rule", "",
              "Each headline claim takes the comparisons of the detailed claims it names (`figures/claims.json`); a "
              "comparison (the same two runs, an alias followed to its run, on one metric) counts once, in the first "
              "headline claim that takes it. A comparison is A − B on one metric with the 95% Student-t interval of "
              "the difference over training seeds (paired by seed, eval/stats.py); Diversity is the distance to the "
              "Real row. Per claim: reproduced when every comparison's interval excludes 0 on the better side, not "
              "reproduced when any excludes it on the worse side, inconclusive otherwise. Family-wise: the two-sided "
              f"p of each comparison, read off its interval, adjusted by {h['method']} over the family ({h['family']}; "
              f"m = {h['m']}, α = {h['alpha']:g}); a comparison counts as resolved where its adjusted p ≤ α, and the "
              "claim's Holm verdict combines its comparisons the same way. The effect column prints each claim's "
              "primary comparison (its FID pair); the effect size is d_z (paired seeds) or Hedges' g with its exact "
              "95% interval.", "",
              "Detailed claims each headline claim takes:", ""]
    for c in h["claims"]:
        lines.append(f"- ({c['tag']}) {c['claim']}: " + ("; ".join(c["claims"]) if c["claims"] else c["not_judged"]))
    return "\n".join(lines) + "\n"


def readme_blocks(results: Mapping[str, Result], verdicts: list[dict] | None = None,
                  convergence: Mapping | None = None, headline: Mapping | None = None) -> dict[str, str]:
    """The generated blocks of the README (verdicts) and of docs/findings.md (headline, claims, protocol);
    `convergence`: the convergence study's JSON (for the DASH sentence)."""
    verdicts = C.evaluate_claims(results) if verdicts is None else verdicts
    headline = C.evaluate_headline(results) if headline is None else headline
    return {"headline": headline_block(headline, dash_reconcile(results, headline, convergence)),
            "verdicts": verdicts_block(headline),
            "claims": claims_block(verdicts, results), "protocol": protocol_table(results=results)}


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
