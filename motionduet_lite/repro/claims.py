"""The paper's claims, each with its metric(s), direction and test, judged on intervals of the difference.

    verdicts = evaluate_claims(load_results("runs/results"))   # repro/tables.py load_results
    [{"claim", "where", "metrics", "direction", "test", "paper_says", "paper_verdict", "paper_why",
      "ours", "verdict", "why", "basis", "comparisons": [...]}, ...]

Rule for "A beats B" on a metric (eval/stats.py has the intervals):
  - training seeds: a row trained with several seeds has results `<key>`, `<key>@seed1`, `<key>@seed2`, ...
    (the replicas of an alias follow its run: `loss:dash` is `ours_filtered`, so its replicas are
    `ours_filtered@seed<k>`). Each seed's model counts once (its mean over the sampling replications).
    When A and B share >= 2 seeds (same initialisation and data order), the 95% interval of the difference
    is the paired Student-t interval over those seeds; with >= 2 seeds each but none shared, Welch's.
  - "single seed" otherwise: the sampling interval of the difference of one trained model each (Welch over
    the replications where they are stored; from the printed ± otherwise, half-widths added in quadrature).
    When only one arm has >= 2 seeds, its seeds are compared with the other arm's one model (t over those
    seeds; the other arm's own training spread is not covered, so that interval is still too narrow).
    This interval covers the sampling noise only: retraining moves the lite FID far more (notebook 09).
The difference, in the metric's better direction, whose interval excludes 0: reproduced (better) or not
reproduced (worse); an interval that contains 0: inconclusive. Each comparison reports the difference with
its interval and an effect size (d_z for paired seeds, Hedges' g otherwise) with its interval.
A claim on several metrics or comparisons is reproduced when all are, not reproduced when any is reversed,
else inconclusive. Missing runs, or runs without an interval (1 replication, 1 seed each), give inconclusive.
Diversity is judged by the distance to the Real row's Diversity ("→": closer is better).
Every claim is also run on the paper's printed numbers ("paper_verdict"), single seed, 20 replications, its
± turned into Student-t half-widths (eval/stats.py t_from_t2m): some claims do not hold there either.
Headline claims (HEADLINES, `evaluate_headline`): the paper's six headline claims, each judged on the comparisons
of the detailed claims it names, every comparison counted once and in one headline claim only; per claim by the
rule above, and family-wise by Holm's step-down (`holm`) at α = 0.05 over the two-sided p of every headline
comparison (`p_value`, read off its interval). Written to figures/headline.md and .json by the tables stage.
Walkthrough: notebooks/10_tables.ipynb; the statistics: notebooks/09_metrics.ipynb.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import stats as st

from ..eval import stats
from . import paper
from .keys import ResultKey
from .paper import LABELS
from .results import Result

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
HIGHER = {"R_precision_top1", "R_precision_top2", "R_precision_top3", "MultiModality"}
LOWER = {"FID", "MM_Dist"}
TO_REAL = {"Diversity"}          # closer to the Real row is better
PAPER_REPLICATIONS = 20          # the T2M protocol the paper follows
TAB3 = ("R_precision_top3", "FID", "MM_Dist")                                 # Tab. 3's columns
KEY_METRICS = ("R_precision_top1", "R_precision_top2", "R_precision_top3", "FID", "MM_Dist")


class Missing(Exception):
    """A claim needs results that are not there."""


@dataclass
class Comparison:
    a: str
    b: str
    metric: str
    verdict: str
    basis: str                    # "paired over 5 seeds" | "single seed" | ...
    diff: stats.Interval | None   # A - B on the metric (for Diversity: |A - Real| - |B - Real|)
    effect: stats.Effect | None
    text: str

    def to_dict(self) -> dict:
        return {"a": self.a, "b": self.b, "metric": self.metric, "verdict": self.verdict, "basis": self.basis,
                "diff": None if self.diff is None else self.diff.to_dict(),
                "effect": None if self.effect is None else self.effect.to_dict(), "text": self.text}


@dataclass
class Outcome:
    verdict: str
    ours: str                     # the numbers compared
    why: str
    comparisons: list[Comparison] = field(default_factory=list)


def paper_results() -> dict[str, Result]:
    """The paper's printed numbers as Results: per key and metric, the first table that prints it, full tables
    first; each ± (T2M's 1.96 * std / sqrt(20)) turned into the Student-t half-width for 20 replications."""
    order = (paper.COMPARISON, paper.FUSION_FULL, paper.COMPONENTS_FULL, paper.VIDEO_ENCODERS_FULL,
             paper.GUIDANCE_FULL, paper.LAMBDA_DASH, paper.LOSS, paper.FUSION, paper.COMPONENTS,
             paper.VIDEO_ENCODERS, paper.GUIDANCE)
    out: dict[str, Result] = {}
    for t in order:
        for row in t.rows:
            if row.key is None:
                continue
            r = out.setdefault(row.key, Result(row.key, {}, PAPER_REPLICATIONS, {"table": t.latex_label}))
            for m, (v, h) in row.values.items():
                r.metrics.setdefault(m, (v, stats.t_from_t2m(h, PAPER_REPLICATIONS)))
    return out


def combine(verdicts) -> str:
    verdicts = list(verdicts)
    if verdicts and all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return NOT_REPRODUCED if NOT_REPRODUCED in verdicts else INCONCLUSIVE


def _direction(metric: str) -> int:
    if metric in HIGHER:
        return 1
    if metric in LOWER | TO_REAL:
        return -1                 # Diversity: the distance to Real, lower is better
    raise ValueError(f"claims compare metrics with a better direction ({sorted(HIGHER | LOWER | TO_REAL)}), "
                     f"not {metric!r}")


def _result(results: Mapping[str, Result], key: str, metric: str) -> Result:
    r = results.get(key)
    if r is None or metric not in r.metrics:
        raise Missing(key if r is None else f"{key} ({metric})")
    return r


def seeds_of(results: Mapping[str, Result], key: str) -> dict[int, Result]:
    """{seed: Result} of a row: seed 0 is the grid's own run, k the replica `<run row>@seed<k>`."""
    r = results.get(key)
    if r is None:
        raise Missing(key)
    out = {0: r}
    for k, v in results.items():
        rk = ResultKey.parse(k)
        if rk is not None and rk.seed and rk.base.key in (key, r.name) and v.kind == "metrics":
            out[rk.seed] = v
    return out


def is_replica(key: str) -> bool:
    """A training-seed replica `<key>@seed<k>` (k >= 1)."""
    rk = ResultKey.parse(key)
    return rk is not None and rk.seed > 0


def _real_target(results, real: str | None, metric: str) -> float | None:
    if metric not in TO_REAL:
        return None
    if real is None:
        raise ValueError(f"{metric} is judged by the distance to a Real row: pass real=")
    return _result(results, real, metric).metrics[metric][0]


def _score(v: float, target: float | None) -> float:
    return v if target is None else abs(v - target)


def _pm(results, key: str, metric: str) -> str:
    """'mean ± half' of a row: over its seeds when it has several, else its sampling interval."""
    runs = seeds_of(results, key)
    means = [s.metrics[metric][0] for s in runs.values() if metric in s.metrics]
    if len(means) >= 2:
        iv = stats.t_interval(means)
        return f"{iv.mean:.3f} ± {iv.half:.3f} ({iv.n} seeds)"
    m, h = _result(results, key, metric).metrics[metric]
    return f"{m:.3f} ± {h:.3f}"


def compare(results, a: str, b: str, metric: str, real: str | None = None) -> Comparison:
    """Does `a` beat `b` on `metric`? Seed-level interval of the difference when both have >= 2 seeds, else
    the single seed's sampling interval (module docstring)."""
    sign = _direction(metric)
    ra, rb = _result(results, a, metric), _result(results, b, metric)
    target = _real_target(results, real, metric)
    label = LABELS[metric]
    delta = "Δ" if target is None else f"Δ of |{LABELS[metric]} - {real} {target:.3f}|"
    sa = {s: _score(r.metrics[metric][0], target) for s, r in seeds_of(results, a).items() if metric in r.metrics}
    sb = {s: _score(r.metrics[metric][0], target) for s, r in seeds_of(results, b).items() if metric in r.metrics}
    shared = sorted(set(sa) & set(sb))
    if ra is rb:
        return Comparison(a, b, metric, INCONCLUSIVE, "same run", None, None,
                          f"{a} and {b} are the same run (an alias), so nothing is compared")
    if len(shared) >= 2:
        diff, effect = stats.paired_difference(sa, sb), stats.effect_size_paired(sa, sb)
        basis = f"paired over {len(shared)} seeds"
    elif len(sa) >= 2 and len(sb) >= 2:
        diff, effect = stats.welch_difference(list(sa.values()), list(sb.values())), \
            stats.effect_size_welch(list(sa.values()), list(sb.values()))
        basis = f"unpaired, {len(sa)} and {len(sb)} seeds"
    elif len(sa) >= 2 or len(sb) >= 2:          # one arm has seeds: its seed spread, the other's one model
        d = {s: sa[s] - sb[0] for s in sa} if len(sa) >= 2 else {s: sa[0] - sb[s] for s in sb}
        diff = stats.t_interval(list(d.values()))
        effect = stats.effect_size_paired(d, {s: 0.0 for s in d})
        many, one = (a, b) if len(sa) >= 2 else (b, a)
        basis = f"{len(d)} seeds of {many} vs 1 of {one}"
    else:
        va, vb = ra.values.get(metric, ()), rb.values.get(metric, ())
        basis = "single seed"
        if len(va) >= 2 and len(vb) >= 2:
            xa, xb = [_score(v, target) for v in va], [_score(v, target) for v in vb]
            diff, effect = stats.welch_difference(xa, xb), stats.effect_size_welch(xa, xb)
        elif ra.replications >= 2 and rb.replications >= 2:
            (ma, ha), (mb, hb) = ra.metrics[metric], rb.metrics[metric]
            diff = stats.summary_difference(_score(ma, target), ha, _score(mb, target), hb,
                                            min(ra.replications, rb.replications))
            effect = None
        else:
            diff, effect = stats.Interval(sa[0] - sb[0], None, 1), None
    better = sign * diff.mean
    if diff.half is None:
        verdict = INCONCLUSIVE
    else:
        verdict = INCONCLUSIVE if not diff.excludes_zero() else REPRODUCED if better > 0 else NOT_REPRODUCED
    way = "higher" if sign > 0 else "lower"
    text = (f"{label} {_pm(results, a, metric)} vs {_pm(results, b, metric)}: {delta} {diff.text()} ({way} is better"
            f"{', no interval' if diff.half is None else ''})" + (f", {effect.text()}" if effect else ""))
    return Comparison(a, b, metric, verdict, basis, diff, effect, text)


def _basis(comparisons: list[Comparison]) -> str:
    bases = sorted({c.basis for c in comparisons})
    return "; ".join(bases) if bases else "none"


def beats(results, a: str, b: str, metrics, context=(), real: str | None = None) -> Outcome:
    """`a` better than `b` on every metric of `metrics`; `context` metrics are reported, not voted."""
    checks = [compare(results, a, b, m, real) for m in metrics]
    ours = f"{a} vs {b}: " + "; ".join(c.text for c in checks)
    if any(c.basis == "same run" for c in checks):
        return Outcome(INCONCLUSIVE, ours, checks[0].text, checks)
    extra = []
    for m in context:
        try:
            extra.append(compare(results, a, b, m, real).text)
        except Missing:
            pass
    no_iv = [c.metric for c in checks if c.diff is None or c.diff.half is None]
    why = ", ".join(f"{LABELS[c.metric]} {c.verdict}" for c in checks) + f" ({_basis(checks)})"
    if no_iv:
        why = f"no interval (one replication and one seed) for {', '.join(LABELS[m] for m in no_iv)}; " + why
    return Outcome(combine(c.verdict for c in checks), ours, why + (f" (context: {'; '.join(extra)})" if extra else ""),
                   checks)


def all_of(outcomes: list[Outcome]) -> Outcome:
    if not outcomes:
        raise Missing("no comparison available")
    if len(outcomes) == 1:
        return outcomes[0]
    return Outcome(combine(o.verdict for o in outcomes), "; ".join(f"[{o.ours}]" for o in outcomes),
                   "; ".join(f"[{o.why}]" for o in outcomes), [c for o in outcomes for c in o.comparisons])


def any_pairs(results, pairs, metrics, reals=None) -> Outcome:
    """Every (a, b) of `pairs` whose results exist must hold; at least one must exist. `reals`: the Real row
    of each pair (for Diversity)."""
    got = []
    for i, (a, b) in enumerate(pairs):
        try:
            got.append(beats(results, a, b, metrics, real=reals[i] if reals else None))
        except Missing:
            continue
    if not got:
        raise Missing(" or ".join(f"{a} + {b}" for a, b in pairs))
    return all_of(got)


def _rivals(results, key: str, prefix: str, allowed=None) -> list[str]:
    """Other rows with `prefix` (no seed replicas, no alias of `key`), optionally only those in `allowed`."""
    mine = results.get(key)
    return sorted(k for k in results if k.startswith(prefix) and k != key and not is_replica(k)
                  and results[k] is not mine and results[k].kind == "metrics"
                  and (allowed is None or k in allowed))


def beats_every(results, key: str, rivals: list[str], metric: str = "FID") -> Outcome:
    """`key` better than each of `rivals` on `metric`, each comparison on its own interval."""
    _result(results, key, metric)
    if not rivals:
        raise Missing(f"rivals of {key}")
    checks = [compare(results, key, k, metric) for k in rivals]
    ours = f"{key} {LABELS[metric]} {_pm(results, key, metric)} vs {len(rivals)} others"
    groups = "; ".join(f"{v}: " + ", ".join(f"{c.b.split(':', 1)[-1]} Δ {c.diff.text()}" for c in checks
                                            if c.verdict == v)
                       for v in (NOT_REPRODUCED, INCONCLUSIVE) if any(c.verdict == v for c in checks))
    n_beaten = sum(c.verdict == REPRODUCED for c in checks)
    return Outcome(combine(c.verdict for c in checks), ours,
                   f"beaten beyond the interval: {n_beaten} of {len(rivals)} ({_basis(checks)})"
                   + (f"; {groups}" if groups else ""), checks)


# ---- the claims ---------------------------------------------------------------------------------------------
def dash_lowers_fid(res):
    return beats(res, "ours_filtered", paper.fusion_key("duet"), ["FID"], context=["R_precision_top3"])


def auto_beats_cfg(res):
    return beats(res, paper.guidance_key("dropout", 0.05, 1.25), paper.CFG_KEY, ["FID", "R_precision_top3"])


def auto_keeps_diversity(res):
    """The abstract: auto-guidance enhances controllability "without sacrificing diversity" (CFG loses it).
    Ours (auto) vs CFG on the same weights; also the baseline's weights sampled both ways where we ran it."""
    return any_pairs(res, [(paper.guidance_key("dropout", 0.05, 1.25), paper.CFG_KEY), ("baseline_auto", "baseline")],
                     ["MultiModality", "Diversity"], reals=["real_filtered", "real"])


def finetune_beats_zeroshot(res):
    return beats(res, "encoder:big_finetuned", "encoder:big_zeroshot", ["FID", "R_precision_top3"])


def small_close_to_big(res, metric: str = "FID"):
    """Close = not worse beyond the interval, while the big encoder's gain over the baseline is resolved."""
    small, big, base = "encoder:small_distilled", "encoder:big_finetuned", "baseline"
    worse = compare(res, big, small, metric)             # "big beats small" reproduced = small clearly worse
    gain = compare(res, big, base, metric)
    ours = f"{LABELS[metric]} small {_pm(res, small, metric)}, big {_pm(res, big, metric)}, " \
           f"baseline {_pm(res, base, metric)}; big - small Δ {worse.diff.text() if worse.diff else 'n/a'}"
    checks = [worse, gain]
    if worse.diff is None or worse.diff.half is None or gain.diff is None or gain.diff.half is None:
        return Outcome(INCONCLUSIVE, ours, f"no interval for a comparison ({_basis(checks)})", checks)
    if worse.verdict == REPRODUCED:
        return Outcome(NOT_REPRODUCED, ours, f"the small encoder is worse than the big one beyond the interval "
                                             f"({metric}, {worse.basis})", checks)
    if gain.verdict != REPRODUCED:
        return Outcome(INCONCLUSIVE, ours, f"the big encoder's own gain over the baseline is within the interval "
                                           f"({gain.basis}), so closeness says nothing", checks)
    return Outcome(REPRODUCED, ours, f"the {metric} difference small - big contains 0 (or favours small), and the "
                                     f"big encoder clearly beats the baseline ({_basis(checks)})", checks)


def filtering_helps_baseline(res):
    return beats(res, "baseline_filtered", "baseline", ["FID", "MM_Dist"], context=["R_precision_top3"])


def text_only_beats_baseline(res):
    return any_pairs(res, [("ours_text_only", "baseline"), ("ours_filtered_text_only", "baseline_filtered")],
                     ["FID", "R_precision_top3"])


def video_beats_baseline(res):
    return any_pairs(res, [("ours", "baseline"), ("ours_filtered", "baseline_filtered")], ["FID", "R_precision_top3"])


def diversity_and_mm_improve(res):
    """Tab. 1: "Diversity and MM scores also improve": ours vs the baseline, unfiltered and filtered."""
    return any_pairs(res, [("ours", "baseline"), ("ours_filtered", "baseline_filtered")],
                     ["Diversity", "MultiModality"], reals=["real", "real_filtered"])


def step(a: str, b: str):
    """One step of Tab. 3 on its own: the row with the step beats the row before it on R@3, FID and MM Dist."""
    def check(res):
        return beats(res, a, b, list(TAB3))
    check.__name__ = f"step_{a}_over_{b}"
    return check


def duet_beats_add(res):
    return beats(res, paper.fusion_key("duet"), paper.fusion_key("add"), ["FID", "R_precision_top3", "MM_Dist"])


def duet_best_fusion(res):
    duet = paper.fusion_key("duet")
    return beats_every(res, duet, _rivals(res, duet, "fusion:"))


STANDARD_FUSIONS = ("concat", "concat+cross_attn", "concat+self_attn", "hadamard")   # Sec. 4.2's "standard"


def add_best_standard_fusion(res):
    """Sec. 4.2: among standard fusions (concatenation, cross-attention, element-wise operations), element-wise
    addition "consistently delivers the most stable and competitive performance": add beats each on FID."""
    add = paper.fusion_key("add")
    return beats_every(res, add, _rivals(res, add, "fusion:", {paper.fusion_key(f) for f in STANDARD_FUSIONS}))


def _ranges(res) -> tuple[dict, dict]:
    """({(kind, p): {seed: FID range over omega}}, {(kind, p): [(omega, FID, half)]}) of the guidance sweep."""
    points: dict[tuple[str, float], dict[float, dict[int, Result]]] = {}
    for key in res:
        rk = ResultKey.parse(key)
        if rk and rk.family == "guidance" and rk.variant != "cfg" and not rk.seed and "FID" in res[key].metrics \
                and (rk.variant, rk.value) in paper.SWEEP_SETTINGS and rk.omega in paper.OMEGAS:   # the paper's sweep only
            points.setdefault((rk.variant, rk.value), {})[rk.omega] = seeds_of(res, key)
    curves = {k: v for k, v in points.items() if len(v) >= 2}
    by_seed = {}
    for k, v in curves.items():
        seeds = set.intersection(*(set(s) for s in v.values()))
        by_seed[k] = {s: max(v[w][s].metrics["FID"][0] for w in v) - min(v[w][s].metrics["FID"][0] for w in v)
                      for s in seeds}
    flat = {k: sorted((w, *s[0].metrics["FID"]) for w, s in v.items()) for k, v in curves.items()}
    return by_seed, flat


def dropout_more_stable(res):
    """Stability = FID range (max - min) over omega per weak model; mean range of the noise curves minus that of
    the dropout curves. Over seeds: paired interval of that gap per seed; single seed: the gap against the
    sampling resolution of a range (a difference of two points: about sqrt(2) intervals per curve)."""
    by_seed, curves = _ranges(res)
    kinds = {kind: [k for k in curves if k[0] == kind] for kind in ("dropout", "noise")}
    if not kinds["dropout"] or not kinds["noise"]:
        raise Missing("a dropout and a noise guidance curve with >= 2 omegas each")
    seeds = sorted(set.intersection(*(set(by_seed[k]) for k in curves)))
    def mean_range(kind, s):
        return float(np.mean([by_seed[k][s] for k in kinds[kind]]))
    gap = {s: mean_range("noise", s) - mean_range("dropout", s) for s in seeds}
    ours = "; ".join(f"{kind} {p:g}: FID range {by_seed[(kind, p)][0]:.3f} over {len(v)} omegas"
                     for (kind, p), v in sorted(curves.items()))
    if len(seeds) >= 2:
        diff, basis = stats.t_interval([gap[s] for s in seeds]), f"over {len(seeds)} seeds"
        effect = stats.effect_size_paired(gap, {s: 0.0 for s in seeds})
    else:
        halves = [h for v in curves.values() for _, _, h in v]
        # a range is a difference of two points; a difference of two mean ranges: about 2 point intervals
        diff, basis, effect = stats.Interval(gap[0], 2 * float(np.mean(halves)), 1), "single seed", None
    verdict = INCONCLUSIVE if not diff.excludes_zero() else REPRODUCED if diff.mean > 0 else NOT_REPRODUCED
    c = Comparison("noise curves", "dropout curves", "FID range", verdict, basis, diff, effect,
                   f"mean FID range noise - dropout Δ {diff.text()}" + (f", {effect.text()}" if effect else ""))
    return Outcome(verdict, ours, f"{c.text} ({basis}; positive = dropout more stable)", [c])


def large_lambda_hurts(res):
    lams = sorted({rk.value for k in res if (rk := ResultKey.parse(k)) and rk.family == "lambda_dash" and not rk.seed})
    if len(lams) < 2:
        raise Missing("a lambda_DASH sweep with >= 2 values")
    small, large = paper.lambda_key(lams[0]), paper.lambda_key(lams[-1])
    return beats(res, small, large, ["FID", "R_precision_top3"])


def dash_beats_other_losses(res):
    """App. D.3: DASH "achieves improved performance across all key metrics" against InfoNCE (and the token
    loss of the same table): R@1, R@2, R@3, FID, MM Dist."""
    return all_of([beats(res, "loss:dash", "loss:infonce", list(KEY_METRICS)),
                   beats(res, "loss:dash", "loss:token", list(KEY_METRICS))])


@dataclass(frozen=True)
class Claim:
    claim: str
    where: str
    metrics: tuple[str, ...]
    direction: str
    test: str
    check: Callable[[Mapping[str, Result]], Outcome]


_BEATS = "A - B interval of the difference (seeds when >= 2, else single seed) excludes 0 on each metric"
CLAIMS = (
    Claim("DASH lowers FID (DUET + DASH vs DUET)", "Tab. 3 / App. D.6", ("FID",), "ours_filtered lower",
          _BEATS, dash_lowers_fid),
    Claim("auto-guidance (dropout 5%, ω 1.25) beats CFG", "Tab. 5 / App. D.2", ("FID", "R_precision_top3"),
          "auto lower FID, higher R@3", _BEATS, auto_beats_cfg),
    Claim("auto-guidance keeps diversity where CFG loses it", "Abstract / Sec. 3.2", ("MultiModality", "Diversity"),
          "auto higher MM, Diversity closer to Real", _BEATS + " (every pair that was run)", auto_keeps_diversity),
    Claim("fine-tuning the video encoder beats zero-shot", "Tab. 4 / App. D.5", ("FID", "R_precision_top3"),
          "fine-tuned lower FID, higher R@3", _BEATS, finetune_beats_zeroshot),
    Claim("the small distilled encoder is close to the big one (FID)", "Tab. 4 / App. D.5", ("FID",),
          "small not worse", "big - small interval contains 0 (or favours small) while big beats the baseline",
          small_close_to_big),
    Claim("filtering helps the baseline (FID, MM Dist)", "Tab. 1 / Tab. 3", ("FID", "MM_Dist"),
          "filtered lower", _BEATS, filtering_helps_baseline),
    Claim("text-only inference (Our†) still beats the baseline", "Tab. 1", ("FID", "R_precision_top3"),
          "Our† lower FID, higher R@3", _BEATS + " (unfiltered and filtered pairs)", text_only_beats_baseline),
    Claim("video-conditioned training beats the baseline", "Tab. 1", ("FID", "R_precision_top3"),
          "ours lower FID, higher R@3", _BEATS + " (unfiltered and filtered pairs)", video_beats_baseline),
    Claim("Diversity and MultiModality improve over the baseline", "Tab. 1", ("Diversity", "MultiModality"),
          "ours Diversity closer to Real, higher MM", _BEATS + " (unfiltered and filtered pairs)",
          diversity_and_mm_improve),
    Claim("Tab. 3 step + Filtering (baseline_filtered vs baseline)", "Tab. 3", TAB3, "better on each", _BEATS,
          step("baseline_filtered", "baseline")),
    Claim("Tab. 3 step + Video (concat vs baseline_filtered)", "Tab. 3", TAB3, "better on each", _BEATS,
          step(paper.fusion_key("concat"), "baseline_filtered")),
    Claim("Tab. 3 step + DUET (DUET vs concat)", "Tab. 3", TAB3, "better on each", _BEATS,
          step(paper.fusion_key("duet"), paper.fusion_key("concat"))),
    Claim("Tab. 3 step + DASH Loss (ours_filtered vs DUET)", "Tab. 3", TAB3, "better on each", _BEATS,
          step("ours_filtered", paper.fusion_key("duet"))),
    Claim("DUET beats plain element-wise add", "Tab. 2 / App. D.4", ("FID", "R_precision_top3", "MM_Dist"),
          "DUET better on each", _BEATS, duet_beats_add),
    Claim("DUET has the lowest FID of all fusion strategies", "App. D.4", ("FID",), "DUET lower than each",
          "DUET - rival interval excludes 0 for every other fusion variant", duet_best_fusion),
    Claim("element-wise add is the best of the standard fusions (FID)", "Sec. 4.2 / App. D.4", ("FID",),
          "add lower than each", "add - rival interval excludes 0 for concat, cross-attn, self-attn, Hadamard",
          add_best_standard_fusion),
    Claim("dropout perturbation is more stable than noise across ω (FID range)", "App. D.2", ("FID",),
          "smaller FID range over ω", "interval of mean range (noise) - mean range (dropout) excludes 0",
          dropout_more_stable),
    Claim("large λ_DASH hurts (largest vs smallest λ)", "App. D.1", ("FID", "R_precision_top3"),
          "smallest λ better", _BEATS, large_lambda_hurts),
    Claim("DASH beats InfoNCE and the token-only loss on all key metrics", "App. D.3", KEY_METRICS,
          "DASH better on each", _BEATS + " (against both losses)", dash_beats_other_losses),
)


def _run(claim: Claim, results) -> Outcome:
    try:
        return claim.check(results)
    except Missing as e:
        return Outcome(INCONCLUSIVE, "not run", f"no results for {e}")


def _basis_of(o: Outcome) -> str:
    if not o.comparisons:
        return "none"
    seeds = [c for c in o.comparisons if "seed" in c.basis and c.basis != "single seed"]
    return _basis(o.comparisons) if seeds else "single seed"


def evaluate_claims(results: Mapping[str, Result]) -> list[dict]:
    """Every claim on our results and on the paper's numbers (see the module docstring for the rule)."""
    ref = paper_results()
    out = []
    for c in CLAIMS:
        p, o = _run(c, ref), _run(c, results)
        out.append({"claim": c.claim, "where": c.where, "metrics": list(c.metrics), "direction": c.direction,
                    "test": c.test, "paper_says": p.ours, "paper_verdict": p.verdict, "paper_why": p.why,
                    "ours": o.ours, "verdict": o.verdict, "why": o.why, "basis": _basis_of(o),
                    "comparisons": [x.to_dict() for x in o.comparisons]})
    return out


def headline(verdicts: list[dict]) -> dict:
    """Counts of the verdicts ({"claims", "reproduced", "not reproduced", "inconclusive", "not run"})."""
    out = {"claims": len(verdicts), REPRODUCED: 0, NOT_REPRODUCED: 0, INCONCLUSIVE: 0, "not run": 0}
    for v in verdicts:
        out[v["verdict"]] += 1
        out["not run"] += v["ours"] == "not run"
    return out


# ---- the headline claims: one verdict each, every comparison counted once, Holm over the family ----------------
ALPHA = 0.05                     # 1 - stats.LEVEL: each comparison's level, and the family-wise level of Holm
HOLM = "Holm step-down"


@dataclass(frozen=True)
class HeadlineClaim:
    """One of the paper's headline claims, judged on the comparisons of the detailed CLAIMS it names; a comparison
    two detailed claims share (DASH lowers FID and the Tab. 3 DASH step, both ours_filtered vs fusion:duet on FID)
    counts once, and belongs to one headline claim only."""
    tag: str
    claim: str
    where: str
    claims: tuple[str, ...]                        # names of CLAIMS whose comparisons it takes
    primary: tuple[str, str, str] | None           # (A, B, metric): the comparison whose effect size is printed
    not_judged: str | None = None                  # why the grid's results cannot judge it


HEADLINES = (
    HeadlineClaim("a", "video-regularised training improves text-only generation", "Sec. 1 / Tab. 1",
                  ("text-only inference (Our†) still beats the baseline",), ("ours_text_only", "baseline", "FID")),
    HeadlineClaim("b", "DUET beats the other fusions", "Tab. 2 / Tab. 3 / App. D.4",
                  ("DUET has the lowest FID of all fusion strategies", "DUET beats plain element-wise add",
                   "Tab. 3 step + DUET (DUET vs concat)"), (paper.fusion_key("duet"), paper.fusion_key("add"), "FID")),
    HeadlineClaim("c", "DASH helps (DUET + DASH vs DUET)", "Tab. 3 / App. D.6",
                  ("DASH lowers FID (DUET + DASH vs DUET)", "Tab. 3 step + DASH Loss (ours_filtered vs DUET)"),
                  ("ours_filtered", paper.fusion_key("duet"), "FID")),
    HeadlineClaim("d", "auto-guidance beats CFG and keeps diversity", "Abstract / Tab. 5 / App. D.2",
                  ("auto-guidance (dropout 5%, ω 1.25) beats CFG", "auto-guidance keeps diversity where CFG loses it"),
                  (paper.guidance_key("dropout", 0.05, 1.25), paper.CFG_KEY, "FID")),
    HeadlineClaim("e", "filtering helps", "Tab. 1 / Tab. 3",
                  ("filtering helps the baseline (FID, MM Dist)",
                   "Tab. 3 step + Filtering (baseline_filtered vs baseline)"),
                  ("baseline_filtered", "baseline", "FID")),
    HeadlineClaim("f", "motion from videos of unseen appearance", "Figs. 4, 7", (), None,
                  "not judged here; see the unseen-appearance study (`results/lite/unseen_appearance.json`, "
                  "`motionduet-lite study unseen_appearance`): one trained model on re-rendered videos, no grid row"),
)
CLAIM_BY_NAME = {c.claim: c for c in CLAIMS}
NOT_JUDGED = "not judged"


def p_value(diff: stats.Interval | None) -> float | None:
    """Two-sided p of "the difference is 0", read off its interval (eval/stats.py): the half-width is
    t(level, df) * se, so se = half / t(level, df) and p = 2 P(T_df > |mean| / se); the normal quantile where the
    interval has no df (printed summaries). None where there is no interval. p < 1 - level exactly when the
    interval excludes 0."""
    if diff is None or diff.half is None:
        return None
    if diff.half == 0:
        return 0.0 if diff.mean != 0 else 1.0
    if diff.df is None:
        z = abs(diff.mean) / (diff.half / float(st.norm.ppf(0.5 + diff.level / 2)))
        return float(2 * st.norm.sf(z))
    t = abs(diff.mean) / (diff.half / stats.t_quantile(diff.df, diff.level))
    return float(2 * st.t.sf(t, diff.df))


def holm(pvalues: list[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p-values (None stays None and is not in the family): sorted p_(1) <= ... <=
    p_(m), adjusted p_(i) = max over j <= i of min(1, (m - j + 1) p_(j)); reject where adjusted <= alpha."""
    idx = sorted((i for i, p in enumerate(pvalues) if p is not None), key=lambda i: pvalues[i])
    m, out, running = len(idx), [None] * len(pvalues), 0.0
    for rank, i in enumerate(idx):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out


def _canon(results: Mapping[str, Result], key: str) -> str:
    """The run a key stands for (an alias follows its run: loss:dash is ours_filtered)."""
    r = results.get(key)
    return r.name if r is not None else key


def comparison_id(results: Mapping[str, Result], c: Comparison) -> tuple[str, str, str]:
    return _canon(results, c.a), _canon(results, c.b), c.metric


def _holm_verdict(c: Comparison, p_adj: float | None, alpha: float) -> str:
    if p_adj is None or p_adj > alpha:
        return INCONCLUSIVE
    return REPRODUCED if _direction(c.metric) * c.diff.mean > 0 else NOT_REPRODUCED


def _rows_of(comps: list[Comparison]) -> list[str]:
    return list(dict.fromkeys(k for c in comps for k in (c.a, c.b)))


def _judge_headline(results, alpha: float) -> tuple[list[dict], int]:
    taken: dict[tuple, str] = {}
    per = []
    for h in HEADLINES:
        comps, missing = [], []
        for name in h.claims:
            o = _run(CLAIM_BY_NAME[name], results)
            if o.ours == "not run":
                missing.append(o.why)
            for c in o.comparisons:
                ident = comparison_id(results, c)
                if ident not in taken:              # counted once: in the first headline claim that takes it
                    taken[ident] = h.tag
                    comps.append(c)
        per.append((h, comps, missing))
    flat = [c for _, comps, _ in per for c in comps]
    p_all = [p_value(c.diff) for c in flat]
    adj, ps = iter(holm(p_all)), iter(p_all)
    out = []
    for h, comps, missing in per:
        rows = []
        for c in comps:
            p, pa = next(ps), next(adj)
            rows.append({**c.to_dict(), "p": p, "p_holm": pa, "holm_verdict": _holm_verdict(c, pa, alpha)})
        if h.not_judged is not None:
            verdict = holm_verdict = NOT_JUDGED
        elif not comps:
            verdict = holm_verdict = INCONCLUSIVE
        else:                                       # a detailed claim not run leaves the claim untested in part
            gap = [INCONCLUSIVE] if missing else []
            verdict = combine([c.verdict for c in comps] + gap)
            holm_verdict = combine([r["holm_verdict"] for r in rows] + gap)
        primary = None
        if h.primary is not None:
            want = (_canon(results, h.primary[0]), _canon(results, h.primary[1]), h.primary[2])
            primary = next((r for c, r in zip(comps, rows) if comparison_id(results, c) == want), None)
        counts = {v: sum(c.verdict == v for c in comps) for v in (REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE)}
        out.append({"tag": h.tag, "claim": h.claim, "where": h.where, "claims": list(h.claims),
                    "verdict": verdict, "holm_verdict": holm_verdict,
                    "not_run": bool(h.claims) and len(missing) == len(h.claims), "missing": missing,
                    "not_judged": h.not_judged, "rows": _rows_of(comps), "basis": _basis(comps) if comps else "none",
                    "counts": counts, "primary": primary, "comparisons": rows})
    return out, sum(p is not None for p in p_all)


def evaluate_headline(results: Mapping[str, Result], alpha: float = ALPHA) -> dict:
    """The paper's headline claims (HEADLINES), each judged on its detailed claims' comparisons, each comparison
    counted once: the per-claim verdict (every comparison's 95% interval of the difference, as CLAIMS), and the
    family-wise one (Holm's step-down at `alpha` over every comparison of the headline claims). Also the
    per-claim verdict on the paper's own printed numbers."""
    ours, m = _judge_headline(results, alpha)
    theirs, _ = _judge_headline(paper_results(), alpha)
    for o, t in zip(ours, theirs):
        o["paper_verdict"] = t["verdict"]
    judged = [o for o in ours if o["not_judged"] is None]
    count = lambda k: {v: sum(o[k] == v for o in judged) for v in (REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE)}  # noqa: E731
    return {"alpha": alpha, "level": stats.LEVEL, "method": HOLM, "m": m,
            "family": "every comparison of the judged headline claims, each once (A - B on one metric, the "
                      "95% interval of the difference over training seeds where both rows have several)",
            "claims": ours, "judged": len(judged), "not_judged": len(ours) - len(judged),
            "counts": count("verdict"), "holm_counts": count("holm_verdict"),
            "paper_counts": count("paper_verdict")}


def distinct_comparisons(results: Mapping[str, Result]) -> tuple[int, int]:
    """(distinct comparisons over every detailed claim, how many of them two or more claims share)."""
    seen: dict[tuple, int] = {}
    for c in CLAIMS:
        for x in _run(c, results).comparisons:
            ident = comparison_id(results, x)
            seen[ident] = seen.get(ident, 0) + 1
    return len(seen), sum(v > 1 for v in seen.values())
