"""Every study of motionduet_lite/studies has one shape and runs its real code path on tiny data: the session's
smoke reproduction (tiny data, tiny models, a few steps), copied into a temporary cache where a study writes."""
import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import cli, paths
from motionduet_lite import studies
from motionduet_lite.studies import cli as study_cli

REPO = Path(__file__).resolve().parent.parent


def test_every_study_has_one_shape_and_one_command(capsys):
    assert sorted(p.name for p in (REPO / "scripts").iterdir()) == ["setup.sh", "test.sh"]
    modules = {p.stem for p in (REPO / "motionduet_lite" / "studies").glob("*.py")} - {"__init__", "cli", "recorded"}
    assert {m for m, _ in studies.STUDIES.values()} == modules
    for name in studies.STUDIES:
        mod = studies.module(name)
        assert mod.__doc__ and callable(mod.add_arguments) and callable(mod.run), name
        assert f"motionduet-lite study {name}" in mod.__doc__, name          # its docstring names its command
        study_cli.parser(name)
    capsys.readouterr()
    assert cli.main(["study"]) == 0
    listed = capsys.readouterr().out
    assert all(n in listed for n in studies.STUDIES)
    assert cli.main(["study", "nope"]) == 2 and "expected one of vae, " in capsys.readouterr().err
    assert not {"clean-study", "quality"} & {c for c, _, _ in cli.COMMANDS}


@pytest.fixture(scope="module")
def cache(smoke_reproduction, tmp_path_factory):
    """A copy of the smoke reproduction's cache (data, renders, encoders, VAE, evaluator, one run of each kind)
    that the studies may write into; (cache root, {run name: its pipeline folder})."""
    src, _ = smoke_reproduction
    dst = tmp_path_factory.mktemp("studies-cache")
    shutil.copytree(src / "smoke", dst / "smoke", ignore=shutil.ignore_patterns("ckpt"))
    runs = {}
    for folder in sorted((dst / "smoke" / "runs" / "denoisers").glob("*/pipeline")):
        runs.setdefault(json.loads((folder.parent / "run.json").read_text())["name"]
                        if (folder.parent / "run.json").is_file() else folder.parent.name.rsplit("-", 1)[0], folder)
    return dst, runs


def _checks(tmp_path) -> Path:
    from motionduet_lite.repro import attributes as A
    path = tmp_path / "attribute_checks.json"
    path.write_text(json.dumps({"kept": list(A.KEYS)}))
    return path


@pytest.mark.xdist_group("smoke_reproduction")
def test_vae_study_trains_scores_exports_and_draws(cache, tmp_path, monkeypatch, capsys):
    from motionduet_lite.repro import training
    from motionduet_lite.studies import vae
    root, _ = cache
    monkeypatch.setenv("MOTIONDUET_CACHE", str(root))
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    steps = ["--set", "vae.steps=2"]
    assert cli.main(["study", "vae", "train", "tiny", "--profile", "smoke", "--max-steps", "2", "--chunk", "1",
                     *steps]) == 0
    assert cli.main(["study", "vae", "train", "tiny", "--profile", "smoke", "--max-steps", "2", *steps]) == 0  # resumed
    assert cli.main(["study", "vae", "eval", "tiny", "--profile", "smoke"]) == 0
    row = json.loads(vae.results_file("smoke").read_text())["rows"]["tiny"]
    assert row["steps"] == 2 and row["n_clips"] > 0 and np.isfinite(row["mpjpe_mm"]) and row["overrides"] == steps[1:]
    assert 0 <= row["skate_rec"] <= 1 and 0 <= row["skate_src"] <= 1 and row["n_stepping"] >= 0
    assert row["stride_ratio"] is None or row["stride_ratio"] >= 0
    curve = json.loads(vae.results_file("smoke").read_text())["curves"]["tiny"]
    assert [c["steps"] for c in curve] == [2] and curve[0]["skate_rec"] == row["skate_rec"]   # one entry a step
    # parked (to commit), then resumed from the parked copy on a "machine" whose cache lacks the run
    monkeypatch.setattr(vae, "parked_dir", lambda name, profile="lite": tmp_path / "parked" / name)
    assert cli.main(["study", "vae", "park", "tiny", "--profile", "smoke"]) == 0
    assert (tmp_path / "parked" / "tiny" / "ckpt" / "state.json").is_file()
    assert not (tmp_path / "parked" / "tiny" / "ckpt" / "optimizer.safetensors").exists()   # finished: no resume
    saved_run = tmp_path / "saved_run"
    shutil.move(vae.study_dir("tiny", "smoke"), saved_run)
    assert cli.main(["study", "vae", "train", "tiny", "--profile", "smoke", "--max-steps", "2", *steps]) == 0
    assert "starting from the parked run" in capsys.readouterr().out
    assert json.loads((vae.study_dir("tiny", "smoke") / "ckpt" / "state.json").read_text())["step"] == 2
    with pytest.raises(FileNotFoundError, match="no checkpoint of study run nope"):
        vae.park("nope", "smoke")
    assert cli.main(["study", "vae", "export", "tiny", "--profile", "smoke", *steps]) == 0
    shipped = json.loads((tmp_path / "weights" / "smoke" / "vae" / "config.json").read_text())
    assert shipped["study_run"] == "tiny" and shipped["scores"]["mpjpe_mm"] == row["mpjpe_mm"]
    ckpt = str(vae.study_dir("tiny", "smoke") / "ckpt")
    fig = tmp_path / "stride.png"
    try:
        got = cli.main(["study", "vae", "stride-figure", "--profile", "smoke", "--ckpt", f"tiny={ckpt}",
                        "--out", str(fig)])
    except ValueError:
        got = None
    assert got == 2 or (got == 0 and fig.stat().st_size > 0)    # 2: the smoke test split may hold no lone walk
    # the same measures on the training split's own walks (none may exist in the smoke split: counted, not scored)
    res = vae.train_walks("tiny", ckpt, n_clips=5, profile="smoke")
    assert set(res["clips"]) == {"lone_walks", "walk_then_other"}
    for k, n in res["clips"].items():
        assert (k in res) == (n > 0) and (n == 0 or np.isfinite(res[k]["mpjpe_mm"]))


@pytest.mark.xdist_group("smoke_reproduction")
def test_ship_study_saves_a_convergence_rows_pipeline_with_its_card(cache, tmp_path, monkeypatch):
    from motionduet_lite.studies import ship
    root, runs = cache
    key = "baseline[vae.finetune_steps=6000]@20"
    lite = tmp_path / "cache" / "lite" / "runs" / "denoisers" / "baseline-x"
    lite.mkdir(parents=True)
    shutil.copytree(runs["baseline"], lite / "pipeline")
    res = {"FID": {"mean": 1.0, "interval": 0.1}}
    conv = tmp_path / "convergence.json"
    conv.write_text(json.dumps({"rows": {key: {"run": "baseline", "overrides": ["vae.finetune_steps=6000"],
                                               "steps": 20, "folder": "baseline-x",
                                               "rows": {"baseline": res, "baseline_auto": res}}}}))
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    out = ship.ship(key, tmp_path / "shipped", "smoke test", results=conv)
    card = json.loads((out / "config.json").read_text())["card"]
    assert card["quality_row"] == key and card["quality_source"] == ship.SOURCE and card["notes"] == "smoke test"
    with pytest.raises(ValueError, match="no row"):
        ship.ship("baseline@20", tmp_path / "x", results=conv)
    with pytest.raises(ValueError, match="run key"):
        ship.ship("baseline[nope]@20", tmp_path / "x", results=conv)


def test_dash_share_study_writes_its_json_and_figure(tmp_path):
    from motionduet_lite.studies import dash_share
    curves = tmp_path / "curves"
    curves.mkdir()
    steps = np.arange(200)
    with open(curves / "ours.csv", "w") as f:
        f.write("step,loss,mld,dash\n" + "".join(f"{s},{0.5 + 0.1 / (1 + s)},0.5,{1 / (1 + s)}\n" for s in steps))
    out, fig = tmp_path / "share.json", tmp_path / "share.png"
    assert cli.main(["study", "dash_share", "--curves", str(curves), "--out", str(out), "--figure", str(fig)]) == 0
    data = json.loads(out.read_text())
    assert list(data["runs"]) == ["ours"] and data["runs"]["ours"]["lambda"] == pytest.approx(0.1)
    assert fig.stat().st_size > 0 and "ours" in dash_share.readme_sentence(data, runs=("ours",))


@pytest.mark.xdist_group("smoke_reproduction")
def test_probe_study_on_a_smoke_pipeline(cache, tmp_path):
    """The probe on the smoke `ours` pipeline and test clips made like the shipped ones (video features of 3
    smoke test clips, their captions and joints)."""
    import torch
    from safetensors.torch import save_file

    from motionduet_lite import config as C
    from motionduet_lite.repro.bank import video_features
    from motionduet_lite.studies import probe
    root, runs = cache
    mp = pytest.MonkeyPatch()
    mp.setenv("MOTIONDUET_CACHE", str(root))
    try:
        cfg = C.load("smoke")
        rows, feats, tag = video_features(cfg, "finetuned")
    finally:
        mp.undo()
    data = root / "smoke" / "data"
    ids = [i for i in (data / "test.txt").read_text().split() if i in rows][:3]
    joints = torch.zeros(len(ids), 40, 22, 3)
    lengths = []
    for k, i in enumerate(ids):
        j = np.load(data / "new_joints" / f"{i}.npy")[:40]
        joints[k, :len(j)] = torch.from_numpy(j)
        lengths.append(len(j))
    caps = [(data / "texts" / f"{i}.txt").read_text().split("\n")[0].split("#")[0] for i in ids]
    clips = tmp_path / "clips.safetensors"
    save_file({"video": feats[[rows[i] for i in ids]].contiguous(), "lengths": torch.tensor(lengths), "joints": joints},
              str(clips), metadata={"ids": json.dumps(ids), "captions": json.dumps(caps), "tag": tag})
    out = tmp_path / "probe.json"
    assert cli.main(["study", "probe", "--weights", str(runs["ours"]), "--clips", str(clips), "--timesteps", "3",
                     "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["n_clips"] == len(ids) and {"cfg_null", "dropout:0.05@H", "dropout:0.4@tokens"} <= set(res["guidance_gap"])
    assert probe.readme_sentence(res).startswith("dropout 5% moves the prediction by")


@pytest.mark.xdist_group("smoke_reproduction")
def test_gallery_and_unseen_appearance_on_smoke_pipelines(cache, tmp_path, monkeypatch):
    from motionduet_lite.studies import gallery, unseen_appearance
    root, runs = cache
    monkeypatch.setenv("MOTIONDUET_CACHE", str(root))
    checks = _checks(tmp_path)
    data = root / "smoke" / "data"
    found = []                                   # the categories the smoke test split has a clip for
    for cat in gallery.CATEGORIES:
        monkeypatch.setattr(gallery, "CATEGORIES", (cat,))
        try:
            gallery.pick(data, json.loads(checks.read_text())["kept"])
            found.append(cat)
        except ValueError:
            pass
    if found:
        monkeypatch.setattr(gallery, "CATEGORIES", tuple(found[:2]))
        out = tmp_path / "gallery.json"
        assert cli.main(["study", "gallery", "--profile", "smoke", "--baseline", str(runs["baseline"]),
                         "--ours", str(runs["ours"]), "--checks", str(checks), "--png", str(tmp_path / "g.png"),
                         "--gif", "", "--out", str(out)]) == 0
        res = json.loads(out.read_text())
        assert len(res["prompts"]) == len(found[:2]) and set(res["checks_passed"]) == set(gallery.COLUMNS)
    out = tmp_path / "unseen.json"
    assert cli.main(["study", "unseen_appearance", "--profile", "smoke", "--ours", str(runs["ours"]),
                     "--checks", str(checks), "--clips", "2", "--batch", "2", "--out", str(out),
                     "--png", str(tmp_path / "u.png")]) == 0
    res = json.loads(out.read_text())
    assert set(res["rows"]) == {"text_only", "seen", *unseen_appearance.VARIANTS} and res["clips"] == 2
    assert (tmp_path / "u.png").stat().st_size > 0
    # with the render stage's held-out set drawn, its row joins; a set that lacks a clip names it
    # (--force: this copy of the cache sits elsewhere, so the render manifest names another dataset folder)
    assert cli.main(["render", "--profile", "smoke", "--force", "--set", "render.held_out=True"]) == 0
    assert cli.main(["study", "unseen_appearance", "--profile", "smoke", "--ours", str(runs["ours"]),
                     "--checks", str(checks), "--clips", "2", "--batch", "2", "--out", str(out),
                     "--png", str(tmp_path / "u.png")]) == 0
    res = json.loads(out.read_text())
    assert set(res["rows"]) == {"text_only", "seen", *unseen_appearance.VARIANTS, "held_out"}
    # the encoders' probe, fitted on the training renders, is scored on the held-out renders too
    renders = root / "smoke" / "renders"
    # (called directly: this copy of the cache sits elsewhere, so the encoders' input check would refuse it)
    from motionduet_lite.encoders import data as D, jobs
    from motionduet_lite import config as C
    v = C.load("smoke").video
    enc, data_root = root / "smoke" / "encoders", root / "smoke" / "data"
    seen, held_set = D.VideoSet.from_render_root(renders), D.VideoSet.from_render_root(renders / "held_out")
    split = {s: [i for i in D.read_split(data_root, s) if i in set(seen.ids)] for s in ("train", "test")}
    by_id = dict(zip(seen.ids, D.motion_targets(data_root, seen.ids, v.num_frames, v.tubelet_size,
                                                D.render_frames(renders))))
    jobs.run_probe_held_out(enc, held_set, split["train"], split["test"], by_id, progress=False)
    held = json.loads((enc / "probe_held_out.json").read_text())
    assert set(held) == set(json.loads((enc / "probe.json").read_text()))
    assert all(np.isfinite(v["r2"]) and v["n_test"] >= 2 and "held_out" in v["features"] for v in held.values())
    assert 0 < res["rows"]["held_out"]["feature_cosine_to_seen"] < 1
    ids = (root / "smoke" / "data" / "test.txt").read_text().split()[:2]
    (renders / "held_out" / "videos" / f"{ids[1]}.npy").unlink()
    with pytest.raises(FileNotFoundError, match=ids[1]):
        unseen_appearance.held_out_videos(renders, ids)


@pytest.mark.xdist_group("smoke_reproduction")
def test_collect_then_cross_machine_finds_a_cache_identical_to_what_it_collected(cache, tmp_path, monkeypatch):
    """`motionduet-lite collect` copies the smoke cache's small outputs; the cross-machine study then compares
    the same cache with them: every stage identical, the evaluator's loss never differing."""
    from motionduet_lite.repro import collect, training
    from motionduet_lite.studies import cross_machine
    root, _ = cache
    monkeypatch.setenv("MOTIONDUET_CACHE", str(root))
    monkeypatch.setattr(collect, "REPO", tmp_path)
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    monkeypatch.setattr(paths, "weights_dir", lambda: tmp_path / "weights")
    assert collect.run(argparse.Namespace(profile="smoke", card_only=False, stage_log="")) == 0
    committed = tmp_path / "results" / "smoke"
    assert (committed / "clean" / "kept.txt").is_file() and list((committed / "runs" / "results").glob("*.json"))
    vae = tmp_path / "vae.json"
    from motionduet_lite import config as C
    from motionduet_lite.repro.common import data_root, root_hash
    vae.write_text(json.dumps({"data": root_hash(data_root(C.load("smoke")))}))
    out = tmp_path / "cross.json"
    assert cli.main(["study", "cross_machine", "--profile", "smoke", "--runs", "", "--committed", str(committed),
                     "--shipped-vae", str(vae), "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["data"]["identical"] and d["renders"]["identical"] and d["cleaning"]["kept.txt"]
    assert d["evaluator"]["loss"]["first_differing_step"] is None
    assert cross_machine.readme_sentence(d).startswith("On another machine")


@pytest.mark.xdist_group("smoke_reproduction")
def test_vae_fit_walks_trains_on_training_walks_and_scores_their_steps(cache, monkeypatch, capsys):
    from motionduet_lite import config, io as mio, repro
    from motionduet_lite.studies import vae
    root, _ = cache
    monkeypatch.setenv("MOTIONDUET_CACHE", str(root))
    cfg = config.load("smoke")
    meta = mio.load_json(repro.data_root(cfg) / "metadata.json")["clips"]
    train = (repro.data_root(cfg) / "train.txt").read_text().split()
    walks = [c for c in train if c in meta and [s["action"] for s in meta[c]["segments"]] == ["walk"]]
    # a curriculum on another action's lone clips (the smoke data's runs): the fit's weights are kept, a fit
    # starts from a checkpoint, and the whole data continues from the fit
    runs = [c for c in train if c in meta and [s["action"] for s in meta[c]["segments"]] == ["run"]]
    assert len(runs) >= 2
    res = vae.fit_walks("runs", [], n_clips=4, steps=2, batch=2, every=1, profile="smoke", action="run")
    fit = vae.study_dir("runs", "smoke") / "fit"
    assert res["action"] == "run" and res["clips"] == min(4, len(runs)) and (fit / "model.safetensors").is_file()
    again = vae.fit_walks("runs2", [], n_clips=4, steps=1, batch=2, every=1, profile="smoke", action="run",
                          init=str(fit))
    assert again["init"] == str(fit) and [p["step"] for p in again["curve"]] == [0, 1]   # 0: the checkpoint
    assert all(0 <= p["checks"][0] <= p["checks"][1] for p in res["curve"] + again["curve"])
    mixed = vae.fit_walks("mixed", [], n_clips=100, steps=1, batch=2, every=1, profile="smoke", action="run+walk")
    assert mixed["action"] == "run+walk" and mixed["clips"] >= res["clips"]          # lone runs and walks together
    assert cli.main(["study", "vae", "train", "after_fit", "--profile", "smoke", "--max-steps", "1",
                     "--set", "vae.steps=1", "--init", str(fit)]) == 0
    if len(walks) < 2:                                            # too few walks to fit: named in one line
        assert cli.main(["study", "vae", "fit-walks", "tiny", "--profile", "smoke", "--batch", "2"]) == 2
        assert "single-action walk clips" in capsys.readouterr().err
        return
    res = vae.fit_walks("tiny", ["vae.lr=0.001"], n_clips=4, steps=3, batch=2, every=2, profile="smoke")
    assert [p["step"] for p in res["curve"]] == [2, 3] and res["clips"] == min(4, len(walks))
    assert all(np.isfinite(p["stride_ratio"]) and p["mpjpe_mm"] > 0 for p in res["curve"])
    assert res["overrides"] == ["vae.lr=0.001"]
    assert all(("test_mpjpe_mm" in p) == (res["test_walks"] > 0) for p in res["curve"])   # unseen walks too
    assert "fit_walks" not in json.loads(vae.RESULTS.read_text()) or "tiny" not in \
        json.loads(vae.RESULTS.read_text())["fit_walks"]          # only the lite profile writes the study JSON


def test_vae_study_until_means_the_next_such_time():
    import datetime as dt
    from motionduet_lite.studies.vae import stop_time
    utc = dt.timezone.utc
    late = dt.datetime(2026, 12, 23, 23, 40, tzinfo=utc)
    assert stop_time("02:00", late) == dt.datetime(2026, 12, 24, 2, 0, tzinfo=utc)     # past midnight: tomorrow
    assert stop_time("23:50", late) == dt.datetime(2026, 12, 23, 23, 50, tzinfo=utc)   # later today
    with pytest.raises(ValueError, match="--until '2am': expected a UTC time of day HH:MM"):
        stop_time("2am", late)


def test_the_docs_quote_the_vae_long_run_and_the_fits_from_the_committed_json():
    from motionduet_lite import io as mio
    from motionduet_lite.studies import vae
    d = mio.load_json(paths.REPO_ROOT / "results" / "lite" / "vae_study.json")
    text = " ".join((paths.REPO_ROOT / "docs" / "studies.md").read_text().split())
    assert " ".join(vae.long_run_sentence(d, "allenc_long").split()) in text
    assert " ".join(vae.long_run_sentence(d, "gait_long").split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["allenc_nonoise_1200", "allenc_all78_test_2400"]).split()) in text
    assert " ".join(vae.gait_rows_sentence(d, ["four_cycle_gait", "gait4_3000"]).split()) in text
    assert " ".join(vae.train_walks_sentence(d, ["one_cycle", "four_cycle"]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_from4"]).split()) in text
    assert " ".join(vae.fit_checks_sentence(d, "punch_lean_fit").split()) in text       # punches and leans
    assert " ".join(vae.gait_rows_sentence(d, ["four_cycle_gait", "walks_fit_only", "walks_then_all"]).split()) in text
    assert " ".join(vae.long_run_sentence(d, "walks_then_all").split()) in text
    assert " ".join(vae.gait_rows_sentence(d, ["walks_then_all_lr1e4", "walks_then_all_g20", "loco100_1000"]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_round2"]).split()) in text
    assert " ".join(vae.gait_rows_sentence(d, ["walks_then_all", "walks_then_all2"]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_round3"]).split()) in text
    assert " ".join(vae.gait_rows_sentence(d, ["walks_then_all3"]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_round4"]).split()) in text
    assert " ".join(vae.gait_rows_sentence(d, ["walks_then_all4"]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_round4c"]).split()) in text
    assert " ".join(vae.contact_sentence(d, [("walks_then_all4c", "walks_then_all4")]).split()) in text
    assert " ".join(vae.fit_walks_more_sentence(d, ["walks_round5c"]).split()) in text
    assert " ".join(vae.contact_sentence(d, [("walks_then_all5c", "walks_then_all4c")], " the round before").split()) in text
    ents = [c["restarts"] for c in d["chain"]["cycles"]]
    rounds = dict(zip(ents[1::2], ["walks_then_all", "walks_then_all2", "walks_then_all3", "walks_then_all4"]))
    assert " ".join(vae.chain_sentence(d, rounds).split()) in text
    assert " ".join(vae.shipped_sentence(d).split()) in text
    from motionduet_lite import config as C
    from motionduet_lite import repro as X
    from motionduet_lite.repro import training
    lite = C.load("lite")                                      # the chain's last cycle is the lite profile's VAE
    assert ",".join(lite.vae.restarts) == ents[-1]
    assert training.vae_dir(lite, X.data_root(lite)).name == d["chain"]["cycles"][-1]["key"]
    shipped = mio.load_json(training.SHIPPED / "lite" / "vae" / "config.json")
    assert shipped["config_hash"] == mio.config_hash(lite.vae)                 # and it is the one shipped


def test_the_recipe_table_in_the_docs_is_the_committed_time_to_quality_rows():
    """docs/reproduce.md's time-to-quality table is every baseline row of results/lite/time_to_quality.json (the
    rows on the lite profile's present VAE), and its account of the full model is that file's ours_filtered rows."""
    from motionduet_lite import io as mio
    from motionduet_lite.studies import convergence as conv
    text = (paths.REPO_ROOT / "docs" / "reproduce.md").read_text()
    block = text.split("<!-- generated:time_to_quality -->\n")[1].split("<!-- /generated:time_to_quality -->")[0]
    data = mio.load_json(conv.TIME_TO_QUALITY)
    keys = conv.recipe_keys(data)
    assert len(keys) == len(block.splitlines()) - 2 and "baseline@2000" in keys
    assert conv.time_to_quality_table(data, keys) == block
    assert " ".join(conv.full_model_sentence(data).split()) in " ".join(text.split())
    from motionduet_lite import config
    lite = config.load("lite")                        # every row decodes with the lite profile's VAE
    from motionduet_lite import repro as X
    from motionduet_lite.repro import training
    vae = training.vae_dir(lite, X.data_root(lite)).name
    assert {r["vae"] for r in data["rows"].values()} == {vae}


def test_the_recipe_attributes_in_the_docs_are_the_committed_quality_rows():
    from motionduet_lite import io as mio
    from motionduet_lite.studies import convergence as conv
    text = (paths.REPO_ROOT / "docs" / "reproduce.md").read_text()
    said = text.split("<!-- generated:recipe_attributes -->\n")[1].split("\n<!-- /generated:recipe_attributes -->")[0]
    data = mio.load_json(conv.TIME_TO_QUALITY)
    quality = mio.load_json(paths.REPO_ROOT / "results" / "lite" / "quality_lite_vae.json")
    labels = [part.rsplit(": ", 1)[0] for part in said.rstrip(".").split("; ")[:-1]]
    keys = [next(k for k in conv.recipe_keys(data) if conv.RunKey.from_key(k).label == lab) for lab in labels]
    assert keys and conv.recipe_attributes_sentence(data, quality, keys) + "." == said


def test_the_docs_quote_the_varied_encoder_and_its_model_from_the_committed_files():
    from motionduet_lite import config
    from motionduet_lite import io as mio
    from motionduet_lite.studies import unseen_appearance as u
    text = " ".join((paths.REPO_ROOT / "docs" / "findings.md").read_text().split())
    res = paths.REPO_ROOT / "results" / "lite"
    key = "ours_filtered[render.appearance=varied][vae.finetune_steps=6000][vae.finetune_decay=1600][vae.finetune_cycles=3]@2000"
    assert " ".join(u.encoder_probe_sentence().split()) in text
    assert " ".join(u.longer_finetune_sentence().split()) in text
    assert " ".join(u.augment_sentence().split()) in text
    assert " ".join(u.patch_sentence().split()) in text
    said = u.varied_sentence(mio.load_json(res / "unseen_appearance_varied.json"),
                             mio.load_json(res / "convergence.json"), key)
    assert " ".join(said.split()) in text
    # the encoders of frame differences (the lite profile's), and the full model on them, raw and centred tokens
    assert " ".join(u.delta_sentence().split()) in text
    models = "results/lite/unseen_appearance_models.json"
    for key, study in (("ours_filtered[denoiser.video_input=tokens]@2000", "unseen_appearance_delta.json"),
                       ("ours_filtered@2000", "unseen_appearance_centred.json")):
        said = u.varied_sentence(mio.load_json(res / study), mio.load_json(paths.REPO_ROOT / models), key, models,
                                 f"results/lite/{study}")
        assert " ".join(said.split()) in text
    lite = config.load("lite")
    assert lite.video.frames == "delta" and lite.denoiser.video_input == "centred"
