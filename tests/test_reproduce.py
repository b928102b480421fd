"""The README's main command, `motionduet-lite reproduce`, end to end in the smoke profile (about two minutes; the
run is the session's `smoke_reproduction`, shared with test_same_bytes)."""
import json

import pytest

from motionduet_lite import cli, paths


@pytest.mark.render
@pytest.mark.xdist_group("smoke_reproduction")
def test_reproduce_smoke_runs_every_stage_and_resumes(smoke_reproduction, monkeypatch):
    cache, log = smoke_reproduction
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))
    assert list(log) == ["data", "render", "clean", "encoders", "vae", "evaluator", "denoisers", "extras", "tables",
                         "release"]
    assert log["data"]["summary"]["clips"] == log["render"]["summary"]["clips"] > 0
    base = {"cpu", "cores", "torch", "numpy", "cpu_flags", "blas"}
    assert all(set(e["machine"]) == base | ({"gl"} if k == "render" else set()) for k, e in log.items())
    assert set(log["render"]["machine"]["gl"]) == {"renderer", "mesa", "cpu_caps_override"}
    assert 0 < log["clean"]["summary"]["kept_fraction"] <= 1
    assert set(log["encoders"]["summary"]) == {"pretrained", "finetuned", "distilled", "shipped"}
    assert log["encoders"]["summary"]["shipped"] == []          # no smoke encoders are shipped: trained here
    assert log["denoisers"]["summary"]["runs"] >= 27
    built = log["tables"]["summary"]["built"]
    for table in ("comparison", "fusion_full", "components", "video_encoders", "guidance_full", "lambda_dash",
                  "loss", "params", "inference"):
        assert table in built
    index = (paths.figures_dir("smoke") / "tables.md").read_text()
    assert "Comparison on HumanML3D" in index and "## Claims" in index
    # what ships is a row of the tables: the grid's seed-0 runs, each card quoting that row's own result file
    from motionduet_lite.pipeline import MotionDuetPipeline
    assert set(log["release"]["summary"]) == {"ours_filtered", "baseline"}
    for name in ("ours_filtered", "baseline"):
        folder = cache / "smoke" / "release" / name
        result = json.loads((cache / "smoke" / "runs" / "results" / f"{name}.json").read_text())
        card = json.loads((folder / "config.json").read_text())["card"]
        assert card["quality"]["FID"]["mean"] == result["metrics"]["FID"]["mean"]
        assert card["quality_source"] == f"results/smoke/runs/results/{name}.json"
        grid = result["setting"]["weights"] + "/pipeline/denoiser.safetensors"
        assert (folder / "denoiser.safetensors").read_bytes() == open(grid, "rb").read()
        assert MotionDuetPipeline.from_pretrained(folder).denoiser.cfg.fusion == ("none" if name == "baseline"
                                                                                  else "duet")
    first = {k: v["seconds"] for k, v in log.items()}
    # a second run finds everything cached
    assert cli.main(["reproduce", "--profile", "smoke", "--only", "data", "render", "encoders", "denoisers"]) == 0
    log = json.loads((paths.stage_dir("smoke", "reproduce") / "stages.json").read_text())
    assert log["render"]["seconds"] < first["render"] and log["encoders"]["seconds"] < first["encoders"]
    assert log["denoisers"]["seconds"] < first["denoisers"]


def test_reproduce_rejects_unknown_stage_and_bad_override(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    assert cli.main(["reproduce", "--profile", "smoke", "--only", "nosuchstage"]) == 2
    assert "unknown stage" in capsys.readouterr().err
    assert cli.main(["reproduce", "--profile", "smoke", "--set", "data.nope=1"]) == 2
    assert "unknown field" in capsys.readouterr().err


@pytest.mark.render
@pytest.mark.xdist_group("smoke_reproduction")
def test_shipped_encoders_are_reused_on_the_same_inputs(smoke_reproduction, tmp_path, monkeypatch):
    """Encoders shipped for exactly these renders and settings are copied in instead of trained; `--retrain
    encoders` trains them here and, seeded, gives the same bytes."""
    import shutil

    from motionduet_lite import config
    from motionduet_lite.repro import shipped
    from motionduet_lite.encoders import store
    from motionduet_lite.render.job import dataset_root
    cache, _ = smoke_reproduction
    work = tmp_path / "cache"
    shutil.copytree(cache, work, ignore=shutil.ignore_patterns("runs", "figures"))
    monkeypatch.setenv("MOTIONDUET_CACHE", str(work))
    monkeypatch.setattr(paths, "weights_dir", lambda: tmp_path / "weights")
    cfg = config.load("smoke")
    enc = paths.stage_dir("smoke", "encoders")
    (enc / "inputs.json").unlink()                       # it names the original cache's data folder
    shipped.ship(cfg, enc, paths.stage_dir("smoke", "renders"), dataset_root(cfg))
    trained = {s: (enc / s / "model.safetensors").read_bytes() for s in store.STAGES}
    probe = json.loads((enc / "probe.json").read_text())
    for s in store.STAGES:
        shutil.rmtree(enc / s)
    (enc / "probe.json").unlink()

    def encoders(*extra):
        assert cli.main(["reproduce", "--profile", "smoke", "--only", "encoders", *extra]) == 0
        return json.loads((paths.stage_dir("smoke", "reproduce") / "stages.json").read_text())["encoders"]
    assert encoders()["summary"]["shipped"] == list(store.STAGES)
    assert {s: (enc / s / "model.safetensors").read_bytes() for s in store.STAGES} == trained
    assert json.loads((enc / "probe.json").read_text()) == probe
    assert encoders("--retrain", "encoders")["summary"]["shipped"] == []
    assert {s: (enc / s / "model.safetensors").read_bytes() for s in store.STAGES} == trained


@pytest.mark.render
@pytest.mark.xdist_group("smoke_reproduction")
def test_shipped_evaluator_is_reused_for_its_key(smoke_reproduction, tmp_path, monkeypatch):
    """An evaluator shipped under its cache key is copied in instead of trained (every machine then scores with the
    same bytes); `--retrain evaluator` trains one here again."""
    import shutil

    from motionduet_lite import config
    from motionduet_lite import repro as X
    from motionduet_lite.repro import training
    cache, _ = smoke_reproduction
    work = tmp_path / "cache"
    shutil.copytree(cache, work, ignore=shutil.ignore_patterns("denoisers", "results", "figures", "renders"))
    monkeypatch.setenv("MOTIONDUET_CACHE", str(work))
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    cfg = config.load("smoke")
    folder = X.evaluator_dir(cfg, X.data_root(cfg))
    dest = X.ship_evaluator(cfg)
    assert dest == tmp_path / "weights" / "smoke" / "evaluator" / folder.name
    trained = (folder / "evaluator.safetensors").read_bytes()
    shutil.rmtree(folder)

    def evaluator(*extra):
        assert cli.main(["reproduce", "--profile", "smoke", "--only", "evaluator", *extra]) == 0
        return json.loads((paths.stage_dir("smoke", "reproduce") / "stages.json").read_text())["evaluator"]
    assert evaluator()["summary"]["shipped"] == str(dest)
    assert (folder / "evaluator.safetensors").read_bytes() == trained
    with pytest.raises(ValueError, match="copied from shipped weights"):
        X.ship_evaluator(cfg)
    assert evaluator("--retrain", "evaluator")["summary"]["shipped"] is None
    assert not (folder / "shipped.json").is_file() and (folder / "evaluator.json").is_file()
