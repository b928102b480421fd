"""The numbers of the README and of docs/findings.md are the ones the committed files give.

The README carries the short headline table (a generated block) and few other numbers: each one outside a generated
block is found in a committed file (test_every_number_of_the_readme_comes_from_a_committed_file). docs/findings.md
carries the generated headline, claims and protocol blocks and the studies' generated sentences, each checked here
against the committed JSON it comes from; docs/reproduce.md's stage table is checked against the stage log.
"""
import importlib
import json
import re
from pathlib import Path

import pytest

from motionduet_lite import io as mio
from motionduet_lite.repro import claims, report, tables

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "results" / "lite" / "runs" / "results"
README = REPO / "README.md"


CONVERGENCE = REPO / "results" / "lite" / "convergence.json"
FINDINGS = REPO / "docs" / "findings.md"
REPRODUCE = REPO / "docs" / "reproduce.md"


def findings() -> str:
    """docs/findings.md with its whitespace collapsed (sentences wrap across lines there)."""
    return " ".join(FINDINGS.read_text().split())


@pytest.fixture(scope="module")
def committed():
    results = tables.load_results(RESULTS)
    return results, claims.evaluate_claims(results)


def test_readme_blocks_are_generated_from_the_committed_results(committed):
    results, verdicts = committed
    blocks = report.readme_blocks(results, verdicts, mio.load_json(CONVERGENCE))
    assert set(blocks) == {"headline", "verdicts", "claims", "protocol"}
    rerun = "run `motionduet-lite tables --profile lite --results results/lite/runs/results`"
    assert report.stale_blocks(README, {"verdicts": blocks["verdicts"]}) == [], f"README is stale: {rerun}"
    others = {k: v for k, v in blocks.items() if k != "verdicts"}
    assert report.stale_blocks(FINDINGS, others) == [], f"docs/findings.md is stale: {rerun}"
    for name, body in blocks.items():
        assert (REPO / "figures" / f"readme_{name}.md").read_text() == body
    text = FINDINGS.read_text()                                # the headline block sits before the claims
    assert text.index("<!-- /generated:headline -->") < text.index("<!-- generated:claims -->")
    assert "<!-- generated:claims -->" not in README.read_text()


def test_headline_block_is_the_generated_one_in_the_readme_and_the_findings(committed):
    results, _ = committed
    h = claims.evaluate_headline(results)
    dash = report.dash_reconcile(results, h, mio.load_json(CONVERGENCE))
    block = report.headline_block(h, dash)
    assert report.stale_blocks(FINDINGS, {"headline": block}) == [], "docs/findings.md is stale: rerun the tables"
    assert report.stale_blocks(README, {"verdicts": report.verdicts_block(h)}) == [], "README is stale"
    stored = json.loads((REPO / "figures" / "headline.json").read_text())
    assert stored == json.loads(json.dumps({**h, "dash": dash, "dash_sentence": report.dash_sentence(dash)}))
    assert (REPO / "figures" / "headline.md").read_text() == report.headline_doc(h, dash)
    m = re.search(r"\*\*Headline claims: (\d+) of (\d+) reproduce\*\*, (\d+) do not and (\d+) are inconclusive",
                  README.read_text())
    assert m and tuple(map(int, m.groups())) == (h["counts"]["reproduced"], h["judged"],
                                                 h["counts"]["not reproduced"], h["counts"]["inconclusive"])
    assert f"Holm's step-down over those {h['m']} comparisons at α = 0.05" in block


def test_dash_sentence_is_computed_from_the_grid_and_the_convergence_study(committed):
    """The DASH sentence quotes the same paired comparison from both committed sources."""
    from motionduet_lite.studies import convergence as conv
    results, _ = committed
    dash = report.dash_reconcile(results, claims.evaluate_headline(results), mio.load_json(CONVERGENCE))
    grid = claims.compare(results, "ours_filtered", "fusion:duet", "FID")
    assert dash["grid"]["diff"] == grid.diff.to_dict() and dash["grid"]["steps"] == [2000]
    data = mio.load_json(CONVERGENCE)
    on, off = (conv.seed_rows(data, run, THREE_CYCLE, 12000) for run in ("ours_filtered", "fusion:duet"))
    c = dash["convergence"]
    assert (c["tag"], c["steps"], c["seeds"]) == (THREE_CYCLE, 12000, [0, 1, 2])
    by_seed = [on[s]["FID"]["mean"] - off[s]["FID"]["mean"] for s in (0, 1, 2)]
    assert list(c["by_seed"].values()) == pytest.approx(by_seed)
    # the convergence study's own sentence quotes the same per-seed differences (2 digits)
    assert conv._paired(on, off, [0, 1, 2]) == ", ".join(f"{d:+.2f}" for d in by_seed)
    s = report.dash_sentence(dash)
    assert f"Δ {grid.diff.text()}" in s and s in FINDINGS.read_text()


def test_detailed_claims_count_matches_figures_claims_json(committed):
    results, verdicts = committed
    stored = json.loads((REPO / "figures" / "claims.json").read_text())
    assert stored == json.loads(json.dumps(verdicts))          # figures/claims.json is current
    h = claims.headline(stored)
    text = FINDINGS.read_text()
    m = re.search(r"\*\*(\d+) of (\d+) detailed claims reproduce\*\*, (\d+) do not and (\d+) are inconclusive",
                  text)
    assert m, "the README has no count of the detailed claims"
    assert tuple(map(int, m.groups())) == (h["reproduced"], h["claims"], h["not reproduced"], h["inconclusive"])
    distinct, shared = claims.distinct_comparisons(results)
    assert f"{shared} of their {distinct} distinct comparisons" in text
    for v in stored:
        if v["verdict"] == "reproduced":
            assert v["claim"] in text


def test_epsilon_prediction_numbers_quoted_in_the_readme():
    folder = REPO / "results" / "lite" / "epsilon_prediction"
    rows = [mio.load_json(p) for p in sorted(folder.glob("*.json")) if p.name != "grid_log.json"]
    gen = [r for r in rows if not r["name"].startswith("real")]
    r3 = [r["metrics"]["R_precision_top3"]["mean"] for r in gen]
    quoted = f"R-precision@3 {min(r3):.3f}-{max(r3):.3f} over its {len(gen)} generated rows"
    assert quoted in findings()
    eps_readme = " ".join((folder / "README.md").read_text().split())
    for r in rows:                              # every row of that folder's table, as its file gives it
        res = tables.parse_result(r)
        m = res.metrics
        cells = f"| {m['R_precision_top3'][0]:.3f} | {m['FID'][0]:.2f} ± {m['FID'][1]:.2f} | {m['MM_Dist'][0]:.2f} |"
        assert f"`{r['name']}` {cells}" in eps_readme, r["name"]


def test_epsilon_schedule_numbers_are_the_configs():
    import math
    from motionduet_lite import config, diffusion
    a = float(diffusion.Diffusion(config.load("lite").diffusion).alphas_cumprod[999])
    text = " ".join((REPO / "results" / "lite" / "epsilon_prediction" / "README.md").read_text().split())
    assert f"alpha_bar at t = 999 is {a:.4f}" in text
    assert f"sqrt((1 - a) / a) = {math.sqrt((1 - a) / a):.1f} (its variance by {(1 - a) / a:.0f})" in text
    assert "3/32 = 0.094" in text and f"{3 / 32:.3f}" == "0.094"


def _study(name):
    """The study module motionduet_lite/studies/<name>.py."""
    return importlib.import_module(f"motionduet_lite.studies.{name}")


TWO_CYCLE = "[vae.finetune_steps=6000][vae.finetune_decay=1600]"
THREE_CYCLE = TWO_CYCLE + "[vae.finetune_cycles=2]"


def test_convergence_sentence_is_the_committed_studys():
    conv = _study("convergence")
    data = mio.load_json(REPO / "results" / "lite" / "convergence.json")
    assert " ".join(conv.readme_sentence(data).split()) in findings()
    # the recipe runs are quoted as docs/reproduce.md's time-to-quality table (tests/test_studies.py checks it)
    for key in data["rows"]:                   # the stages on other settings (another VAE) the README quotes
        k = conv.RunKey.from_key(key)
        # the recipe curve on the four-cycle VAE, superseded by results/lite/time_to_quality.json (docs/reproduce.md)
        earlier_recipe = k.base_run == "baseline" and "vae.finetune_cycles=3" in k.tag and k.steps <= 4000
        if data["rows"][key]["overrides"] and "vae." in key and not earlier_recipe:
            say = conv.sweep_sentence if key.startswith("sweep:") else conv.row_sentence
            assert say(data, key) in findings(), key
    # the full model against the baseline, paired by training seed, on the two-cycle VAE
    pairs = conv.seed_sentence(data, TWO_CYCLE, 12000)
    assert "seeds 0, 1" in pairs and pairs in findings()
    # and on the three-cycle VAE, where the shipped models were trained
    pairs = conv.seed_sentence(data, THREE_CYCLE, 12000)
    assert "seeds 0, 1" in pairs and pairs in findings()
    # the same runs on the four-cycle VAE, paired by seed with the three-cycle ones
    pairs = conv.vae_sentence(data, THREE_CYCLE, TWO_CYCLE + "[vae.finetune_cycles=3]", 12000)
    assert pairs.count("seeds 0, 1") == 3 and pairs in findings()
    # DASH at that length: the full model against the same model without the DASH loss, paired by seed
    dash = conv.dash_sentence(data, THREE_CYCLE, 12000)
    assert "seeds 0, 1" in dash and dash in findings()
    assert conv.dash_detail_sentence(data, THREE_CYCLE, 12000) in findings()
    card = mio.load_json(REPO / "weights" / "lite" / "baseline" / "config.json")["card"]
    row = data["rows"][card["quality_row"]]                                 # the shipped baseline is that run
    assert card["quality"] == row["rows"]["baseline_auto"]
    # and it is the best text-only baseline the study measured on its VAE (FID of the auto-guided result); a better
    # VAE's baseline may exist before it ships (the README says so: the three-cycle VAE's)
    vae_of = lambda v: sorted(o for o in v["overrides"] if o.startswith("vae."))
    baselines = [v for v in data["rows"].values() if v["run"] == "baseline" and vae_of(v) == vae_of(row)]
    best = min(baselines, key=lambda v: v["rows"]["baseline_auto"]["FID"]["mean"])
    assert best is row


def test_shipped_vae_is_the_lite_profiles_and_its_scores_are_the_studys():
    from motionduet_lite import config
    meta = mio.load_json(REPO / "weights" / "lite" / "vae" / "config.json")
    assert meta["config_hash"] == mio.config_hash(config.load("lite").vae)
    row = mio.load_json(REPO / "results" / "lite" / "vae_study.json")["rows"][meta["study_run"]]
    assert meta["scores"] == {k: row[k] for k in meta["scores"]}
    assert f"{meta['train_seconds']:,.0f} s of training" in REPRODUCE.read_text()      # the generated stage table


def test_quality_ladder_sentences_are_the_committed_ladders():
    from motionduet_lite.studies import quality
    text = findings()
    after = mio.load_json(REPO / "results" / "lite" / "quality.json")
    first = mio.load_json(REPO / "results" / "lite" / "quality_first_denoisers.json")
    before = mio.load_json(REPO / "results" / "lite" / "quality_before.json")
    assert quality.summary_sentence(first, "baseline[x0, 12000 steps]_text_only", "ours_filtered_text_only") in text
    assert quality.summary_sentence(after, "baseline[x0, 12000 steps]_text_only", "ours_filtered_text_only") in text
    assert quality.summary_sentence(before, "ours_filtered_text_only") in text
    two = mio.load_json(REPO / "results" / "lite" / "quality_two_cycle_vae.json")
    assert two["config"]["overrides"] == ["vae.finetune_steps=6000", "vae.finetune_decay=1600"]
    assert quality.summary_sentence(two, "baseline_two_cycle_vae_text_only", "baseline_shipped_vae_text_only") in text
    sides = ["punch_hand", "pick_hand", "kick_foot", "lifted_foot", "wrist_up", "turn"]
    assert quality.checks_sentence(after, two, checks=sides) in text
    longer = mio.load_json(REPO / "results" / "lite" / "quality_12k.json")           # 12,000 steps, two-cycle VAE
    assert quality.summary_sentence(longer, "baseline_text_only", "ours_filtered_text_only") in text
    assert quality.rows_sentence(longer, ["baseline@seed1_text_only", "ours_text_only", "ours@seed1_text_only"]) in text
    three = mio.load_json(REPO / "results" / "lite" / "quality_12k_three_cycle.json")   # the shipped models' VAE
    assert three["config"]["overrides"] == ["vae.finetune_steps=6000", "vae.finetune_decay=1600", "vae.finetune_cycles=2"]
    assert quality.summary_sentence(three, "baseline_text_only", "ours_filtered_text_only") in text
    assert quality.rows_sentence(three, ["baseline@seed1_text_only", "ours_text_only", "ours@seed1_text_only"]) in text
    four = mio.load_json(REPO / "results" / "lite" / "quality_12k_four_cycle.json")      # after a fourth cycle
    assert four["config"]["overrides"] == ["vae.finetune_steps=6000", "vae.finetune_decay=1600", "vae.finetune_cycles=3"]
    assert quality.summary_sentence(four, "baseline_text_only", "ours_filtered_text_only") in text
    assert quality.change_sentence(three, four, ["vae_reconstruction", "baseline_text_only",
                                                 "ours_filtered_text_only"]) in text
    assert (three["rows"]["vae_reconstruction"]["attribute_by_check"]
            == four["rows"]["vae_reconstruction"]["attribute_by_check"])         # "the same on both VAEs"
    study = mio.load_json(REPO / "results" / "lite" / "vae_study.json")
    assert _study("vae").measures_sentence(study, "s4_6000") in text
    assert _study("vae").measures_sentence(study, "tok8_4000") in text
    assert _study("vae").tokens_sentence(study) in text
    assert _study("vae").tokens_second_sentence(study) in text
    assert _study("vae").balance_sentence(study) in text
    vs = _study("vae")                                    # where the error lies: walks that glide
    assert vs.breakdown_sentence(study, "four_cycle") in text
    assert study["breakdown"]["four_cycle"]["source"] == "weights/lite/vae-four-cycle/ckpt"
    assert vs.generated_strides_sentence(study, ["baseline", "ours_filtered"]) in text
    assert vs.fit_walks_sentence(study, ["base_2000", "film_2000", "allenc_1200"]) in text
    assert vs.restart_sentence(study, "bal0_3000", "film_r3000") in text
    assert vs.network_sentence(study, ["l5_4000", "w256_4000"]) in text
    assert vs.scratch_sentence(study, "film_4000") in text
    q4 = four["rows"]
    assert (f"{q4['vae_reconstruction']['attribute_by_check']['travel']:.2f} of the four-cycle VAE's reconstructions "
            f"and {q4['baseline_text_only']['attribute_by_check']['travel']:.2f} of the text-only baseline's") in text
    assert (f"foot-skate ratio is where it shows (that reconstruction {q4['vae_reconstruction']['skate_ratio']:.3f} "
            f"against the real motions' {q4['real']['skate_ratio']:.3f})") in text
    rows = study["rows"]
    a, b = rows["mld_2400"], rows["final"]
    assert (f"MSE {a['rec_mse']:.3f} → {b['rec_mse']:.3f}, MPJPE {a['mpjpe_mm']:.1f} → {b['mpjpe_mm']:.1f} mm, "
            f"global MPJPE {a['global_mpjpe_mm']:.0f} → {b['global_mpjpe_mm']:.0f} mm") in text


def test_the_walks_first_vaes_ladder_is_quoted_from_its_json():
    from motionduet_lite.studies import quality
    text = " ".join(findings().split())
    d = mio.load_json(REPO / "results" / "lite" / "quality_lite_vae.json")
    assert quality.gait_sentence(d, ["vae_reconstruction", "baseline_text_only", "ours_filtered_text_only"]) in text
    assert quality.by_check_sentence(d, "baseline_text_only", ["jump_count", "kick_count", "squat_count",
                                                               "jacks_count"]) in text
    assert d["config"]["profile"] == "lite" and d["config"]["overrides"] == []   # the lite profile, whose VAE it is


def test_first_model_in_both_ladders_is_quoted_from_them():
    text = findings()
    b, a = (mio.load_json(REPO / "results" / "lite" / f)["rows"]["ours_filtered_text_only"]
            for f in ("quality_before.json", "quality_first_denoisers.json"))
    assert (f"R@3 {b['r3']:.3f} and FID {b['fid']:.2f} before, {a['r3']:.3f} and {a['fid']:.2f} now") in text


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 60 else f"{seconds:.1f} s"


def test_stage_times_are_the_committed_stage_logs():
    """Each stage row of docs/reproduce.md's table quotes the time of the committed stage log (results/lite/
    reproduce/stages.json), the log of the last lite run; the README quotes its total, which counts each shard's
    denoisers stage when the grid ran in shards (results/lite/shards/stages-shard-*.json); the grid's size is the
    lite profile's (repro/runs.py)."""
    from motionduet_lite import config
    from motionduet_lite.repro import runs
    from motionduet_lite.teach import key_figures
    log = mio.load_json(REPO / "results" / "lite" / "reproduce" / "stages.json")
    text = REPRODUCE.read_text()
    for stage, entry in log.items():
        row = next((ln for ln in text.splitlines() if ln.startswith(f"| `{stage}` |")), None)
        assert row is not None, f"docs/reproduce.md's stage table has no row for {stage}"
        assert _duration(entry["seconds"]) in row, (stage, _duration(entry["seconds"]), row)
    shards = key_figures.shard_logs(REPO, log)
    for name, entry in shards.items():
        assert _duration(entry["seconds"]) in text, (name, _duration(entry["seconds"]))
    total = sum(e["seconds"] for e in log.values()) + sum(e["seconds"] for e in shards.values())
    assert f"{total / 60:.0f} min in all" in text
    assert f"adds up to {total / 60:.0f} min" in README.read_text()
    grid = runs.grid(config.load("lite"))
    assert f"The lite profile's own grid has {len(grid)} runs" in " ".join(text.split())


@pytest.mark.parametrize("name, result", [("dash_share", "dash_share.json"), ("dash_share", "dash_share_before.json"),
                                          ("gallery", "gallery.json"), ("unseen_appearance", "unseen_appearance.json"),
                                          ("probe", "probe_guidance_dash_12k.json"),
                                          ("probe", "probe_guidance_dash_three_cycle.json"),
                                          ("cross_machine", "cross_machine.json"),
                                          ("vae", "vae_study.json")])
def test_study_sentences_are_their_committed_results(name, result):
    data = mio.load_json(REPO / "results" / "lite" / result)
    sentence = _study(name).readme_sentence(data)
    assert sentence and " ".join(sentence.split()) in findings()


def test_the_removed_seed_grid_studys_sentence_is_its_committed_json():
    from motionduet_lite.studies import recorded
    data = mio.load_json(REPO / "results" / "lite" / "seed_grid.json")
    assert recorded.seed_grid_sentence(data) in findings()


def test_reproducibility_doc_quotes_the_two_processor_files():
    """docs/reproducibility.md's two-processor table: each number from the committed files it names."""
    doc = " ".join((REPO / "docs" / "reproducibility.md").read_text().split())
    amd = REPO / "results" / "lite" / "cross_machine_amd_epyc_avx2"
    one = REPO / "results" / "lite" / "encoders-one-appearance"      # the encoders of the one-appearance renders
    here, there = (json.loads((d / "probe.json").read_text()) for d in (amd, one))
    for probe in (here, there):
        assert " / ".join(f"{probe[s]['r2']:.4f}" for s in ("pretrained", "finetuned", "distilled")) in doc
        assert " / ".join(f"{probe[s]['r_at_1']:.4f}" for s in ("pretrained", "finetuned", "distilled")) in doc
    assert json.loads((amd / "videos_sha256.json").read_text())["digest"][:8] in doc
    rendered = REPO / "results" / "lite" / "renders-one-appearance" / "videos_sha256.json"
    assert json.loads(rendered.read_text())["digest"][:8] in doc
    stages = json.loads((amd / "stages.json").read_text())
    assert f"{stages['encoders']['seconds']:.0f} s" in doc and "avx512f" not in stages["encoders"]["machine"]["cpu_flags"]["simd"]
    seconds = json.loads((one / "shipped.json").read_text())["seconds"]
    assert f"{sum(seconds.values()):,.0f}" in doc


# numbers the README may carry outside its generated blocks without a source: paper references, versions,
# notebook numbers, the plans' length (teach/key_figures.py SESSION_MIN), format names
_REFS = re.compile(r"(?:Figs?\.|Secs?\.|Eqs?\.|Tabs?\.|App\.)\s*[\d.,\s–-]+|Python 3\.10\+|HumanML3D|\b3D\b|\bT2M\b|"
                   r"notebooks? \d\d(?:[-–]\d\d)?(?:, \d\d)*|\b\d\d-\d\d\b|\b\d\d_\w+|\bS[123]\b|"
                   r"\d+ · |\b[Ee]_\w+|\b\d\. |# \d\.|\bH100|\.venv")


def _prose(text: str) -> str:
    """The README without its generated blocks, code, links' targets and HTML tags."""
    text = re.sub(r"<!-- generated:(\w+) -->.*?<!-- /generated:\1 -->", " ", text, flags=re.S)
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    text = re.sub(r"<[^>]+>", " ", text)
    return _REFS.sub(" ", text)


def test_every_number_of_the_readme_comes_from_a_committed_file():
    """Outside its generated blocks (checked above and in tests/test_key_figures.py) the README states no number
    but the ones the plans and the committed files give."""
    from motionduet_lite.teach import key_figures
    allowed = {str(key_figures.SESSION_MIN)}
    found = re.findall(r"\d+(?:[.,]\d+)*", _prose(README.read_text()))
    stray = sorted(set(found) - allowed)
    assert not stray, f"numbers in README.md without a committed source: {stray}"


def test_the_punch_and_lean_fit_is_quoted_from_its_json():
    text = " ".join(findings().split())
    study = mio.load_json(REPO / "results" / "lite" / "vae_study.json")
    assert " ".join(_study("vae").fit_checks_sentence(study, "punch_lean_fit").split()) in text
