"""The experiment grid behind the tables (repro/): coverage of every table row, buckets, one run end to end."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from motionduet_lite import config as C
from motionduet_lite import io as mio
from motionduet_lite import repro as X
from motionduet_lite.repro import paper


def _keys(runs):
    keys = set()
    for r in runs:
        for k, _ in r.rows:
            keys.add(k.key)
            keys.update(a.key for a in r.aliases.get(k, ()))
        if r.real_key:
            keys.add(r.real_key.key)
    return keys


def test_lite_grid_fills_every_keyed_row_of_the_paper_tables():
    keys = _keys(X.grid(C.load("lite")))
    lambdas_printed = {paper.lambda_key(lam) for lam in paper._LAMBDA}
    missing = {row.key for t in paper.METRIC_TABLES for row in t.rows
               if row.key and row.key not in keys and row.key not in lambdas_printed}
    assert not missing
    # the lambda sweep: the default plus the configured values
    assert {paper.lambda_key(v) for v in (0.1, *C.load("lite").exp.lambdas)} <= keys
    assert len(X.grid(C.load("lite"))) >= 27


def test_grid_names_are_unique_and_restriction_is_checked():
    runs = X.grid(C.load("smoke"))
    assert len({r.name for r in runs}) == len(runs)
    keys = [k.key for r in runs for k, _ in r.rows]
    assert len(keys) == len(set(keys))                       # each result key is written by one run only
    sub = X.grid(C.load("smoke", ["exp.runs=baseline,ours"]))
    assert [r.name for r in sub] == ["ours", "baseline"]
    with pytest.raises(ValueError, match="unknown run"):
        X.grid(C.load("smoke", ["exp.runs=nope"]))


def test_seed_replicas_cover_every_claim_row():
    from motionduet_lite.repro import claims
    cfg = C.load("lite", ["exp.seeds=1,2,3,4", "exp.seed_runs=claims"])
    runs = {r.name: r for r in X.grid(cfg)}
    base = {r.name: r for r in X.grid(C.load("lite", ["exp.seeds="]))}
    for name in X.claim_runs(cfg):
        for k in (1, 2, 3, 4):
            rep = runs[f"{name}@seed{k}"]
            assert rep.seed == k and rep.aliases == {} and rep.real_key is None
            assert [str(key) for key, _ in rep.rows] == [f"{key}@seed{k}" for key, _ in base[name].rows]
            assert [st for _, st in rep.rows] == [st for _, st in base[name].rows]
    # the CFG row of seed k samples seed k's ours_filtered weights
    assert runs["sweep:cfg@seed3"].train_from == "ours_filtered@seed3"
    # every row a claim compares is a row of a replicated run (or an alias of one)
    keys = {str(k) for r in X.grid(cfg) for k, _ in r.rows}
    for key in ("baseline", "baseline_auto", "ours_text_only", "ours_filtered_text_only", "fusion:add",
                "fusion:concat", "loss:infonce", paper.CFG_KEY, paper.lambda_key(100.0), "encoder:big_zeroshot"):
        assert f"{key}@seed4" in keys, key
    assert set(claims.STANDARD_FUSIONS) <= {n.split(":", 1)[1] for n in X.claim_runs(cfg) if n.startswith("fusion:")}
    names = [r.name for r in X.grid(cfg)]
    assert len(names) == len(set(names))
    with pytest.raises(ValueError, match="seed_runs: unknown run"):
        X.grid(C.load("lite", ["exp.seed_runs=nope"]))
    with pytest.raises(ValueError, match="seeds"):
        X.grid(C.load("lite", ["exp.seeds=0"]))


def test_sweep_runs_reuse_the_weights_of_ours_filtered():
    runs = X.grid(C.load("lite"))
    sweeps = [r for r in runs if r.train_from]
    # each sweep samples ours_filtered's weights; a seed replica of a sweep, those of the same seed's replica
    assert sweeps and all(r.train_from == "ours_filtered" + (f"@seed{r.seed}" if r.seed else "") for r in sweeps)
    n_rows = sum(len(r.rows) for r in sweeps if not r.seed)
    cfg = C.load("lite")
    assert n_rows == len(cfg.exp.sweep) * len(cfg.exp.omegas)   # minus the default setting, plus CFG


def test_length_buckets_are_deterministic_and_tight():
    rng = np.random.default_rng(0)
    lengths = rng.integers(40, 197, 500).tolist()
    b = X.LengthBuckets(lengths, 32, seed=3)
    assert np.array_equal(b.sample(7), X.LengthBuckets(lengths, 32, seed=3).sample(7))   # a resumed run agrees
    assert not np.array_equal(b.sample(7), b.sample(8))
    spreads = [np.ptp(np.asarray(lengths)[b.sample(s)]) for s in range(50)]
    assert np.median(spreads) < 0.1 * np.ptp(lengths)
    with pytest.raises(ValueError):
        X.LengthBuckets([], 4)


def test_length_buckets_draw_every_item_about_equally():
    rng = np.random.default_rng(1)
    lengths = rng.integers(40, 197, 1000).tolist()
    b = X.LengthBuckets(lengths, 32, seed=0)
    epochs = 8
    counts = np.bincount(np.concatenate([b.sample(s) for s in range(epochs * b.n_batches)]), minlength=1000)
    assert counts.min() == counts.max() == epochs                     # once per epoch, longest items included
    sizes = {len(b.sample(s)) for s in range(b.n_batches)}
    assert max(sizes) - min(sizes) <= 1 and min(sizes) >= 32
    # batches change between epochs, and stay tight apart from the one run that wraps around
    assert not any(np.array_equal(np.sort(b.sample(0)), np.sort(x)) for x in b.epoch(1))
    spreads = np.sort([np.ptp(np.asarray(lengths)[x]) for x in b.epoch(3)])
    assert spreads[-2] < 0.1 * np.ptp(lengths)
    # a step drawn out of order (a resumed run) gives the same batch
    assert np.array_equal(X.LengthBuckets(lengths, 32, seed=0).sample(5 * b.n_batches + 3), b.sample(5 * b.n_batches + 3))


def test_weighted_length_buckets_draw_by_weight_and_stay_deterministic():
    rng = np.random.default_rng(2)
    lengths = rng.integers(40, 197, 600).tolist()
    w = np.ones(600)
    w[:30] = 10.0                                                     # 30 rare items, each 10 times as likely
    b = X.LengthBuckets(lengths, 32, seed=0, weights=w)
    draws = np.concatenate([b.sample(s) for s in range(20 * b.n_batches)])
    counts = np.bincount(draws, minlength=600)
    assert len(draws) == 20 * 600                                     # an epoch is still len(lengths) draws
    ratio = counts[:30].mean() / counts[30:].mean()
    assert 8.0 < ratio < 12.0
    assert np.array_equal(X.LengthBuckets(lengths, 32, seed=0, weights=w).sample(77), b.sample(77))
    spreads = [np.ptp(np.asarray(lengths)[b.sample(s)]) for s in range(50)]
    assert np.median(spreads) < 0.1 * np.ptp(lengths)                 # batches still of similar lengths
    # no weights: the unweighted epochs, unchanged
    assert np.array_equal(X.LengthBuckets(lengths, 32, seed=0).sample(5), X.LengthBuckets(lengths, 32, seed=0).sample(5))
    for bad in (np.ones(5), -w, np.zeros(600), np.full(600, np.nan)):
        with pytest.raises(ValueError, match="weights"):
            X.LengthBuckets(lengths, 32, weights=bad)


def test_action_weights_count_actions_and_follow_sub_segments(tmp_path):
    from motionduet_lite.dataset import Caption
    clips = {"000001": {"segments": [{"action": "walk", "start": 0.0, "end": 3.0}]},
             "000002": {"segments": [{"action": "walk", "start": 0.0, "end": 3.0}]},
             "000003": {"segments": [{"action": "walk", "start": 0.0, "end": 3.0}]},
             "000004": {"segments": [{"action": "walk", "start": 0.0, "end": 2.0},
                                     {"action": "punch", "start": 2.05, "end": 4.0}]}}
    mio.save_json(tmp_path / "metadata.json", {"clips": clips})
    cap = lambda a, b: Caption("x", [], a, b)                          # noqa: E731
    items = [("000001", None, [cap(0, 0)]), ("000002", None, [cap(0, 0)]), ("000003", None, [cap(0, 0)]),
             ("000004", None, [cap(0, 0)]), ("000004#0", None, [cap(0.0, 2.0)]), ("000004#1", None, [cap(2.05, 4.0)])]
    w = X.action_weights(tmp_path, items, 1.0)
    # walk: 5 items (4 whole clips hold it, and 000004#0); punch: 2 (000004, its rarest, and 000004#1)
    assert np.allclose(w, [1 / 5, 1 / 5, 1 / 5, 1 / 2, 1 / 5, 1 / 2])
    assert np.allclose(X.action_weights(tmp_path, items, 0.5), np.sqrt(w))
    with pytest.raises(FileNotFoundError, match="metadata.json"):
        X.action_weights(tmp_path / "none", items, 1.0)
    with pytest.raises(ValueError, match="000009"):
        X.action_weights(tmp_path, [("000009", None, [cap(0, 0)])], 1.0)
    with pytest.raises(ValueError, match="finetune_balance"):
        C.load("smoke", ["vae.finetune_balance=0.5"])                   # only a restart is weighted
    cfg = C.load("smoke", ["vae.finetune_steps=10", "vae.finetune_cycles=2", "vae.finetune_balance=0.5"])
    from motionduet_lite.repro import training
    assert training.previous_cycle_config(cfg).vae.finetune_balance == 0.0
    assert mio.config_hash(C.load("smoke").vae) == mio.config_hash(C.load("smoke", ["vae.finetune_balance=0"]).vae)


def test_view_of_is_fixed_and_covers_the_cameras():
    views = [X.view_of(f"{i:06d}", 4) for i in range(200)]
    assert set(views) == {0, 1, 2, 3} and X.view_of("000123", 4) == X.view_of("000123", 4)


def test_random_drop_control_drops_as_many_clips_seeded():
    train = [f"{i:06d}" for i in range(200)]
    filtered = [c for c in train if int(c) % 5]                         # the cleaning removed 40
    keep0 = X.random_drop_ids(train, filtered, 0, 7)
    assert len(keep0) == len(filtered) and keep0 <= set(train)           # same count, only training clips
    assert X.random_drop_ids(train, filtered, 0, 7) == keep0            # seeded: same seed, same list
    keep1 = X.random_drop_ids(train, filtered, 1, 7)
    assert keep1 != keep0 and len(keep1) == len(filtered)
    assert keep0 != set(filtered)                                         # not the cleaning's own choice
    assert X.random_drop_ids(train, train, 3, 7) == set(train)           # nothing removed, nothing dropped
    # the grid: one control per training seed of baseline_filtered, text-only, on the filtered test set
    for prof in ("smoke", "lite"):
        cfg = C.load(prof)
        runs = {r.name: r for r in X.grid(cfg)}
        drops = [r for r in runs.values() if r.split.startswith(X.RANDOM_DROP)]
        seeds = sorted(r.seed for r in drops)
        assert seeds == sorted((0, *cfg.exp.seeds))
        assert all(r.denoiser == runs["baseline_filtered"].denoiser for r in drops)


def test_random_drop_split_reads_the_cleaning_and_train_lists(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    root = tmp_path / "data"
    (root / "new_joint_vecs").mkdir(parents=True)
    train = [f"{i:06d}" for i in range(30)]
    (root / "train.txt").write_text("\n".join(train))
    cfg = C.load("smoke", [f"data.root={root}"])
    with pytest.raises(FileNotFoundError, match="cleaning stage"):
        X.train_ids(cfg, f"{X.RANDOM_DROP}0")
    from motionduet_lite import paths
    (paths.stage_dir("smoke", "clean") / "train_filtered.txt").write_text("\n".join(train[:21]))
    got = X.train_ids(cfg, f"{X.RANDOM_DROP}0")
    assert len(got) == 21 and got <= set(train) and got == X.train_ids(cfg, f"{X.RANDOM_DROP}0")


def test_filtered_runs_need_the_cleaning_stage(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="cleaning stage"):
        X.train_ids(C.load("smoke"), "filtered")
    assert X.train_ids(C.load("smoke"), "all") is None


def test_one_text_only_run_trains_evaluates_and_is_skipped_when_done(tmp_path, monkeypatch):
    """The baseline needs no renders: data -> VAE -> evaluator -> bank -> denoiser -> protocol -> result JSON."""
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    over = ["exp.runs=baseline"]
    cfg = C.load("smoke", over)
    out = X.run_task(cfg, "baseline")
    assert sorted(out["evaluated"]) == ["baseline", "baseline_auto", "real"]
    res = json.loads(X.result_path(cfg, "baseline").read_text())
    assert res["replications"] == cfg.eval.replications
    assert set(res["metrics"]) == set(paper.METRICS)
    assert res["setting"]["sampling"]["mode"] == cfg.exp.baseline_guidance
    real = json.loads(X.result_path(cfg, "real").read_text())
    assert "MultiModality" not in real["metrics"]
    assert all(np.isfinite(v["mean"]) for v in res["metrics"].values())
    again = X.run_task(cfg, "baseline")                            # weights and results are reused
    assert again["evaluated"] == []
    bank = X.Bank.load(X.build_bank(cfg, *X.train_vae(cfg, progress=False)[:2], progress=False).folder)
    assert bank.latent.shape[0] == len(bank.item_ids) == len(bank.lengths)
    with pytest.raises(KeyError, match="no text feature"):
        bank.text_for(["a caption nobody wrote"])
    # the random-drop control: trains on train.txt less as many clips as the cleaning removed (here a made-up
    # cleaning that removed a quarter), evaluated on the filtered test set
    from motionduet_lite import paths
    root = X.data_root(cfg)
    train = (root / "train.txt").read_text().split()
    clean = paths.stage_dir("smoke", "clean")
    (clean / "train_filtered.txt").write_text("\n".join(train[: len(train) * 3 // 4]))
    (clean / "kept.txt").write_text((root / "all.txt").read_text())
    drop = X.run_task(C.load("smoke", ["exp.runs=baseline_random_drop"]), "baseline_random_drop")
    assert drop["evaluated"] == ["baseline_random_drop"]
    assert len(X.train_ids(cfg, f"{X.RANDOM_DROP}0")) == len(train) * 3 // 4


def test_torchrun_two_gloo_processes_train_one_run(tmp_path):
    """`motionduet-lite train` under torchrun: 2 CPU processes share each batch; rank 0 writes the run."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "MOTIONDUET_CACHE": str(tmp_path), "OMP_NUM_THREADS": "1"}
    torchrun = Path(sys.executable).parent / "torchrun"
    out = subprocess.run([str(torchrun), "--nproc_per_node=2", "-m", "motionduet_lite.cli", "train", "baseline",
                          "--profile", "smoke"], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "on 2 process(es)" in out.stdout
    states = list((tmp_path / "smoke" / "runs" / "denoisers").glob("baseline-*/ckpt/state.json"))
    assert len(states) == 1
    state = json.loads(states[0].read_text())
    assert state["step"] == C.load("smoke").denoiser.steps
    assert (states[0].parent.parent / "pipeline" / "config.json").is_file()


def test_sweep_rows_pass_their_guidance_per_call_and_leave_the_pipeline_alone():
    import dataclasses

    import torch

    from motionduet_lite.pipeline import MotionDuetPipeline

    cfg = C.load("smoke", ["denoiser.fusion=none"])
    torch.manual_seed(0)
    pipe = MotionDuetPipeline.from_config(cfg)
    before = dataclasses.replace(pipe.guidance_cfg)

    class FakeBank:
        def text_for(self, captions):
            return torch.ones(len(captions), cfg.denoiser.text_dim)

    batch = {"m_lens": [40, 44], "caption": ["a", "b"], "id": ["000001", "000002"]}
    rows = [s for _, s in X.guidance_rows(cfg)["noise:0.1"]]
    outs = []
    for setting in rows:
        gen = X.make_generator(cfg, pipe, FakeBank(), ({}, None), setting, seed=3)
        outs.append(gen(batch)[0])
        assert pipe.guidance_cfg == before                                   # never mutated
    want = pipe(torch.ones(2, cfg.denoiser.text_dim), torch.tensor([40, 44]), mode="auto", omega=rows[0]["omega"],
                generator=torch.Generator().manual_seed(3), n_steps=cfg.exp.sample_steps, progress=False,
                return_joints=False, guidance=dataclasses.replace(before, perturb="noise", p=0.1))["features_norm"]
    assert torch.equal(outs[0], want)                                        # the row's guidance reached the call
    assert not torch.equal(outs[0], outs[1])                                 # and the omegas differ
    assert X.row_guidance(before, {"perturb": "dropout", "p": 0.05}).p == 0.05
    with pytest.raises(ValueError, match="guidance.p=2.0"):
        X.row_guidance(before, {"p": 2.0})


def test_grid_keys_are_typed_and_seed_replicas_keep_their_base():
    runs = X.grid(C.load("lite", ["exp.seed_runs=baseline_filtered,fusion:duet,ours_filtered"]))
    replicas = [k for r in runs for k, _ in r.rows if k.seed]
    # every row of a replicated run (exp.seed_runs) is replicated: the claims compare the auto / text-only rows too
    assert {k.base.key for k in replicas} == {"baseline_filtered", "baseline_filtered_auto", "fusion:duet",
                                              "ours_filtered", "ours_filtered_text_only", "baseline_random_drop"}
    assert all(X.result_path(C.load("lite"), k).name == k.filename + ".json" for r in runs for k, _ in r.rows)
    assert X.result_path(C.load("lite"), "guidance:dropout0.1:omega1").name == "guidance__dropout0.1__omega1.json"


def test_shipped_vae_is_reused_only_for_its_config_and_data(tmp_path, monkeypatch):
    """reproduce reuses weights/<profile>/vae when its config and data hashes match; --retrain vae trains anew."""
    from motionduet_lite.repro import training
    from motionduet_lite.repro import reproduce
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "first"))
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    cfg = C.load("smoke")
    vae, folder, hist = X.train_vae(cfg, progress=False)
    dst = training.ship_vae(cfg, folder / "ckpt", {"scores": {"rec_mse": 1.0}})
    meta = json.loads((dst / "config.json").read_text())
    assert meta["config_hash"] and meta["steps"] == cfg.vae.steps and meta["scores"] == {"rec_mse": 1.0}
    with pytest.raises(ValueError, match="trained 20 steps"):
        training.ship_vae(C.load("smoke", ["vae.steps=30"]), folder / "ckpt")

    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "second"))        # a fresh cache, the same data
    reproduce.run_stages("smoke", only=["data"])
    summary = training.stage_vae(cfg)
    assert summary["shipped"] and summary["train_seconds"] == meta["train_seconds"]
    again, _, _ = X.train_vae(cfg, progress=False)
    for k, v in vae.state_dict().items():
        assert torch.equal(v, again.state_dict()[k]), k
    other = C.load("smoke", ["vae.lr=0.002"])                               # another config: not reused
    assert training.shipped_vae(other, X.data_root(other)) is None

    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "third"))
    log = reproduce.run_stages("smoke", only=["data", "vae"], retrain=["vae"])
    assert log["vae"]["summary"]["shipped"] is None
    with pytest.raises(ValueError, match="ship no weights"):
        reproduce.run_stages("smoke", only=["data"], retrain=["render"])


def test_a_second_vae_cycle_starts_from_the_first_and_ships_both_losses(tmp_path, monkeypatch):
    """vae.finetune_steps: a warm restart from the first cycle's weights (its own folder, reused), shipped whole."""
    from motionduet_lite.repro import training
    from motionduet_lite.train import load_checkpoint
    from motionduet_lite.models import MotionVAE
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    cfg = C.load("smoke", ["vae.finetune_steps=10", "vae.finetune_decay=4"])
    first_cfg = training.first_cycle_config(cfg)
    assert mio.config_hash(first_cfg.vae) == mio.config_hash(C.load("smoke").vae)   # hash-neutral at 0
    _, first, _ = X.train_vae(first_cfg, progress=False)
    vae, folder, hist = X.train_vae(cfg, progress=False)
    assert folder != first and len(hist["step"]) == 10 and hist["step"][0] == 0
    # the second cycle started from the first cycle's weights: one step of it moves them only a little
    start = MotionVAE(first_cfg.vae)
    load_checkpoint(first / "ckpt", start)
    fresh = MotionVAE(first_cfg.vae)
    w = "out.weight"
    moved = (vae.state_dict()[w] - start.state_dict()[w]).norm()
    assert moved < 0.5 * (fresh.state_dict()[w] - start.state_dict()[w]).norm()
    with pytest.raises(ValueError, match="first cycle"):
        training.ship_vae(cfg, folder / "ckpt")
    dst = training.ship_vae(cfg, folder / "ckpt", first_cycle=first / "ckpt")       # the profile's one shipped VAE
    assert dst == tmp_path / "weights" / "smoke" / "vae"
    meta = json.loads((dst / "config.json").read_text())
    assert meta["steps"] == cfg.vae.steps + 10 and (dst / "first_cycle_losses.csv").is_file()
    assert meta["config_hash"] == mio.config_hash(cfg.vae) != mio.config_hash(first_cfg.vae)
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "fresh"))       # a fresh cache reuses the shipped cycle
    from motionduet_lite.repro import reproduce
    reproduce.run_stages("smoke", only=["data"])
    again, again_folder, _ = X.train_vae(cfg, progress=False)
    assert not (again_folder.parent / first.name).exists()                 # the first cycle was not retrained
    for k, t in vae.state_dict().items():
        assert torch.equal(t, again.state_dict()[k]), k
    with pytest.raises(ValueError, match="finetune_decay"):
        C.load("smoke", ["vae.finetune_steps=10", "vae.finetune_decay=11"])
    # a third cycle (finetune_cycles=2) starts from the shipped second one, which is not trained again
    third_cfg = C.load("smoke", ["vae.finetune_steps=10", "vae.finetune_decay=4", "vae.finetune_cycles=2"])
    assert training.previous_cycle_config(third_cfg).vae == cfg.vae
    third, third_folder, third_hist = X.train_vae(third_cfg, progress=False)
    assert third_folder not in (again_folder, first) and len(third_hist["step"]) == 10
    assert (again_folder / "ckpt" / "state.json").is_file()              # the second cycle: copied, not retrained
    assert any(not torch.equal(t, again.state_dict()[k]) for k, t in third.state_dict().items())
    with pytest.raises(ValueError, match="2 in all"):
        training.ship_vae(third_cfg, third_folder / "ckpt", first_cycle=first / "ckpt")
    dst3 = training.ship_vae(third_cfg, third_folder / "ckpt", first_cycle=[first / "ckpt", again_folder / "ckpt"])
    meta3 = json.loads((dst3 / "config.json").read_text())
    assert meta3["steps"] == cfg.vae.steps + 20 and (dst3 / "cycle2_losses.csv").is_file()
    with pytest.raises(ValueError, match="finetune_cycles"):
        C.load("smoke", ["vae.finetune_cycles=0"])


@pytest.mark.xdist_group("smoke_reproduction")
def test_convergence_study_grows_one_run_in_stages(smoke_reproduction, tmp_path, monkeypatch):
    """The convergence study (studies/convergence.py): each stage resumes the previous one's checkpoint and is
    evaluated."""
    import shutil

    from motionduet_lite.studies import convergence as conv
    cache, _ = smoke_reproduction
    shutil.copytree(cache / "smoke" / "data", tmp_path / "smoke" / "data")
    for sub in ("vae", "evaluator", "bank"):
        shutil.copytree(cache / "smoke" / "runs" / sub, tmp_path / "smoke" / "runs" / sub)
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    data = conv.study("baseline", [20, 30], [], profile="smoke")
    first, second = data["rows"]["baseline@20"], data["rows"]["baseline@30"]
    assert first["training"]["steps"] == 20 and second["training"]["steps"] == 30
    assert second["training"]["seconds"] >= first["training"]["seconds"]            # resumed, not restarted
    hist = json.loads((tmp_path / "smoke" / "runs" / "denoisers" / second["folder"] / "ckpt" / "state.json")
                      .read_text())["history"]
    assert hist["step"][:20] == list(range(20))
    assert set(second["rows"]) == {"baseline", "baseline_auto"}
    assert all(np.isfinite(v["FID"]["mean"]) for v in second["rows"].values())
    # a cosine schedule depends on the length: each stage trains from scratch, with its moving average
    tuned = ["denoiser.schedule=cosine", "denoiser.warmup=4", "denoiser.ema=0.9"]
    data = conv.study("baseline", [20, 30], tuned, profile="smoke")
    rows = [v for k, v in data["rows"].items() if k.startswith("baseline[") and "cosine" in k]
    assert sorted(r["steps"] for r in rows) == [20, 30]
    hists = {r["steps"]: json.loads((tmp_path / "smoke" / "runs" / "denoisers" / r["folder"] / "ckpt" / "state.json")
                                    .read_text())["history"] for r in rows}
    assert hists[30]["step"][:20] == list(range(20))
    # not a copy of the 20-step run: its rate at each step follows its own length, so its losses differ
    assert hists[30]["loss"][5:20] != hists[20]["loss"][5:20]
    assert all((tmp_path / "smoke" / "runs" / "denoisers" / r["folder"] / "ckpt" / "ema.safetensors").is_file()
               for r in rows)


def test_gait_weights_draw_locomotion_more_often_and_keep_old_keys(tmp_path):
    from motionduet_lite.dataset import Caption
    clips = {"000001": {"segments": [{"action": "walk", "start": 0.0, "end": 3.0}]},
             "000002": {"segments": [{"action": "punch", "start": 0.0, "end": 3.0}]},
             "000003": {"segments": [{"action": "jog", "start": 0.0, "end": 2.0},
                                     {"action": "wave", "start": 2.05, "end": 4.0}]}}
    mio.save_json(tmp_path / "metadata.json", {"clips": clips})
    cap = lambda a, b: Caption("x", [], a, b)                          # noqa: E731
    items = [("000001", None, [cap(0, 0)]), ("000002", None, [cap(0, 0)]), ("000003", None, [cap(0, 0)]),
             ("000003#0", None, [cap(0.0, 2.0)]), ("000003#1", None, [cap(2.05, 4.0)])]
    # a clip with any locomotion segment, and the sub-segment that falls in one, are weighted; the waving part not
    assert np.allclose(X.gait_weights(tmp_path, items, 4.0), [4, 1, 4, 4, 1])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="gait_weight"):
            X.gait_weights(tmp_path, items, bad)
    with pytest.raises(ValueError, match="vae.gait_weight"):
        C.load("smoke", ["vae.gait_weight=0"])
    # at its default the field stays out of the hash: the VAEs trained before it keep their keys
    plain, weighted = C.load("smoke"), C.load("smoke", ["vae.gait_weight=4"])
    assert "gait_weight" not in json.dumps(mio._hash_view(plain.vae))
    assert mio.config_hash(plain.vae) != mio.config_hash(weighted.vae)
    assert mio.config_hash(plain.vae) == mio.config_hash(C.load("smoke", ["vae.gait_weight=1"]).vae)


def test_schedule_and_moving_average_fields_keep_old_keys_and_old_folders_load():
    from motionduet_lite import weights as W
    plain = C.load("smoke")
    assert mio.config_hash(plain.denoiser) == mio.config_hash(C.load("smoke", ["denoiser.ema=0"]).denoiser)
    tuned = C.load("smoke", ["denoiser.schedule=cosine", "denoiser.warmup=5", "denoiser.ema=0.99"])
    assert mio.config_hash(plain.denoiser) != mio.config_hash(tuned.denoiser)
    for bad in ("denoiser.schedule=linear", "denoiser.ema=1", "denoiser.warmup=-1"):
        with pytest.raises(ValueError, match=bad.split("=")[0]):
            C.load("smoke", [bad])
    # a folder saved before the fields: they read as their defaults, not as a profile's values
    saved = {k: v for k, v in mio._to_jsonable(tuned.denoiser).items() if k not in ("schedule", "warmup", "ema")}
    got = W.config_sections("x/config.json", {"denoiser": saved}, {"denoiser": C.DenoiserConfig}, "smoke")
    assert (got["denoiser"].schedule, got["denoiser"].warmup, got["denoiser"].ema) == ("constant", 0, 0.0)


def test_a_lone_clip_restart_draws_one_actions_whole_clips_and_names_a_bad_entry_before_any_work(tmp_path,
                                                                                                monkeypatch):
    """vae.restarts "ACTION:STEPS/BATCH": a warm restart on the training split's single-action clips of one
    generator action (the walks-first curriculum), at a constant rate, its draws seeded by the step; an action
    with too few clips fails before any cycle trains, naming the metadata file and the entry."""
    from motionduet_lite.repro import training
    from motionduet_lite.repro.keys import RunKey
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    cfg = C.load("smoke", ["vae.restarts=run:6/3"])
    assert training.cycle_schedule(cfg.vae) == (6, 0, 0.0, 1.0)
    assert training.vae_total_steps(cfg.vae) == cfg.vae.steps + 6
    assert training.previous_cycle_config(cfg).vae == C.load("smoke").vae
    meta = json.loads((X.data_root(cfg) / "metadata.json").read_text())["clips"]
    _, clips = training.lone_clips(cfg, "run", "test")
    assert len(clips) == 4 and all([s["action"] for s in meta[c]["segments"]] == ["run"] for c, _ in clips)
    assert all(len(m) % cfg.data.unit_length == 0 for _, m in clips)
    _, walks = training.lone_clips(cfg, "walk", "test")
    _, both = training.lone_clips(cfg, "run+walk", "test")                 # several actions joined by "+"
    assert sorted(c for c, _ in both) == sorted(c for c, _ in clips + walks)
    assert C.restart_spec("run+walk:6/3").action == "run+walk"
    with pytest.raises(ValueError, match="ACTION:STEPS/BATCH"):
        C.restart_spec("run+:6/3")
    for bad, msg in (("walkk:4/2", "holds 0 single-action 'walkk' clips"), ("run:4/9", "needs at least 9")):
        with pytest.raises(ValueError, match=msg) as e:
            X.train_vae(C.load("smoke", [f"vae.restarts={bad}"]), progress=False)
        assert "metadata.json" in str(e.value) and bad in str(e.value)
    assert not (tmp_path / "cache" / "smoke" / "runs" / "vae").exists()          # nothing trained
    torch.manual_seed(0)
    from motionduet_lite.models import MotionVAE
    vae = MotionVAE(cfg.vae)
    step_loss, ds, _ = training.lone_clip_loss(cfg, vae, "run", 3, "test")
    vae.set_feature_stats(ds.mean, ds.std)
    torch.manual_seed(1)
    a = step_loss(5)["rec"]
    torch.manual_seed(1)
    assert torch.equal(a, step_loss(5)["rec"])                       # a step's draw is its own, resumed or not
    schedules = []
    real_train = training.train

    def spy(*a, **k):
        schedules.append((a[2], k["warmup"], k["decay"]))
        return real_train(*a, **k)
    monkeypatch.setattr(training, "train", spy)
    vae_model, folder, hist = X.train_vae(cfg, progress=False)
    assert len(hist["step"]) == 6
    assert schedules == [(cfg.vae.steps, min(100, cfg.vae.steps // 10), cfg.vae.decay_steps), (6, 0, 0)]
    first = training.vae_dir(training.first_cycle_config(cfg), X.data_root(cfg))
    assert (first / "ckpt" / "state.json").is_file() and folder != first
    label = RunKey.of("baseline", ["vae.restarts=walk:400/16,2000/1000/4/1"]).vae
    assert "then 400 steps on the lone walk clips, 16 a batch;" in label and "then 2,000 steps" in label
    assert label.endswith("foot contact weighted 1)")
    with pytest.raises(ValueError, match="ACTION:STEPS/BATCH"):
        C.load("smoke", ["vae.restarts=walk:400"])


def test_a_parked_vae_chain_goes_on_in_a_fresh_cache_and_ships_whole(tmp_path, monkeypatch):
    """park_vae_cycles commits a chain between sittings (states and losses of every cycle, weights of the latest);
    a fresh cache goes on from the latest, training only the new cycle, and ship_vae ships the chain from the
    parked folders."""
    from motionduet_lite.repro import training
    monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "one"))
    two = C.load("smoke", ["vae.restarts=run:4/2"])
    vae, folder, _ = X.train_vae(two, progress=False)
    parked = training.park_vae_cycles(two)
    assert [p.name for p in parked] == [folder.name, training.vae_dir(C.load("smoke"), X.data_root(two)).name]
    assert (parked[0] / "ckpt" / "model.safetensors").is_file() and not (parked[1] / "ckpt" / "model.safetensors").exists()
    assert not (parked[0] / "ckpt" / "optimizer.safetensors").exists()           # finished: no optimiser state
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "fresh"))
    three = C.load("smoke", ["vae.restarts=run:4/2,3/1"])
    vae3, folder3, hist = X.train_vae(three, progress=False)
    assert len(hist["step"]) == 3
    assert not training.vae_dir(C.load("smoke"), X.data_root(two)).exists()       # the first cycle not retrained
    assert (training.vae_dir(two, X.data_root(two)) / "parked.json").is_file()
    again = X.train_vae(two, progress=False)[0]
    for k, t in vae.state_dict().items():
        assert torch.equal(t, again.state_dict()[k]), k
    assert len(training.park_vae_cycles(three)) == 2                             # the new cycle and the one it came from
    earlier = [training.parked_vae_dir(c, X.data_root(three)) / "ckpt" for c in training.chain_configs(three)[1:]][::-1]
    dst = training.ship_vae(three, folder3 / "ckpt", first_cycle=earlier)
    assert json.loads((dst / "config.json").read_text())["steps"] == C.load("smoke").vae.steps + 7
    assert (dst / "first_cycle_losses.csv").is_file() and (dst / "cycle2_losses.csv").is_file()


def test_vae_restarts_extend_the_chain_as_a_study_restart_would(tmp_path, monkeypatch):
    """vae.restarts: each entry one more warm restart (its own length, annealed tail, gait weight), trained by the
    reproduce stage to the same weights as the VAE study's `train --init` from the cycle before, and shipped whole
    (a shipped VAE folder standing for its own cycles)."""
    import shutil

    from safetensors.torch import load_file

    from motionduet_lite.models import MotionVAE
    from motionduet_lite.repro import reproduce, training
    from motionduet_lite.studies import vae as vs
    threads = torch.get_num_threads()
    torch.set_num_threads(1)                                   # the study trains on one thread
    try:
        monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
        monkeypatch.setattr(training, "SHIPPED", tmp_path / "weights")
        monkeypatch.setattr(vs, "REPO", tmp_path)
        two = ["vae.finetune_steps=10", "vae.finetune_decay=4"]
        cfg = C.load("smoke", two + ["vae.restarts=8/3/4"])
        assert training.cycle_schedule(cfg.vae) == (8, 3, 0.0, 4.0)
        assert training.vae_total_steps(cfg.vae) == cfg.vae.steps + 18
        assert training.previous_cycle_config(cfg).vae == C.load("smoke", two).vae
        assert mio.config_hash(C.load("smoke", two + ["vae.restarts="]).vae) == mio.config_hash(C.load("smoke", two).vae)
        vae, folder, hist = X.train_vae(cfg, progress=False)
        assert len(hist["step"]) == 8
        _, second, _ = X.train_vae(C.load("smoke", two), progress=False)       # already trained: loaded
        vs.train("chain", ["vae.steps=8", "vae.decay_steps=3", "vae.gait_weight=4"], None, 8, 8,
                 init=str(second / "ckpt"), profile="smoke")
        study = MotionVAE(cfg.vae)
        study.load_state_dict(load_file(str(vs.study_dir("chain", "smoke") / "ckpt" / "model.safetensors")))
        for k, t in vae.state_dict().items():
            assert torch.equal(t, study.state_dict()[k]), k
        # a restart's own foot-contact weight is the study's vae.contact_weight for that run
        feet = C.load("smoke", two + ["vae.restarts=8/3/4/1"])
        vae_c, _, _ = X.train_vae(feet, progress=False)
        vs.train("chain_c", ["vae.steps=8", "vae.decay_steps=3", "vae.gait_weight=4", "vae.contact_weight=1"], None,
                 8, 8, init=str(second / "ckpt"), profile="smoke")
        study_c = vs.study_dir("chain_c", "smoke") / "ckpt"
        assert "contact" in open(study_c / "losses.csv").readline()
        got = load_file(str(study_c / "model.safetensors"))
        assert any(not torch.equal(t, vae.state_dict()[k]) for k, t in vae_c.state_dict().items())
        for k, t in vae_c.state_dict().items():
            assert torch.equal(t, got[k]), k
        # shipped: the two-cycle VAE as a shipped folder stands for its two cycles
        first = training.vae_dir(training.first_cycle_config(cfg), X.data_root(cfg))
        two_cfg = C.load("smoke", two)
        shipped_two = shutil.copytree(training.ship_vae(two_cfg, second / "ckpt", first_cycle=first / "ckpt"),
                                      tmp_path / "shipped_two")                   # a VAE shipped before the chain
        with pytest.raises(ValueError, match="2 in all"):
            training.ship_vae(cfg, folder / "ckpt", first_cycle=first / "ckpt")
        dst = training.ship_vae(cfg, vs.study_dir("chain", "smoke") / "ckpt", first_cycle=[shipped_two])
        meta = json.loads((dst / "config.json").read_text())
        assert meta["steps"] == cfg.vae.steps + 18 and meta["config_hash"] == mio.config_hash(cfg.vae)
        assert (dst / "first_cycle_losses.csv").is_file() and (dst / "cycle2_losses.csv").is_file()
        monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "fresh"))           # reused on a fresh cache
        reproduce.run_stages("smoke", only=["data"])
        assert training.shipped_vae(cfg, X.data_root(cfg)) == dst / "ckpt"
        with pytest.raises(ValueError, match="vae.restarts"):
            C.load("smoke", ["vae.restarts=8/9"])
    finally:
        torch.set_num_threads(threads)
