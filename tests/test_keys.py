"""The typed result key: one name per result in the grid, the paper tables, the claims and the file names."""
import json
from pathlib import Path

import pytest

from motionduet_lite import config as C
from motionduet_lite.repro import claims, paper, regenerate, tables
from motionduet_lite.repro.keys import ResultKey

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "results" / "lite" / "runs" / "results"


def test_key_strings_round_trip_and_carry_their_fields():
    k = ResultKey.from_key("guidance:dropout0.05:omega1.25")
    assert (k.family, k.variant, k.value, k.omega, k.seed) == ("guidance", "dropout", 0.05, 1.25, 0)
    assert k == ResultKey.guidance("dropout", 0.05, 1.25) and k.filename == "guidance__dropout0.05__omega1.25"
    r = ResultKey.from_key("fusion:duet@seed2")
    assert (r.family, r.variant, r.seed) == ("fusion", "duet", 2) and r.base.key == "fusion:duet"
    assert ResultKey.from_key("ours_filtered@seed1").base == ResultKey.named("ours_filtered")
    for s in ("ours", "real_filtered", "guidance:cfg", "lambda_dash:0.1", "lambda_dash:100", "loss:infonce",
              "encoder:big_zeroshot", "fusion:add+dmm+fft+identity", "baseline_filtered@seed2",
              "guidance:noise0.1:omega0.75"):
        assert ResultKey.from_key(s).key == s
    # the paper's helpers write the same strings
    assert paper.guidance_key("noise", 0.1, 1.0) == ResultKey.guidance("noise", 0.1, 1).key
    assert ResultKey.guidance("noise", 0.1, 1).key == "guidance:noise0.1:omega1"
    assert paper.CFG_KEY == "guidance:cfg" and paper.lambda_key(1) == "lambda_dash:1"


@pytest.mark.parametrize("bad, msg", [
    ("guidance:dropoutx:omega1", "expected <name>"), ("lambda_dash:1.0", "canonical form; write 'lambda_dash:1'"),
    ("fusion:duet@seed0", "expected"), ("Ours", "expected"), ("guidance:dropout0.05", "expected"),
    ("nope:x", "expected")])
def test_bad_key_strings_are_named(bad, msg):
    with pytest.raises(ValueError, match=msg) as e:
        ResultKey.from_key(bad)
    assert repr(bad) in str(e.value) and "\n" not in str(e.value)
    assert ResultKey.parse(bad) is None


def test_every_committed_result_is_named_by_a_key_and_its_file_name():
    files = sorted(RESULTS.glob("*.json"))
    assert len(files) > 40
    for f in files:
        d = json.loads(f.read_text())
        for k in [d["name"], *d.get("aliases", [])]:
            assert ResultKey.from_key(k).key == k, f
        assert f.stem == ResultKey.from_key(d["name"]).filename, f


def test_committed_tables_and_claims_regenerate_byte_for_byte(tmp_path):
    summary = regenerate.regenerate_all(RESULTS, tmp_path)
    made = sorted(p.name for p in tmp_path.iterdir())
    assert "tables.md" in made and "claims.json" in made and len(summary["built"]) >= 10
    assert {"headline.md", "headline.json", "readme_headline.md"} <= set(made)
    assert summary["headline"]["claims"][2]["tag"] == "c"
    assert json.loads((tmp_path / "headline.json").read_text())["dash"] is not None   # convergence.json beside
    for name in made:
        assert (tmp_path / name).read_bytes() == (REPO / "figures" / name).read_bytes(), name


def _res(key, fid, h=0.01, n=3):
    return tables.Result(key, {"FID": (fid, h)}, n, {})


def test_duet_best_fusion_does_not_count_seed_replicas_as_rivals():
    names = [n for n in C.FUSION_NAMES if n not in ("none", "duet")]
    res = {paper.fusion_key(n): _res(paper.fusion_key(n), 1.0) for n in names}
    res["fusion:duet"] = _res("fusion:duet", 0.5)
    res["fusion:duet@seed1"] = _res("fusion:duet@seed1", 0.9)         # a replica, worse: not a rival
    res["fusion:duet@seed2"] = _res("fusion:duet@seed2", 0.2)
    out = claims.duet_best_fusion(res)
    assert len(names) == 14 and "vs 14 others" in out.ours and "of 14" in out.why
    assert {c.b for c in out.comparisons} == {paper.fusion_key(n) for n in names}          # replicas are no rivals
    # the replicas count as DUET's own seeds: its spread over seeds (0.5, 0.9, 0.2) decides, not one seed
    assert all(c.basis == "3 seeds of fusion:duet vs 1 of " + c.b for c in out.comparisons)
    assert out.verdict == claims.INCONCLUSIVE
    single = claims.duet_best_fusion({k: v for k, v in res.items() if "@" not in k})
    assert single.verdict == claims.REPRODUCED and "14 of 14" in single.why


def test_fusion_names_in_config_match_the_models():
    from motionduet_lite.models.fusion import FUSIONS
    from motionduet_lite.render.cameras import VIEW_DIRECTIONS
    assert tuple(FUSIONS) == C.FUSION_NAMES and tuple(VIEW_DIRECTIONS) == C.VIEW_NAMES


def test_omega_grid_is_written_once():
    assert paper.OMEGAS == (0.75, 1.0, 1.25, 1.5, 1.75)
    assert all(tuple(v) == paper.OMEGAS for v in paper._SWEEP.values())
    assert C.load("lite").exp.omegas == paper.OMEGAS          # the lite grid runs the printed omegas


def test_a_result_file_with_a_malformed_key_is_named(tmp_path):
    good = json.loads((RESULTS / "fusion__duet.json").read_text())
    (tmp_path / "x.json").write_text(json.dumps({**good, "aliases": ["guidance:dropout5%:omega1"]}))
    with pytest.raises(ValueError, match=r"x\.json: result key 'guidance:dropout5%:omega1': expected"):
        tables.load_results(tmp_path)


def test_run_keys_name_every_committed_convergence_row_and_read_back():
    """The studies' one grammar for a trained variant: <run>[<section.field=value>]...@<steps>."""
    from motionduet_lite.repro.keys import RunKey
    rows = json.loads((REPO / "results" / "lite" / "convergence.json").read_text())["rows"]
    assert len(rows) > 20
    for name, v in rows.items():
        k = RunKey.from_key(name)
        assert k == RunKey.of(v["run"], v["overrides"], v["steps"]) and k.key == name == str(k)
    k = RunKey.from_key("baseline@seed1[vae.finetune_steps=6000][vae.finetune_decay=1600][vae.finetune_cycles=2]@12000")
    assert (k.run, k.base_run, k.seed, k.steps, k.result) == ("baseline@seed1", "baseline", 1, 12000,
                                                              ResultKey.named("baseline", seed=1))
    assert k.label == ("baseline@seed1, 12,000 steps, three-cycle VAE (6,000-step restarts, the last 1,600 "
                       "annealed)")
    chained = RunKey.of("baseline", ["vae.finetune_steps=6000", "vae.finetune_cycles=3", "vae.restarts=3000/1000/4,500/0"])
    assert chained.label == ("baseline, six-cycle VAE (6,000-step restarts; then 3,000 steps, the last 1,000 annealed, "
                             "locomotion drawn 4x; then 500 steps)")
    sweep = RunKey.of("sweep:dropout:0.4", ["vae.finetune_steps=6000", "exp.omegas=1,3,5"], 12000)
    assert sweep.key == "sweep:dropout:0.4[vae.finetune_steps=6000]@12000" and sweep.result is None
    assert RunKey.of("ours", ["diffusion.prediction=epsilon"]).label == "ours, diffusion.prediction=epsilon"
    assert RunKey.from_key("fusion:duet@seed2@2000").seed == 2


@pytest.mark.parametrize("bad", ["Baseline@2000", "baseline[exp.runs=x]@2000", "baseline[nope]@2000",
                                 "baseline@0", "baseline@seed0@12", "sweep:cfg:1@12", "baseline[a.b=1]@12x"])
def test_bad_run_keys_are_named(bad):
    from motionduet_lite.repro.keys import RunKey
    with pytest.raises(ValueError, match="run key") as e:
        RunKey.from_key(bad)
    assert repr(bad) in str(e.value)
    assert RunKey.parse(bad) is None
