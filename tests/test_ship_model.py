"""The ship study (a convergence-study model shipped as weights/lite/<run>), the convergence study's row
sentences, and the grid's collection (`motionduet-lite collect`) leaving such a folder alone."""
import json
from pathlib import Path

import pytest

from motionduet_lite.repro import collect
from motionduet_lite.studies import convergence as conv
from motionduet_lite.studies import ship

REPO = Path(__file__).resolve().parent.parent


def _row(run, results):
    return {"run": run, "overrides": ["vae.finetune_steps=6000"], "steps": 12000, "folder": f"{run}-x",
            "rows": {k: {"FID": {"mean": v, "interval": 0.1}} for k, v in results.items()}}


def test_the_card_names_what_the_run_trained_on_and_its_auto_guided_result():
    text = ship.card("baseline[vae.finetune_steps=6000]@12000", _row("baseline", {"baseline": 0.9, "baseline_auto": 0.5}), "n")
    assert text["quality"] == {"FID": {"mean": 0.5, "interval": 0.1}}           # <run>_auto, not the CFG row
    assert "all training clips; text only (no video)" in text["data"]
    assert text["quality_note"] == "row baseline[vae.finetune_steps=6000]@12000, result baseline_auto: text only, guidance auto"
    ours = ship.card("ours_filtered[vae.finetune_steps=6000]@12000",
                     _row("ours_filtered", {"ours_filtered": 0.7, "ours_filtered_text_only": 0.8}), "")
    assert ours["quality"]["FID"]["mean"] == 0.7                                 # text + video, the run's own row
    assert "filtered by the automated cleaning" in ours["data"] and "finetuned lite video encoder" in ours["data"]
    assert ours["quality_source"] == ship.SOURCE == "results/lite/convergence.json"
    with pytest.raises(ValueError, match="run 'nonsense'"):
        ship.data_text("nonsense")


def test_collection_leaves_a_longer_trained_model_in_place(tmp_path):
    assert not collect._longer_trained(tmp_path / "absent")
    grid = tmp_path / "grid"
    grid.mkdir()
    (grid / "config.json").write_text(json.dumps({"card": {"quality_source": "results/lite/runs/results/x.json"}}))
    assert not collect._longer_trained(grid)
    study = tmp_path / "study"
    study.mkdir()
    (study / "config.json").write_text(json.dumps({"card": {"quality_source": ship.SOURCE}}))
    assert collect._longer_trained(study)


def test_shipped_cards_are_their_convergence_rows():
    data = json.loads((REPO / "results" / "lite" / "convergence.json").read_text())
    for name in ("baseline", "ours_filtered"):
        card = json.loads((REPO / "weights" / "lite" / name / "config.json").read_text())["card"]
        if card.get("quality_source") != "results/lite/convergence.json":
            continue                                  # a grid model (`motionduet-lite collect` wrote its card)
        row = data["rows"][card["quality_row"]]
        assert row["run"] == name and card["quality"] == row["rows"][conv.main_row(row)]


def test_a_seed_replicas_main_row_and_the_seed_comparison():
    res = lambda fid: {"FID": {"mean": fid, "interval": 0.1}, "R_precision_top3": {"mean": 0.8, "interval": 0.02}}
    data = {"rows": {
        "baseline[vae.x=1]@12": {"run": "baseline", "overrides": ["vae.x=1"], "steps": 12,
                           "rows": {"baseline": res(9.0), "baseline_auto": res(0.5)}},
        "baseline@seed1[vae.x=1]@12": {"run": "baseline@seed1", "overrides": ["vae.x=1", "exp.seed_runs=baseline"], "steps": 12,
                                 "rows": {"baseline@seed1": res(9.0), "baseline_auto@seed1": res(0.7)}},
        "ours[vae.x=1]@12": {"run": "ours", "overrides": ["vae.x=1"], "steps": 12,
                       "rows": {"ours": res(0.6), "ours_text_only": res(0.9)}},
        "ours[vae.x=1]@6": {"run": "ours", "overrides": ["vae.x=1"], "steps": 6, "rows": {"ours": res(3.0)}}}}
    assert conv.main_row(data["rows"]["baseline@seed1[vae.x=1]@12"]) == "baseline_auto@seed1"
    assert conv.row_key(data["rows"]["baseline@seed1[vae.x=1]@12"]).tag == "[vae.x=1]"      # exp.* left out
    assert list(conv.seed_rows(data, "baseline", "[vae.x=1]", 12)) == [0, 1]
    text = conv.seed_sentence(data, "[vae.x=1]", 12)
    assert text.startswith("baseline (text), seeds 0, 1: FID 0.50, 0.70, R@3 0.800, 0.800; "
                           "ours (text + video), seeds 0: FID 0.60, R@3 0.800 (FID minus baseline (text)'s, same seed: +0.10)")
    assert "ours (text), seeds 0: FID 0.90" in text


def test_a_guidance_sweeps_sentence_orders_omega_and_says_whether_the_extremes_are_apart():
    m = lambda fid, r3: {"FID": {"mean": fid, "interval": 0.1}, "R_precision_top3": {"mean": r3, "interval": 0.01}}
    data = {"rows": {"sweep:dropout:0.4[vae.x=1]@12": {"run": "sweep:dropout:0.4", "overrides": ["vae.x=1"], "steps": 12, "rows": {
        "guidance:dropout0.4:omega5": m(0.85, 0.80), "guidance:dropout0.4:omega1": m(0.7, 0.88)}}}}
    text = conv.sweep_sentence(data, "sweep:dropout:0.4[vae.x=1]@12")
    assert text == ("`sweep:dropout:0.4[vae.x=1]@12`: ω 1: FID 0.70 ± 0.10, R@3 0.880 ± 0.010; ω 5: FID 0.85 ± 0.10, "
                    "R@3 0.800 ± 0.010 (lowest and highest: FID overlapping, R@3 apart)")
