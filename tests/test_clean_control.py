"""The control for "filtering helps": the overrides train exactly its arms, and the report reads a real run's
result files (the session's smoke reproduction: one seed per arm, so no seed-level interval)."""
import json

import pytest

from motionduet_lite import config, paths, repro
from motionduet_lite.studies import filter_control as control


def test_overrides_select_exactly_the_arms_and_seeds():
    cfg = config.load("lite", control.overrides((1, 2)))
    runs = repro.grid(cfg)
    assert sorted(r.name for r in runs) == sorted(control.run_names((1, 2)))
    drops = sorted(r.split for r in runs if r.name.startswith("baseline_random_drop"))
    assert drops == ["random_drop:0", "random_drop:1", "random_drop:2"]           # one drop per training seed
    assert {r.seed for r in runs if r.name.startswith("baseline_filtered")} == {0, 1, 2}


@pytest.mark.render
@pytest.mark.xdist_group("smoke_reproduction")
def test_report_from_a_smoke_run(smoke_reproduction, tmp_path, monkeypatch):
    cache, _ = smoke_reproduction
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))
    got = control.collect("smoke", tmp_path)
    assert {k.split("@")[0] for k in got} == set(control.ARMS)
    path = control.write_report(tmp_path / "results", "smoke", tmp_path)
    r = json.loads(path.read_text())
    for name in ("against_random_drop", "against_unfiltered"):
        assert r[name]["verdict"] in {"reproduced", "not reproduced", "inconclusive"}
        assert {c["metric"] for c in r[name]["comparisons"]} == {"FID", "MM_Dist"}
    assert all("single seed" in c["basis"] for c in r["against_random_drop"]["comparisons"])
    assert set(r["rows"]) == set(control.ARMS) and all(set(v) == {"0"} for v in r["rows"].values())
    comp = r["composition"]
    assert comp["removed"] == comp["train"] - comp["filtered"] > 0
    assert sum(comp["random_drop_by_type"].values()) == comp["removed"]          # the drop removes as many clips


def test_committed_report_regenerates_from_the_committed_result_files():
    committed = json.loads((control.FOLDER / "control.json").read_text())
    again = json.loads(json.dumps(control.report(control.FOLDER / "results", "lite")))
    assert again == committed
    assert committed["config"]["hash"] == config.section_hash(config.load("lite", list(control.TRAINED_ON)),
                                                              *control.TRAINED_BY)   # the VAE they were trained on
    assert all(len(seeds) >= 3 for seeds in committed["rows"].values())          # three training seeds per arm


def test_readme_quotes_the_committed_control():
    committed = json.loads((control.FOLDER / "control.json").read_text())
    readme = " ".join((paths.REPO_ROOT / "docs" / "findings.md").read_text().split())   # the findings quote it
    assert control.readme_sentence(committed) in readme
    assert all(len(seeds) >= 5 for seeds in committed["rows"].values())          # five training seeds per arm
