"""The paper's claims, each checked against our results with the 95% intervals, and against its own numbers.

    verdicts = evaluate_claims(load_results("runs/results"))   # eval/tables.py load_results
    [{"claim", "where", "paper_says", "paper_verdict", "ours", "verdict", "why"}, ...]

Rule for "A beats B" on a metric: gap = (A - B) in the better direction; tol = A's interval + B's interval.
gap > tol: reproduced; gap < -tol: not reproduced; otherwise (intervals overlap) inconclusive. A claim on
several metrics is reproduced when all are, not reproduced when any is reversed, else inconclusive.
Missing runs, or runs with fewer than 2 replications (no interval), give inconclusive.
Every claim is also run on the paper's printed numbers ("paper_verdict"): some do not hold there either.
Walkthrough: notebooks/09_ablation_tables.ipynb.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from . import paper
from .keys import ResultKey
from .tables import LABELS, Result

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
HIGHER = {"R_precision_top1", "R_precision_top2", "R_precision_top3", "MultiModality"}
LOWER = {"FID", "MM_Dist"}
PAPER_REPLICATIONS = 20        # the T2M protocol the paper follows


class Missing(Exception):
    """A claim needs results that are not there."""


@dataclass
class Outcome:
    verdict: str
    ours: str          # the numbers compared
    why: str


def paper_results() -> dict[str, Result]:
    """The paper's printed numbers as Results: per key and metric, the first table that prints it, full tables first."""
    order = (paper.COMPARISON, paper.FUSION_FULL, paper.COMPONENTS_FULL, paper.VIDEO_ENCODERS_FULL,
             paper.GUIDANCE_FULL, paper.LAMBDA_DASH, paper.LOSS, paper.FUSION, paper.COMPONENTS,
             paper.VIDEO_ENCODERS, paper.GUIDANCE)
    out: dict[str, Result] = {}
    for t in order:
        for row in t.rows:
            if row.key is None:
                continue
            r = out.setdefault(row.key, Result(row.key, {}, PAPER_REPLICATIONS, {"table": t.latex_label}))
            for m, v in row.values.items():
                r.metrics.setdefault(m, v)
    return out


def combine(verdicts) -> str:
    verdicts = list(verdicts)
    if verdicts and all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return NOT_REPRODUCED if NOT_REPRODUCED in verdicts else INCONCLUSIVE


def _get(results: Mapping[str, Result], key: str, metric: str) -> tuple[float, float]:
    r = results.get(key)
    if r is None or metric not in r.metrics:
        raise Missing(key if r is None else f"{key} ({metric})")
    return r.metrics[metric]


def _pm(results, key: str, metric: str) -> str:
    m, h = _get(results, key, metric)
    return f"{m:.3f} ± {h:.3f}"


def _few(results, *keys) -> list[str]:
    return [k for k in keys if results[k].replications < 2]


def _direction(metric: str) -> int:
    if metric in HIGHER:
        return 1
    if metric in LOWER:
        return -1
    raise ValueError(f"claims compare metrics with a better direction ({sorted(HIGHER | LOWER)}), not {metric!r}")


def compare(results, a: str, b: str, metric: str) -> tuple[str, str]:
    """Does `a` beat `b` on `metric`? -> (verdict, "FID 0.084 ± 0.012 vs 0.101 ± 0.024")."""
    (ma, ha), (mb, hb) = _get(results, a, metric), _get(results, b, metric)
    gap, tol = _direction(metric) * (ma - mb), ha + hb + 1e-9       # touching intervals count as overlapping
    verdict = REPRODUCED if gap > tol else NOT_REPRODUCED if gap < -tol else INCONCLUSIVE
    return verdict, f"{LABELS[metric]} {ma:.3f} ± {ha:.3f} vs {mb:.3f} ± {hb:.3f}"


def beats(results, a: str, b: str, metrics, context=()) -> Outcome:
    """`a` better than `b` on every metric of `metrics`; `context` metrics are reported, not voted."""
    checks = [compare(results, a, b, m) for m in metrics]
    ours = f"{a} vs {b}: " + "; ".join(t for _, t in checks)
    extra = []
    for m in context:
        try:
            extra.append(compare(results, a, b, m)[1])
        except Missing:
            pass
    if few := _few(results, a, b):
        return Outcome(INCONCLUSIVE, ours, f"fewer than 2 replications (no interval) for {', '.join(few)}")
    if results[a] is results[b]:
        return Outcome(INCONCLUSIVE, ours, f"{a} and {b} are the same run (an alias), so nothing is compared")
    why = ", ".join(f"{LABELS[m]} {v}" for m, (v, _) in zip(metrics, checks))
    return Outcome(combine(v for v, _ in checks), ours, why + (f" (context: {'; '.join(extra)})" if extra else ""))


def all_of(outcomes: list[Outcome]) -> Outcome:
    if not outcomes:
        raise Missing("no comparison available")
    if len(outcomes) == 1:
        return outcomes[0]
    return Outcome(combine(o.verdict for o in outcomes), "; ".join(f"[{o.ours}]" for o in outcomes),
                   "; ".join(f"[{o.why}]" for o in outcomes))


def any_pairs(results, pairs, metrics) -> Outcome:
    """Every (a, b) of `pairs` whose results exist must hold; at least one must exist."""
    got = []
    for a, b in pairs:
        try:
            got.append(beats(results, a, b, metrics))
        except Missing:
            continue
    if not got:
        raise Missing(" or ".join(f"{a} + {b}" for a, b in pairs))
    return all_of(got)


# ---- the claims ---------------------------------------------------------------------------------------------
def dash_lowers_fid(res):
    return beats(res, "ours_filtered", paper.fusion_key("duet"), ["FID"], context=["R_precision_top3"])


def auto_beats_cfg(res):
    return beats(res, paper.guidance_key("dropout", 0.05, 1.25), paper.CFG_KEY, ["FID", "R_precision_top3"])


def finetune_beats_zeroshot(res):
    return beats(res, "encoder:big_finetuned", "encoder:big_zeroshot", ["FID", "R_precision_top3"])


def small_close_to_big(res, metric: str = "FID"):
    """Close = not worse beyond the intervals, while the big encoder's gain over the baseline is resolved."""
    small, big, base = "encoder:small_distilled", "encoder:big_finetuned", "baseline"
    v_worse, _ = compare(res, big, small, metric)             # "big beats small" reproduced = small clearly worse
    v_gain, _ = compare(res, big, base, metric)
    ours = f"{LABELS[metric]} small {_pm(res, small, metric)}, big {_pm(res, big, metric)}, " \
           f"baseline {_pm(res, base, metric)}"
    if few := _few(res, small, big, base):
        return Outcome(INCONCLUSIVE, ours, f"fewer than 2 replications for {', '.join(few)}")
    if v_worse == REPRODUCED:
        return Outcome(NOT_REPRODUCED, ours, f"the small encoder is worse than the big one beyond the intervals ({metric})")
    if v_gain != REPRODUCED:
        return Outcome(INCONCLUSIVE, ours, "the big encoder's own gain over the baseline is within the intervals, "
                                           "so closeness says nothing")
    return Outcome(REPRODUCED, ours, f"{metric} intervals of small and big overlap (or small is better), and the "
                                     f"big encoder clearly beats the baseline")


def filtering_helps_baseline(res):
    return beats(res, "baseline_filtered", "baseline", ["FID", "MM_Dist"], context=["R_precision_top3"])


def text_only_beats_baseline(res):
    return any_pairs(res, [("ours_text_only", "baseline"), ("ours_filtered_text_only", "baseline_filtered")],
                     ["FID", "R_precision_top3"])


def video_beats_baseline(res):
    return any_pairs(res, [("ours", "baseline"), ("ours_filtered", "baseline_filtered")], ["FID", "R_precision_top3"])


def video_alone_beats_filtered_baseline(res):
    return beats(res, paper.fusion_key("concat"), "baseline_filtered", ["FID", "R_precision_top3"])


def duet_beats_add(res):
    return beats(res, paper.fusion_key("duet"), paper.fusion_key("add"), ["FID", "R_precision_top3", "MM_Dist"])


def duet_best_fusion(res):
    """DUET vs every other fusion variant of the grid's own seed (seed replicas of DUET are not rivals)."""
    duet = paper.fusion_key("duet")
    others = sorted(k for k in res if (rk := ResultKey.parse(k)) and rk.family == "fusion" and rk.seed == 0
                    and rk.variant != "duet" and res[k] is not res.get(duet))
    _get(res, duet, "FID")
    if not others:
        raise Missing("other fusion variants")
    if few := _few(res, duet, *others):
        return Outcome(INCONCLUSIVE, f"{len(others)} variants", f"fewer than 2 replications for {', '.join(few)}")
    verdicts = {k: compare(res, duet, k, "FID")[0] for k in others}
    ours = f"DUET FID {_pm(res, duet, 'FID')} vs {len(others)} other variants"
    why = "; ".join(f"{v}: " + ", ".join(f"{k.split(':', 1)[1]} {_pm(res, k, 'FID')}" for k in others
                                          if verdicts[k] == v)
                    for v in (NOT_REPRODUCED, INCONCLUSIVE) if v in verdicts.values())
    n_beaten = sum(v == REPRODUCED for v in verdicts.values())
    return Outcome(combine(verdicts.values()), ours, f"beaten beyond the intervals: {n_beaten} of {len(others)}"
                   + (f"; {why}" if why else ""))


def dropout_more_stable(res):
    """Stability = FID range (max - min) over omega per weak model; mean range of dropout vs of noise curves."""
    curves: dict[tuple[str, float], list[tuple[float, float, float]]] = {}
    for key, r in res.items():
        rk = ResultKey.parse(key)
        if rk and rk.family == "guidance" and rk.variant != "cfg" and rk.seed == 0 and "FID" in r.metrics:
            curves.setdefault((rk.variant, rk.value), []).append((rk.omega, *r.metrics["FID"]))
    curves = {k: sorted(v) for k, v in curves.items() if len(v) >= 2}
    ranges = {kind: [max(f for _, f, _ in v) - min(f for _, f, _ in v) for (k, _), v in curves.items() if k == kind]
              for kind in ("dropout", "noise")}
    if not ranges["dropout"] or not ranges["noise"]:
        raise Missing("a dropout and a noise guidance curve with >= 2 omegas each")
    halves = [h for v in curves.values() for _, _, h in v]
    tol = 2 * sum(halves) / len(halves)        # a range is a difference of two points: about two intervals
    mean = {k: sum(v) / len(v) for k, v in ranges.items()}
    gap = mean["noise"] - mean["dropout"]
    ours = "; ".join(f"{kind} {p:g}: FID range {max(f for _, f, _ in v) - min(f for _, f, _ in v):.3f} over "
                     f"{len(v)} omegas" for (kind, p), v in sorted(curves.items()))
    verdict = REPRODUCED if gap > tol else NOT_REPRODUCED if gap < -tol else INCONCLUSIVE
    return Outcome(verdict, ours, f"mean FID range dropout {mean['dropout']:.3f} vs noise {mean['noise']:.3f} "
                                  f"(resolution 2 x mean interval = {tol:.3f})")


def large_lambda_hurts(res):
    lams = sorted({rk.value for k in res if (rk := ResultKey.parse(k)) and rk.family == "lambda_dash" and not rk.seed})
    if len(lams) < 2:
        raise Missing("a lambda_DASH sweep with >= 2 values")
    small, large = paper.lambda_key(lams[0]), paper.lambda_key(lams[-1])
    return beats(res, small, large, ["FID", "R_precision_top3"])


def dash_beats_other_losses(res):
    return all_of([beats(res, "loss:dash", "loss:infonce", ["FID"]), beats(res, "loss:dash", "loss:token", ["FID"])])


@dataclass(frozen=True)
class Claim:
    claim: str
    where: str
    check: Callable[[Mapping[str, Result]], Outcome]


CLAIMS = (
    Claim("DASH lowers FID (DUET + DASH vs DUET)", "Tab. 3 / App. D.6", dash_lowers_fid),
    Claim("auto-guidance (dropout 5%, ω 1.25) beats CFG", "Tab. 5 / App. D.2", auto_beats_cfg),
    Claim("fine-tuning the video encoder beats zero-shot", "Tab. 4 / App. D.5", finetune_beats_zeroshot),
    Claim("the small distilled encoder is close to the big one (FID)", "Tab. 4 / App. D.5", small_close_to_big),
    Claim("filtering helps the baseline (FID, MM Dist)", "Tab. 1 / Tab. 3", filtering_helps_baseline),
    Claim("text-only inference (Our†) still beats the baseline", "Tab. 1", text_only_beats_baseline),
    Claim("video-conditioned training beats the baseline", "Tab. 1", video_beats_baseline),
    Claim("adding video alone (concat, no DASH) beats the filtered baseline", "Tab. 3", video_alone_beats_filtered_baseline),
    Claim("DUET beats plain element-wise add", "Tab. 2 / App. D.4", duet_beats_add),
    Claim("DUET has the lowest FID of all fusion strategies", "App. D.4", duet_best_fusion),
    Claim("dropout perturbation is more stable than noise across ω (FID range)", "App. D.2", dropout_more_stable),
    Claim("large λ_DASH hurts (largest vs smallest λ)", "App. D.1", large_lambda_hurts),
    Claim("DASH beats InfoNCE and the token-only loss (FID)", "App. D.3", dash_beats_other_losses),
)


def _run(claim: Claim, results) -> Outcome:
    try:
        return claim.check(results)
    except Missing as e:
        return Outcome(INCONCLUSIVE, "not run", f"no results for {e}")


def evaluate_claims(results: Mapping[str, Result]) -> list[dict]:
    """Every claim on our results and on the paper's numbers (see the module docstring for the rule)."""
    ref = paper_results()
    out = []
    for c in CLAIMS:
        p, o = _run(c, ref), _run(c, results)
        out.append({"claim": c.claim, "where": c.where, "paper_says": p.ours, "paper_verdict": p.verdict,
                    "paper_why": p.why, "ours": o.ours, "verdict": o.verdict, "why": o.why})
    return out
