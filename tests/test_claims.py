"""Claims judged on the interval of the difference: over training seeds when there are several, else one seed."""
import json
import math
from pathlib import Path

import pytest
from scipy import stats as st

from motionduet_lite.repro import claims, paper, tables


def row(name, fid, r3=0.7, mm=3.0, div=9.0, mmod=2.0, spread=0.01, aliases=()):
    """A result whose replications are value - spread, value, value + spread for every metric."""
    vals = {"R_precision_top1": r3 - 0.2, "R_precision_top2": r3 - 0.1, "R_precision_top3": r3, "FID": fid,
            "MM_Dist": mm, "Diversity": div, "MultiModality": mmod}
    return {"name": name, "aliases": list(aliases), "replications": 3,
            "metrics": {m: {"mean": v, "interval": 0.0, "values": [v - spread, v, v + spread]}
                        for m, v in vals.items()}}


def R(*items):
    return tables.as_results(items)


def seeded(name, fids, **kw):
    """A row and its seed replicas <name>@seed<k>, one FID per seed (seed 0 first)."""
    return [row(name if k == 0 else f"{name}@seed{k}", f, **kw) for k, f in enumerate(fids)]


def test_seed_replicas_decide_over_the_sampling_interval():
    # one seed each: a clear sampling-level win; with seeds, the training spread swallows it
    one = R(row("fusion:duet", 0.40), row("ours_filtered", 0.30))
    assert claims.dash_lowers_fid(one).verdict == "reproduced"
    assert claims.dash_lowers_fid(one).comparisons[0].basis == "single seed"
    many = R(*seeded("fusion:duet", [0.40, 1.2, 0.7]), *seeded("ours_filtered", [0.30, 1.5, 0.5]))
    c = claims.dash_lowers_fid(many).comparisons[0]
    assert c.basis == "paired over 3 seeds" and c.verdict == "inconclusive"
    ci = st.ttest_rel([0.30, 1.5, 0.5], [0.40, 1.2, 0.7]).confidence_interval(0.95)
    assert (c.diff.low, c.diff.high) == pytest.approx((ci.low, ci.high))
    assert c.effect.kind == "d_z" and c.effect.low < c.effect.value < c.effect.high


def test_a_shared_seed_effect_is_paired_away():
    duet = seeded("fusion:duet", [0.50, 1.50, 0.90, 1.20])
    ours = seeded("ours_filtered", [0.40, 1.41, 0.79, 1.12])          # always 0.08-0.11 lower
    c = claims.dash_lowers_fid(R(*duet, *ours)).comparisons[0]
    assert c.verdict == "reproduced" and c.diff.high < 0


def test_aliases_follow_their_run_to_its_replicas():
    res = R(*seeded("ours_filtered", [0.3, 0.5, 0.4], aliases=()), row("loss:infonce", 0.9), row("loss:token", 0.9))
    res["loss:dash"] = res["ours_filtered"]                           # as the grid's alias does
    assert sorted(claims.seeds_of(res, "loss:dash")) == [0, 1, 2]
    c = claims.compare(res, "loss:dash", "loss:infonce", "FID")
    assert c.basis == "3 seeds of loss:dash vs 1 of loss:infonce" and c.verdict == "reproduced"


def test_welch_when_seeds_are_not_shared():
    # seed 0 is shared, seeds 1, 2 and 3, 4 are not: fewer than 2 shared -> Welch over the seed means
    a = [row("fusion:duet", 0.5)] + [row(f"fusion:duet@seed{k}", f) for k, f in ((1, 0.6), (2, 0.55))]
    b = [row("fusion:add", 0.9)] + [row(f"fusion:add@seed{k}", f) for k, f in ((3, 1.0), (4, 0.95))]
    c = claims.compare(R(*a, *b), "fusion:duet", "fusion:add", "FID")
    assert c.basis == "unpaired, 3 and 3 seeds" and c.effect.kind == "g"
    ci = st.ttest_ind([0.5, 0.6, 0.55], [0.9, 1.0, 0.95], equal_var=False).confidence_interval(0.95)
    assert (c.diff.low, c.diff.high) == pytest.approx((ci.low, ci.high))


def test_duet_best_fusion_counts_variants_not_seed_replicas():
    items = [*seeded("fusion:duet", [0.2, 0.25, 0.3]), row("fusion:add", 0.9), row("fusion:concat", 0.8)]
    o = claims.duet_best_fusion(R(*items))
    assert "vs 2 others" in o.ours and "of 2" in o.why and "seed" not in o.ours.split("vs")[1]
    assert {c.b for c in o.comparisons} == {"fusion:add", "fusion:concat"}


def test_diversity_is_judged_by_the_distance_to_real():
    base = [row("real_filtered", 0.0, div=9.5), row("guidance:cfg", 0.3, div=8.5, mmod=1.0)]
    auto = row("ours_filtered", 0.3, div=9.4, mmod=2.0, aliases=[paper.guidance_key("dropout", 0.05, 1.25)])
    o = claims.auto_keeps_diversity(R(*base, auto))
    assert o.verdict == "reproduced" and {c.metric for c in o.comparisons} == {"MultiModality", "Diversity"}
    div = next(c for c in o.comparisons if c.metric == "Diversity")
    assert div.diff.mean == pytest.approx(abs(9.4 - 9.5) - abs(8.5 - 9.5))
    # overshooting Real by more is worse, even though the number is larger
    far = row("ours_filtered", 0.3, div=11.0, mmod=2.0, aliases=[paper.guidance_key("dropout", 0.05, 1.25)])
    assert claims.auto_keeps_diversity(R(*base, far)).verdict == "not reproduced"


def test_tab3_steps_each_on_three_metrics():
    res = R(row("baseline", 0.9, 0.6, 3.5), row("baseline_filtered", 0.8, 0.62, 3.4),
            row("fusion:concat", 0.85, 0.64, 3.3), row("fusion:duet", 0.5, 0.7, 3.2),
            row("ours_filtered", 0.45, 0.71, 3.1))
    steps = [c for c in claims.CLAIMS if c.claim.startswith("Tab. 3 step")]
    assert len(steps) == 4 and all(c.metrics == claims.TAB3 for c in steps)
    got = {c.claim.split("(")[0].strip(): c.check(res).verdict for c in steps}
    assert got["Tab. 3 step + Video"] == "not reproduced"            # FID 0.85 vs 0.8: worse
    assert got["Tab. 3 step + DUET"] == "reproduced"


def test_every_claim_names_metrics_direction_and_test():
    out = claims.evaluate_claims({})
    assert len(out) == len(claims.CLAIMS) >= 19
    for c in out:
        assert c["metrics"] and c["direction"] and c["test"] and c["basis"] == "none"


def test_paper_intervals_become_t_half_widths():
    ref = claims.paper_results()
    m, h = ref["ours"].metrics["FID"]
    assert m == 0.179 and h == pytest.approx(0.024 / 1.96 * math.sqrt(20 / 19) * 2.093024, rel=1e-5)


def test_headline_counts():
    v = claims.evaluate_claims(R(row("fusion:duet", 0.4), row("fusion:add", 0.9, 0.6, 3.5)))
    h = claims.headline(v)
    assert h["claims"] == len(claims.CLAIMS)
    assert h["reproduced"] + h["not reproduced"] + h["inconclusive"] == h["claims"]
    assert h["reproduced"] >= 1 and h["not run"] == h["claims"] - 2    # duet vs add, best fusion


def test_basis_kind_reads_every_seed_basis():
    """The README headline's count: a claim is judged "on training seeds" when every comparison is over seeds
    (paired, unpaired, or a per-seed gap such as the stability claim's), "partly" when one row has one seed."""
    from motionduet_lite.repro.report import basis_kind

    def v(*bases):
        return {"comparisons": [{"basis": b} for b in bases]}
    assert basis_kind(v("paired over 5 seeds", "unpaired, 5 and 3 seeds")) == "seeds"
    assert basis_kind(v("over 5 seeds")) == "seeds"
    assert basis_kind(v("paired over 5 seeds", "5 seeds of a vs 1 of b")) == "partly"
    assert basis_kind(v("single seed", "single seed")) == "single seed"
    assert basis_kind(v("same run")) == "none"


# ---- the headline claims ---------------------------------------------------------------------------------------
def test_p_values_read_off_the_intervals_are_the_t_tests():
    duet, ours = [0.40, 1.2, 0.7, 0.9], [0.30, 1.05, 0.62, 0.86]
    c = claims.compare(R(*seeded("fusion:duet", duet), *seeded("ours_filtered", ours)), "ours_filtered",
                       "fusion:duet", "FID")
    assert claims.p_value(c.diff) == pytest.approx(st.ttest_rel(ours, duet).pvalue, rel=1e-9)
    assert (claims.p_value(c.diff) < claims.ALPHA) == c.diff.excludes_zero()
    a = [row("fusion:duet", 0.5)] + [row(f"fusion:duet@seed{k}", f) for k, f in ((1, 0.6), (2, 0.55))]
    b = [row("fusion:add", 0.9)] + [row(f"fusion:add@seed{k}", f) for k, f in ((3, 1.0), (4, 0.95))]
    w = claims.compare(R(*a, *b), "fusion:duet", "fusion:add", "FID")
    assert claims.p_value(w.diff) == pytest.approx(
        st.ttest_ind([0.5, 0.6, 0.55], [0.9, 1.0, 0.95], equal_var=False).pvalue, rel=1e-9)
    assert claims.p_value(None) is None and claims.p_value(claims.stats.Interval(0.3, None, 1)) is None


def test_holm_step_down():
    assert claims.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert claims.holm([0.2, None, 0.01]) == [pytest.approx(0.2), None, pytest.approx(0.02)]   # m = 2
    assert claims.holm([0.6, 0.7]) == pytest.approx([1.0, 1.0])


def test_every_headline_claim_maps_onto_detailed_claims():
    assert [h.tag for h in claims.HEADLINES] == list("abcdef")
    for h in claims.HEADLINES:
        assert all(name in claims.CLAIM_BY_NAME for name in h.claims), h.tag
        assert (h.not_judged is None) == bool(h.claims) == (h.primary is not None), h.tag
    out = claims.evaluate_headline({})
    assert all(c["not_run"] and c["verdict"] == "inconclusive" for c in out["claims"] if c["tag"] != "f")
    assert out["claims"][-1]["verdict"] == "not judged" and out["m"] == 0


def test_a_comparison_two_detailed_claims_share_counts_once():
    res = R(*seeded("fusion:duet", [0.50, 1.50, 0.90, 1.20], r3=0.70, mm=3.2),
            *seeded("ours_filtered", [0.40, 1.41, 0.79, 1.12], r3=0.70, mm=3.2))
    dash = claims.evaluate_headline(res)["claims"][2]
    assert dash["tag"] == "c" and [x["metric"] for x in dash["comparisons"]] == ["FID", "R_precision_top3", "MM_Dist"]
    # FID: reproduced (always lower); R@3 and MM Dist: no difference at all (half 0, mean 0) -> inconclusive
    assert dash["counts"] == {"reproduced": 1, "not reproduced": 0, "inconclusive": 2}
    assert dash["verdict"] == "inconclusive" and dash["primary"]["metric"] == "FID"
    t = st.ttest_rel([0.40, 1.41, 0.79, 1.12], [0.50, 1.50, 0.90, 1.20])
    assert dash["primary"]["p"] == pytest.approx(t.pvalue)


COMMITTED = Path(__file__).resolve().parent.parent / "results" / "lite" / "runs" / "results"
FIGURES = Path(__file__).resolve().parent.parent / "figures"


@pytest.fixture(scope="module")
def committed():
    return tables.load_results(COMMITTED)


def test_committed_headline_counts_each_comparison_once_and_holm_is_stricter(committed):
    h = claims.evaluate_headline(committed)
    ids = [(c["tag"], claims._canon(committed, x["a"]), claims._canon(committed, x["b"]), x["metric"])
           for c in h["claims"] for x in c["comparisons"]]
    assert len({i[1:] for i in ids}) == len(ids) == h["m"]              # one comparison, one claim, once
    dash = [i for i in ids if i[1:] == ("ours_filtered", "fusion:duet", "FID")]
    assert dash == [("c", "ours_filtered", "fusion:duet", "FID")]       # DASH claim and Tab. 3 step: counted once
    detailed = {v["claim"]: v for v in claims.evaluate_claims(committed)}
    for c in h["claims"]:
        if c["not_judged"]:
            continue
        assert c["verdict"] == claims.combine(detailed[n]["verdict"] for n in c["claims"]), c["tag"]
        for x in c["comparisons"]:
            assert x["holm_verdict"] in (x["verdict"], "inconclusive")     # Holm only ever withdraws a verdict
            assert x["p_holm"] >= x["p"]
    assert sum(h["counts"].values()) == h["judged"] == 5 and h["alpha"] == 0.05


def test_committed_tables_print_what_the_claims_compare(committed):
    """Every table row of ours is the mean over training seeds, so a claim's paired difference is the difference
    of the two rows the tables print (Diversity aside: the claims take the distance to Real seed by seed)."""
    means = {}
    for path in FIGURES.glob("table_*.json"):
        for r in json.loads(path.read_text())["rows"]:
            if r["source"] == "ours" and not r.get("detail") and r.get("interval_over") == "seeds":
                means.setdefault(r["key"], (r["seeds"], {m: c["mean"] for m, c in r["cells"].items()}))
    checked = 0
    for v in json.loads((FIGURES / "claims.json").read_text()):
        for x in v["comparisons"]:
            if x["metric"] in ("Diversity", "FID range") or x["a"] not in means or x["b"] not in means:
                continue
            (na, a), (nb, b) = means[x["a"]], means[x["b"]]
            assert x["basis"] == f"paired over {na} seeds" and na == nb
            assert a[x["metric"]] - b[x["metric"]] == pytest.approx(x["diff"]["mean"], abs=1e-12), (v["claim"], x)
            checked += 1
    assert checked >= 30
    # the example that disagreed when the tables printed seed 0: fine-tuning wins on FID in the table too
    js = json.loads((FIGURES / "table_video_encoders_full.json").read_text())
    fid = {r["label"]: r["cells"]["FID"]["mean"] for r in js["rows"] if r["source"] == "ours" and not r["detail"]}
    assert fid["VIT-G with fine-turing"] < fid["VIT-G without fine-turing"]
