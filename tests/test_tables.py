"""Tables regenerate from stored results, the paper's numbers are transcribed exactly, claims follow the rule."""
import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite.repro import claims, paper, regenerate, tables

SOURCE = Path(__file__).resolve().parents[2] / "shared" / "seed" / "000_065bc7d488140574.txt"
NUM = re.compile(r"(\d*\.\d+)\^\{\\pm\s*(\d*\.\d+)\}")


def cells_of(latex_row: str) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in NUM.findall(latex_row)]


def paper_cells(row: paper.PaperRow, metrics) -> list[tuple[float, float]]:
    return [row.values[m] for m in metrics if m in row.values]


def row_of(table: paper.PaperTable, label: str) -> paper.PaperRow:
    return next(r for r in table.rows if r.label == label)


# lines copied verbatim from the LaTeX source
LATEX_ROWS = [
    (paper.COMPARISON, "Our", r"Our       & $\secondbest{0.497^{\pm.003}}$ & $\secondbest{0.698^{\pm.003}}$   & "
     r"$\secondbest{0.795^{\pm.003}}$ &  $\secondbest{0.179^{\pm 0.024}}$  & $3.154^{\pm.010}$  & "
     r"$\best{9.532^{\pm.080}}$ &  $\thirdbest{2.496^{\pm.018}}$  \\"),
    (paper.COMPARISON, "Baseline", r"Baseline \cite{chen2023executing}  & $0.481^{\pm.003}$ & $0.673^{\pm.003}$ & "
     r"$0.772^{\pm.002}$ & $0.473^{\pm.013}$ & $3.196^{\pm.010}$ & $9.724^{\pm.082}$ & $2.413^{\pm.079}$  \\"),
    (paper.FUSION_FULL, "Hadamard + FFT + DMM", r"\hspace*{2em} + DMM      & $0.438^{\pm.003}$ & $0.623^{\pm.003}$ & "
     r"$0.727^{\pm.003}$ & $0.280^{\pm.012}$ & $3.311^{\pm.010}$ & $9.901^{\pm.071}$ & $2.347^{\pm.071}$ \\"),
    (paper.FUSION_FULL, "+ Conv (DUET)", r"\hspace*{1em}+ Conv (DUET)  &\bm{$0.473^{\pm.003}$}&\bm{$0.664^{\pm.003}$} "
     r"&\bm{$0.755^{\pm.003}$} & \bm{$0.101^{\pm.024}$} &\bm{$3.087^{\pm.010}$} & \bm{$9.472^{\pm.071}$} & "
     r"$2.460^{\pm.071}$ \\"),
    (paper.FUSION, "+ Identity", r"\hspace*{1em}+ Identity     & $0.752^{\pm.003}$ & $0.147^{\pm.012}$ & "
     r"$3.124^{\pm.010}$ \\"),
    (paper.LAMBDA_DASH, "λ = 300", r"300   & $0.039^{\pm.003}$ & $0.058^{\pm.003}$ & $0.099^{\pm.003}$ & "
     r"$14.676^{\pm.012}$ & $7.320^{\pm.010}$ & $5.832^{\pm.071}$ & $2.953^{\pm.018}$ \\"),
    (paper.GUIDANCE_FULL, "D2 10%, ω 1.75", r"& 1.75  & $0.469^{\pm.003}$ & $0.661^{\pm.004}$ & $0.753^{\pm.003}$ & "
     r"$0.323^{\pm.021}$ & $3.085^{\pm.010}$ & $9.485^{\pm.073}$ & $2.570^{\pm.068}$ \\"),
    (paper.GUIDANCE, "ε1 10%, ω 1.00", r"& 1.00 & $0.737^{\pm.004}$ & $0.134^{\pm.022}$ & $3.103^{\pm.012}$ \\"),
    (paper.LOSS, "DASH Loss", r"DASH Loss       & $0.474^{\pm.003}$ & $0.668^{\pm.003}$ & $0.762^{\pm.003}$ & "
     r"$0.084^{\pm.012}$ & $3.089^{\pm.010}$ & $9.527^{\pm.071}$ & $2.576^{\pm.071}$ \\"),
    (paper.COMPONENTS_FULL, "Real", r"Real       & $0.511^{\pm.003}$ & $0.703^{\pm.003}$ & $0.797^{\pm.003}$ & "
     r"$0.002^{\pm.000}$ & $2.974^{\pm.008}$ & $9.503^{\pm.065}$ & -- \\"),
    (paper.VIDEO_ENCODERS_FULL, "VIT-B with fine-turing", r"VIT-B with fine-turing    & $0.486^{\pm.003}$ & "
     r"$0.679^{\pm.003}$ & $0.782^{\pm.003}$ & $0.182^{\pm.012}$ & $3.178^{\pm.010}$ & $9.574^{\pm.071}$ & "
     r"$2.438^{\pm.071}$ \\"),
]


@pytest.mark.parametrize("table,label,latex", LATEX_ROWS, ids=[f"{t.name}:{l}" for t, l, _ in LATEX_ROWS])
def test_paper_rows_equal_latex_lines(table, label, latex):
    assert paper_cells(row_of(table, label), table.metrics) == cells_of(latex)


def _source_tables() -> dict[str, list[list[tuple[float, float]]]]:
    text = SOURCE.read_text(encoding="utf-8")
    out = {}
    for env in re.findall(r"\\begin\{table\*?\}(.*?)\\end\{table\*?\}", text, re.S):
        label = re.search(r"\\label\{([^}]*)\}", env)[1]
        if label == "tab:Hyperparameters_2" and "multirow{5}" in env:
            label += ":full"                   # the paper uses this label twice
        out[label] = [cells_of(r) for r in env.split(r"\\") if cells_of(r)]
    return out


@pytest.mark.skipif(not SOURCE.is_file(), reason="paper LaTeX source (../shared/seed) not present")
def test_every_table_matches_the_source_row_for_row():
    """Each transcribed row appears in its LaTeX table, and each distinct LaTeX row is transcribed once."""
    src = _source_tables()
    for t in paper.METRIC_TABLES:
        label = t.latex_label + (":full" if t is paper.GUIDANCE_FULL else "")
        theirs = {tuple(r) for r in src[label]}
        ours = [tuple(paper_cells(r, t.metrics)) for r in t.rows]
        assert set(ours) == theirs, f"{t.name}: missing {theirs - set(ours)}, extra {set(ours) - theirs}"
        assert len(ours) == len(set(ours)), f"{t.name}: a row is transcribed twice"
    text = SOURCE.read_text(encoding="utf-8")
    for module, component, printed, count in paper.PARAMS:
        assert f"{module.replace('_', chr(92) + '_')} & {component} & {printed}" in text
        assert float(printed.split()[0]) * 1e6 == pytest.approx(count)
    for s in ("0.092 seconds", "199.61 poses per second", "7960 GFLOPs", "7932 GMACs"):
        assert s in text
    assert [paper.INFERENCE[k] for k in ("aits_s", "poses_per_s", "gflops", "gmacs")] == [0.092, 199.61, 7960, 7932]


def test_names_match_the_other_modules():
    from motionduet_lite.eval import protocol
    from motionduet_lite.models import fusion
    assert paper.METRICS == protocol.METRICS
    keys = {r.key for t in paper.METRIC_TABLES for r in t.rows if r.key and r.key.startswith("fusion:")}
    assert {k.split(":", 1)[1] for k in keys} <= set(fusion.FUSIONS)
    assert len(keys) == 15                     # every variant of the paper's fusion table except the baseline


def metrics(fid, r3=0.7, mm=3.0, h=0.01, mmod=True):
    m = {"R_precision_top1": {"mean": r3 - 0.2, "interval": h}, "R_precision_top2": {"mean": r3 - 0.1, "interval": h},
         "R_precision_top3": {"mean": r3, "interval": h}, "FID": {"mean": fid, "interval": h, "values": [fid - h, fid, fid + h]},
         "MM_Dist": {"mean": mm, "interval": h}, "Diversity": {"mean": 9.0, "interval": h}}
    if mmod:
        m["MultiModality"] = {"mean": 2.0, "interval": h}
    return m


def result(name, fid, r3=0.7, mm=3.0, h=0.01, n=3, aliases=(), mmod=True):
    return {"name": name, "aliases": list(aliases), "setting": {"profile": "test"}, "replications": n,
            "metrics": metrics(fid, r3, mm, h, mmod)}


def write_fake_results(root: Path):
    items = [
        result("real", 0.0, 0.8, 2.9, mmod=False), result("real_filtered", 0.0, 0.78, 2.9, mmod=False),
        result("baseline", 0.9, 0.60, 3.5), result("baseline_filtered", 0.8, 0.62, 3.4),
        result("ours", 0.321, 0.75, 3.1, h=0.045, aliases=["encoder:big_finetuned"]),
        result("fusion:add", 0.6, 0.65, 3.3), result("fusion:duet", 0.5, 0.70, 3.2),
        result("ours_filtered", 0.45, 0.71, 3.2, h=0.2, aliases=["loss:dash", "lambda_dash:0.1"]),
        result("lambda_dash:1000", 3.0, 0.3, 5.0),
    ]
    for i, d in enumerate(items):
        (root / f"{i:02d}.json").write_text(json.dumps(d))
    (root / "sub").mkdir()
    (root / "sub" / "params.json").write_text(json.dumps({"kind": "params", "name": "params", "modules": [
        {"module": "denoiser", "component": "Denoiser", "params": 1234567, "trainable": True},
        {"module": "denoiser.fusion", "component": "FusionModule", "params": 1000, "trainable": True},
        {"module": "video_encoder_small", "component": "ViT", "params": 55000, "trainable": False}]}))
    (root / "sub" / "inference.json").write_text(json.dumps(
        {"kind": "inference", "name": "inference", "aits_s": 0.5, "poses_per_s": 280.0, "device": "CPU"}))


def test_regenerate_all_from_stored_results(tmp_path):
    res_dir, out = tmp_path / "results", tmp_path / "figures"
    res_dir.mkdir()
    write_fake_results(res_dir)
    summary = regenerate.regenerate_all(res_dir, out)
    assert {"comparison", "fusion", "fusion_full", "components", "components_full", "video_encoders",
            "lambda_dash", "loss", "params", "inference"} <= set(summary["built"])
    assert {"guidance", "guidance_full"} <= set(summary["skipped"])
    for name in summary["built"]:
        for ext in ("md", "tex", "csv", "json"):
            assert (out / f"table_{name}.{ext}").stat().st_size > 0
    # totals count a module once, not again through its parts (denoiser.fusion is inside denoiser)
    assert "ours: 1.23 M trainable, 0.055 M frozen" in (out / "table_params.md").read_text()
    (out / "table_guidance.md").write_text("stale")           # from an earlier run that had guidance results
    regenerate.regenerate_all(res_dir, out)
    assert not (out / "table_guidance.md").exists()
    index = (out / "tables.md").read_text()
    assert "**skipped** `guidance`" in index and "DASH lowers FID" in index
    md = (out / "table_comparison.md").read_text()
    # the paper's numbers exactly as printed, and ours beside them (FID: the t interval of its stored
    # replications 0.276, 0.321, 0.366 = 4.303 * 0.045 / sqrt(3), not the file's "interval")
    for s in ("0.179 ± 0.024", "0.473 ± 0.013", "9.503 ± 0.000", "1.067 ± 0.024", "0.321 ± 0.112",
              "ours (n=1 seed; sampling, n=3)", "ours (test motions; sampling, n=3)"):
        assert s in md, s
    assert "14.676 ± 0.012" in (out / "table_lambda_dash.md").read_text()
    assert "lambda_dash:1000" in (out / "table_lambda_dash.md").read_text()       # our extra sweep point
    assert r"$0.101^{\pm 0.024}$" in (out / "table_fusion.tex").read_text()
    assert r"\toprule" in (out / "table_fusion.tex").read_text()
    assert "953 M" in (out / "table_params.md").read_text() and "1.23 M" in (out / "table_params.md").read_text()
    assert "199.61" in (out / "table_inference.md").read_text()
    rows = list(csv.DictReader(io.StringIO((out / "table_comparison.csv").read_text())))
    our_paper = next(r for r in rows if r["row"] == "Our" and r["source"] == "paper")
    ours = next(r for r in rows if r["row"] == "Our" and r["source"] == "ours")
    assert float(our_paper["FID"]) == 0.179 and float(our_paper["FID_interval"]) == 0.024
    assert float(ours["FID"]) == 0.321 and ours["key"] == "ours"
    js = json.loads((out / "table_components.json").read_text())
    dash = [r for r in js["rows"] if r["label"] == "+ DASH Loss"]
    assert [r["source"] for r in dash] == ["paper", "ours"] and dash[0]["cells"]["FID"]["mean"] == 0.084
    assert js["paper_notes"] == paper.PAPER_NOTES["components"]
    verdicts = {v["claim"]: v for v in json.loads((out / "claims.json").read_text())}
    assert verdicts["DUET beats plain element-wise add"]["verdict"] == "reproduced"
    assert verdicts["DASH lowers FID (DUET + DASH vs DUET)"]["verdict"] == "inconclusive"     # h = 0.2 overlaps
    assert verdicts["large λ_DASH hurts (largest vs smallest λ)"]["verdict"] == "reproduced"
    assert verdicts["auto-guidance (dropout 5%, ω 1.25) beats CFG"]["ours"] == "not run"
    # the headline claims: one verdict each, written beside the claims; no convergence study here, no DASH sentence
    head = json.loads((out / "headline.json").read_text())
    assert [c["tag"] for c in head["claims"]] == list("abcdef") and head["dash"] is None
    by_tag = {c["tag"]: c for c in head["claims"]}
    assert by_tag["b"]["verdict"] == "inconclusive"           # DUET beats add, but the concat step is not run
    assert by_tag["d"]["not_run"] and by_tag["f"]["verdict"] == "not judged"
    assert "## Every comparison, once" in (out / "headline.md").read_text()
    assert (out / "readme_headline.md").read_text() in (out / "headline.md").read_text()
    assert "[headline.md](headline.md)" in index


def R(*items):
    return tables.as_results(items)


def test_verdicts_on_constructed_cases():
    # FID replications fid - h, fid, fid + h: a t interval of 4.30 h / sqrt(3) each, Welch on the difference
    base = result("fusion:add", 0.50, h=0.01)
    assert claims.duet_beats_add(R(result("fusion:duet", 0.40, 0.75, 2.9), base)).verdict == "reproduced"
    # FID difference inside its interval, others resolved -> inconclusive
    assert claims.duet_beats_add(R(result("fusion:duet", 0.49, 0.75, 2.9), base)).verdict == "inconclusive"
    # FID reversed beyond the interval -> not reproduced, even though the other metrics improve
    assert claims.duet_beats_add(R(result("fusion:duet", 0.60, 0.75, 2.9), base)).verdict == "not reproduced"
    # one replication (stored values ignored when fewer than 2): no interval, no verdict
    one = result("fusion:duet", 0.40, 0.75, 2.9, n=1)
    for m in one["metrics"].values():
        m.pop("values", None)
    assert claims.duet_beats_add(R(one, base)).verdict == "inconclusive"
    # a run aliased to both sides compares nothing
    same = R(result("fusion:duet", 0.4, aliases=["fusion:add"]))
    assert claims.duet_beats_add(same).verdict == "inconclusive" and "same run" in claims.duet_beats_add(same).why
    # printed ± only (no values): the halves add in quadrature
    c = claims.compare(R(result("a", 0.5, r3=0.8), result("b", 0.5, r3=0.7)), "a", "b", "R_precision_top3")
    assert c.verdict == "reproduced" and c.diff.half == pytest.approx(math.hypot(0.01, 0.01))
    assert c.basis == "single seed"
    c = claims.compare(R(result("a", 0.5, r3=0.6), result("b", 0.5, r3=0.7)), "a", "b", "R_precision_top3")
    assert c.verdict == "not reproduced"
    c = claims.compare(R(result("a", 0.5, r3=0.71), result("b", 0.5, r3=0.7)), "a", "b", "R_precision_top3")
    assert c.verdict == "inconclusive"                                   # 0.01 < sqrt(2) * 0.01
    with pytest.raises(ValueError, match="better direction"):
        claims.compare(R(result("a", 0.8), result("b", 0.7)), "a", "b", "Precision")
    with pytest.raises(ValueError, match="distance to a Real row"):
        claims.compare(R(result("a", 0.8), result("b", 0.7)), "a", "b", "Diversity")


def test_close_and_stability_and_lambda():
    big, base = result("encoder:big_finetuned", 0.30), result("baseline", 0.90)
    assert claims.small_close_to_big(R(result("encoder:small_distilled", 0.31), big, base)).verdict == "reproduced"
    assert claims.small_close_to_big(R(result("encoder:small_distilled", 0.50), big, base)).verdict == "not reproduced"
    assert claims.small_close_to_big(R(result("encoder:small_distilled", 0.31), big,
                                       result("baseline", 0.305))).verdict == "inconclusive"
    flat, wild = [0.10, 0.11, 0.10], [0.10, 0.60, 0.20]
    sweep = lambda d, n: [result(paper.guidance_key(k, 0.05, w), f) for k, fs in (("dropout", d), ("noise", n))
                          for w, f in zip((0.75, 1.0, 1.25), fs)]
    assert claims.dropout_more_stable(R(*sweep(flat, wild))).verdict == "reproduced"
    assert claims.dropout_more_stable(R(*sweep(wild, flat))).verdict == "not reproduced"
    assert claims.dropout_more_stable(R(*sweep(flat, flat))).verdict == "inconclusive"
    lam = R(result(paper.lambda_key(0.1), 0.2, 0.7), result(paper.lambda_key(10), 2.0, 0.3))
    assert claims.large_lambda_hurts(lam).verdict == "reproduced"


def test_seeds_table_gives_the_interval_over_seeds_beside_each_seeds_sampling_interval(tmp_path):
    from scipy import stats as st
    items = [result("fusion:duet", 0.4), result("fusion:duet@seed1", 0.6), result("fusion:duet@seed2", 0.9),
             result("fusion:add", 0.5)]
    t = tables.seeds_table(R(*items))
    assert [r.label for r in t.rows] == ["fusion:duet: over 3 seeds", "fusion:duet, seed 0", "fusion:duet, seed 1",
                                         "fusion:duet, seed 2"]
    over = t.rows[0].cells["FID"]
    assert over.mean == pytest.approx(0.6333333)
    assert over.interval == pytest.approx(st.t.ppf(0.975, 2) * np.std([0.4, 0.6, 0.9], ddof=1) / np.sqrt(3))
    assert t.rows[1].cells["FID"].interval == pytest.approx(st.t.ppf(0.975, 2) * 0.01 / np.sqrt(3))   # fid -+ h
    assert tables.seeds_table(R(result("fusion:add", 0.5))) is None


def test_our_rows_are_the_mean_over_training_seeds_with_each_seed_in_the_csv_and_json():
    from scipy import stats as st
    items = [result("real_filtered", 0.0, 0.78, 2.9, mmod=False), result("fusion:duet", 0.4),
             result("fusion:duet@seed1", 0.6), result("fusion:duet@seed2", 0.9), result("fusion:add", 0.5)]
    t = tables.fusion_full_table(R(*items))
    duet = [r for r in t.rows if r.source == "ours" and r.label == "+ Conv (DUET)"]
    assert [(r.seeds, r.seed, r.detail, r.interval) for r in duet] == [
        (3, None, False, "seeds"), (None, 0, True, "sampling"), (None, 1, True, "sampling"),
        (None, 2, True, "sampling")]
    mean = duet[0].cells["FID"]
    assert mean.mean == pytest.approx(np.mean([0.4, 0.6, 0.9]))
    assert mean.interval == pytest.approx(st.t.ppf(0.975, 2) * np.std([0.4, 0.6, 0.9], ddof=1) / np.sqrt(3))
    assert [r.key for r in duet[1:]] == ["fusion:duet", "fusion:duet@seed1", "fusion:duet@seed2"]
    md, tex = tables.to_markdown(t), tables.to_latex(t)
    assert "| + Conv (DUET) | ours (n=3 seeds) | 0.500 ± 0.000 |" in md                     # R@1 0.5 at every seed
    assert f"| {mean.mean:.3f} ± {mean.interval:.3f} |" in md
    assert "seed 1" not in md and "seed 1" not in tex                 # the per-seed lines: CSV and JSON only
    add = next(r for r in t.rows if r.source == "ours" and r.key == "fusion:add")
    assert (add.seeds, add.seed, add.interval) == (1, 0, "sampling")
    assert "| ours (n=1 seed; sampling, n=3) |" in md                   # one seed: its sampling interval, said so
    rows = list(csv.DictReader(io.StringIO(tables.to_csv(t))))
    lines = [r for r in rows if r["row"] == "+ Conv (DUET)" and r["source"] == "ours"]
    assert [(r["seeds"], r["seed"], r["interval_over"]) for r in lines] == [
        ("3", "", "seeds"), ("", "0", "sampling"), ("", "1", "sampling"), ("", "2", "sampling")]
    assert float(lines[2]["FID"]) == 0.6
    js = [r for r in tables.to_json(t)["rows"] if r["label"] == "+ Conv (DUET)" and r["source"] == "ours"]
    assert [r["detail"] for r in js] == [False, True, True, True] and js[0]["seeds"] == 3
    assert any(n.startswith("ours: the mean over training seeds") for n in t.notes)


def test_claims_on_the_papers_own_numbers():
    v = {c["claim"]: c["paper_verdict"] for c in claims.evaluate_claims({})}
    assert v["auto-guidance (dropout 5%, ω 1.25) beats CFG"] == "reproduced"
    assert v["DASH lowers FID (DUET + DASH vs DUET)"] == "inconclusive"          # 0.084 ± .012 vs 0.101 ± .024
    assert v["dropout perturbation is more stable than noise across ω (FID range)"] == "not reproduced"
    assert v["DUET has the lowest FID of all fusion strategies"] == "inconclusive"
    assert v["Tab. 3 step + Filtering (baseline_filtered vs baseline)"] == "not reproduced"   # R@3 .772 -> .734
    assert all(c["verdict"] == "inconclusive" and c["ours"] == "not run" for c in claims.evaluate_claims({}))


def test_bad_results_give_clear_errors(tmp_path):
    bad = result("x", 0.1)
    bad["metrics"]["FID"]["mean"] = math.nan
    with pytest.raises(ValueError, match="FID mean: expected a finite number"):
        tables.parse_result(bad)
    bad = result("x", 0.1)
    del bad["metrics"]["MM_Dist"]
    with pytest.raises(ValueError, match=r"missing metrics \['MM_Dist'\]"):
        tables.parse_result(bad)
    bad = result("x", 0.1)
    bad["metrics"]["fid"] = bad["metrics"].pop("FID")
    with pytest.raises(ValueError, match="unknown metrics"):
        tables.parse_result(bad)
    bad = result("x", 0.1)
    bad["metrics"]["FID"] = {"mean": 0.1, "ci95": 0.01}
    with pytest.raises(ValueError, match="'interval'"):
        tables.parse_result(bad)
    with pytest.raises(ValueError, match="replications"):
        tables.parse_result({**result("x", 0.1), "replications": 0})
    with pytest.raises(ValueError, match="claimed by both"):
        R(result("ours", 0.1), result("other", 0.2, aliases=["ours"]))
    with pytest.raises(FileNotFoundError, match="result JSON"):
        regenerate.regenerate_all(tmp_path / "nowhere", tmp_path / "out")
    with pytest.raises(ValueError, match="must not be inside"):
        regenerate.regenerate_all(tmp_path, tmp_path / "figures")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        tables.load_results(tmp_path)


def test_protocol_output_round_trip(tmp_path):
    rows = {"Real": {m: {"mean": 0.5, "interval": 0.0, "values": [0.5, 0.5]} for m in tables.REQUIRED},
            "DUET": metrics(0.3)}
    tables.save_protocol_results(tmp_path, {"protocol": {"replications": 2}, "rows": rows},
                                 names={"Real": "real_filtered", "DUET": "fusion:duet"}, setting={"profile": "t"})
    res = tables.load_results(tmp_path)
    assert set(res) == {"real_filtered", "fusion:duet"} and res["fusion:duet"].replications == 2
    assert res["fusion:duet"].metrics["FID"] == pytest.approx((0.3, 4.302653 * 0.01 / math.sqrt(3)))
    assert res["fusion:duet"].metrics["MM_Dist"] == (3.0, 0.01)           # no values stored: as written
    assert res["fusion:duet"].setting == {"profile": "t", "protocol": {"replications": 2}}
    t = tables.fusion_table(res)
    ours = [r for r in t.rows if r.source == "ours"]
    assert [r.key for r in ours] == ["real_filtered", "fusion:duet"]
    assert any("not run" in n and "fusion:add" in n for n in t.notes)
    assert tables.guidance_table(res) is None                  # only Real-filtering: nothing of ours to show
