"""The denoiser grid on several machines: `reproduce --shard i/n` trains and evaluates one part of the grid,
`reproduce --merge` checks the shards' manifests, copies their results back and runs the rest; the merged
results and tables equal an unsharded run's byte for byte (docs/reproduce.md, Running the grid on several
machines).

The byte-for-byte test runs the smoke profile once unsharded, then the same grid as 2 shards and a merge, all
through `motionduet-lite reproduce` in one cache folder (so the run folders' paths in the results are the same;
`merge_shards` rewrites them when shards ran in other caches, checked separately), with every trained and
evaluated output removed between the calls as if each ran on its own machine. The only measured numbers in
the results folder, the extras stage's inference times, come from a fixed clock here (inherently per run: a
measurement); nothing else is left out of the comparison. About a minute and a half on a free 2-core machine.
"""
import hashlib
import json
import shutil
from pathlib import Path

import pytest

from motionduet_lite import cli
from motionduet_lite import config as C
from motionduet_lite.repro import evaluation as E
from motionduet_lite.repro import reproduce as R
from motionduet_lite.repro import runs as G


class _Clock:
    """time.perf_counter for the extras stage: every call 0.25 s later (the inference time becomes a constant)."""

    def __init__(self):
        self.t = 0.0

    def perf_counter(self):
        self.t += 0.25
        return self.t


def _files(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _wipe(smoke: Path, *names: str) -> None:
    for name in names:
        p = smoke / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()


@pytest.mark.render
def test_two_shards_and_a_merge_give_the_unsharded_bytes(tmp_path, monkeypatch):
    from motionduet_lite.repro import extras
    cache = tmp_path / "cache"
    smoke = cache / "smoke"
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))

    def reproduce(*extra):
        monkeypatch.setattr(extras, "time", _Clock())          # the same "measured" inference time in every run
        assert cli.main(["reproduce", "--profile", "smoke", *extra]) == 0

    reproduce()                                                 # the unsharded run
    ref = tmp_path / "unsharded"
    shutil.copytree(smoke / "runs" / "results", ref / "results")
    shutil.copytree(smoke / "figures", ref / "figures")
    shutil.copytree(smoke / "release", ref / "release")
    n_runs = len(G.grid(C.load("smoke")))
    # every shard and the merge: as on a machine with the earlier stages' outputs but no trained run
    _wipe(smoke, "runs/denoisers", "runs/results", "runs/grid_log.json", "runs/bank", "figures", "release")
    seen = []
    for i in range(2):
        reproduce("--shard", f"{i}/2")
        log = json.loads((smoke / "reproduce" / f"stages-shard-{i}-of-2.json").read_text())
        assert "extras" not in log and "tables" not in log and log["denoisers"]["shard"] == f"{i}/2"
        manifest = json.loads((smoke / "shards" / f"shard-{i}-of-2" / "manifest.json").read_text())
        assert manifest["shard"] == [i, 2] and manifest["config"] == E.grid_config_hash(C.load("smoke"))
        seen += list(manifest["runs"])
        assert not (smoke / "figures").exists()                 # no tables in a shard
        _wipe(smoke, "runs/denoisers", "runs/results", "runs/grid_log.json")
    assert sorted(seen) == sorted(r.name for r in G.grid(C.load("smoke"))) and len(seen) == n_runs
    reproduce("--merge")
    merged = json.loads((smoke / "reproduce" / "stages.json").read_text())["denoisers"]
    assert merged["merge"] is True and merged["summary"]["shards"] == 2 and merged["summary"]["runs"] == n_runs
    # the extras and release stages read the pipelines of ours_filtered and baseline from their shards:
    # nothing was trained by the merge, and what it releases is the shards' own weights
    assert sorted(p.name.split("-")[0] for p in (smoke / "runs" / "denoisers").iterdir()) == ["baseline",
                                                                                            "ours_filtered"]
    assert not any((smoke / "runs" / "denoisers").glob("*/ckpt"))
    assert sorted(p.name for p in (smoke / "release").iterdir()) == ["baseline", "ours_filtered"]
    a, b = _files(ref / "release"), _files(smoke / "release")
    assert sorted(a) == sorted(b) and [k for k in a if a[k] != b[k]] == []
    a, b = _files(ref / "results"), _files(smoke / "runs" / "results")
    assert sorted(a) == sorted(b) and len(a) > n_runs
    assert [k for k in a if a[k] != b[k]] == []
    a, b = _files(ref / "figures"), _files(smoke / "figures")
    assert sorted(a) == sorted(b) and "tables.md" in a
    assert [k for k in a if a[k] != b[k]] == []
    # no wall-clock time in a result file (the grid log keeps them)
    row = json.loads((smoke / "runs" / "results" / "ours_filtered.json").read_text())["setting"]
    assert "seconds" not in row and "seconds" not in row["training"]


def test_parse_shard_reads_slurm_and_torchrun():
    assert R.parse_shard(None) is None and R.parse_shard("3/8") == (3, 8)
    assert R.parse_shard("auto", {"SLURM_ARRAY_TASK_ID": "5", "SLURM_ARRAY_TASK_COUNT": "8"}) == (5, 8)
    assert R.parse_shard("auto", {"SLURM_ARRAY_TASK_ID": "12", "SLURM_ARRAY_TASK_MIN": "10",
                                  "SLURM_ARRAY_TASK_MAX": "13"}) == (2, 4)
    assert R.parse_shard("auto", {"RANK": "1", "WORLD_SIZE": "4"}) == (1, 4)
    for bad in ("8/8", "-1/2", "1", "a/b"):
        with pytest.raises(ValueError, match="--shard"):
            R.parse_shard(bad)
    with pytest.raises(ValueError, match="no scheduler"):
        R.parse_shard("auto", {})
    with pytest.raises(ValueError, match="0 <= i < n"):
        R.parse_shard("auto", {"RANK": "4", "WORLD_SIZE": "4"})


def test_cli_rejects_shard_with_merge(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--profile", "smoke", "--shard", "0/2", "--merge"])
    assert cli.main(["reproduce", "--profile", "smoke", "--shard", "2/2"]) == 2
    assert "0 <= i < n" in capsys.readouterr().err


@pytest.mark.parametrize("profile", ["smoke", "lite"])
def test_assignment_covers_the_grid_once_and_keeps_sweeps_with_their_weights(profile):
    cfg = C.load(profile)
    runs = G.grid(cfg)
    for n in (1, 2, 3, 8, 64):
        where = G.assign_shards(cfg, runs, n)
        assert where == G.assign_shards(cfg, list(reversed(runs)), n)      # a function of the grid, not its order
        parts = [G.shard_runs(cfg, runs, i, n) for i in range(n)]
        names = [r.name for p in parts for r in p]
        assert sorted(names) == sorted(r.name for r in runs)               # every run exactly once
        for r in runs:
            if r.train_from and r.train_from in where:
                assert where[r.name] == where[r.train_from]                 # no run trained on two shards
        if n == 2:
            loads = [sum(G.run_cost(cfg, r) for r in p) for p in parts]
            assert max(loads) <= 1.25 * min(loads)
    with pytest.raises(ValueError, match="0 <= i < n"):
        G.shard_runs(cfg, runs, 2, 2)


def _fake_shards(cfg, root: Path, n: int, cache: str = "/elsewhere/smoke") -> None:
    """Shard folders as write_shard leaves them, with a small stand-in result file per row."""
    runs = G.grid(cfg)
    where = G.assign_shards(cfg, runs, n)
    for i in range(n):
        folder = root / f"shard-{i}-of-{n}"
        entries = {}
        for r in runs:
            if where[r.name] != i:
                continue
            files = {}
            for k in E.run_result_keys(r):
                name = f"{k.filename}.json"
                data = (json.dumps({"name": k.key, "setting": {"run": r.name,
                                                               "weights": f"{cache}/runs/denoisers/{r.name}-x"}},
                                   indent=1) + "\n").encode()
                (folder / "results").mkdir(parents=True, exist_ok=True)
                (folder / "results" / name).write_bytes(data)
                files[name] = hashlib.sha256(data).hexdigest()
            entries[r.name] = {"results": files, "weights": f"{r.name}-x"}
        (folder / "manifest.json").write_text(json.dumps(
            {"format": E.SHARD_FORMAT, "shard": [i, n], "profile": "smoke", "config": E.grid_config_hash(cfg),
             "grid": sorted(r.name for r in runs), "cache": cache, "runs": entries, "machine": {}}))


def test_merge_checks_every_manifest(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    cfg = C.load("smoke")
    root = tmp_path / "shards"
    with pytest.raises(FileNotFoundError, match="no shard folders"):
        E.read_shards(cfg, root)
    _fake_shards(cfg, root, 2)
    assert [m["shard"] for _, m in E.read_shards(cfg, root)] == [[0, 2], [1, 2]]
    # shards may use other process counts, not other settings
    assert E.grid_config_hash(C.load("smoke", ["exp.workers=4", "render.workers=3"])) == E.grid_config_hash(cfg)
    with pytest.raises(ValueError, match="another config"):
        E.read_shards(C.load("smoke", ["exp.sample_steps=3"]), root)

    def broken(edit):
        bad = tmp_path / f"bad{len(list(tmp_path.glob('bad*')))}"
        shutil.copytree(root, bad)
        edit(bad)
        return bad

    def manifest(folder, fn):
        m = json.loads((folder / "manifest.json").read_text())
        fn(m)
        (folder / "manifest.json").write_text(json.dumps(m))

    bad = broken(lambda b: shutil.rmtree(b / "shard-1-of-2"))
    with pytest.raises(ValueError, match="shard\\(s\\) 1/2 missing"):
        E.read_shards(cfg, bad)
    one = next(iter(json.loads((root / "shard-0-of-2" / "manifest.json").read_text())["runs"]))
    bad = broken(lambda b: manifest(b / "shard-0-of-2", lambda m: m["runs"].pop(one)))
    with pytest.raises(ValueError, match=f"in no shard: {one}"):
        E.read_shards(cfg, bad)

    def twice(b):
        entry = json.loads((b / "shard-0-of-2" / "manifest.json").read_text())["runs"][one]
        manifest(b / "shard-1-of-2", lambda m: m["runs"].update({one: entry}))
    with pytest.raises(ValueError, match=f"run '{one}' is in shard 0/2 and in shard 1/2"):
        E.read_shards(cfg, broken(twice))
    fname = next(iter(json.loads((root / "shard-0-of-2" / "manifest.json").read_text())["runs"][one]["results"]))
    bad = broken(lambda b: (b / "shard-0-of-2" / "results" / fname).write_text("{}"))
    with pytest.raises(ValueError, match="sha256"):
        E.read_shards(cfg, bad)
    bad = broken(lambda b: _fake_shards(cfg, b, 3))
    with pytest.raises(ValueError, match="different counts"):
        E.read_shards(cfg, bad)


def test_merge_moves_weights_paths_into_this_cache(tmp_path):
    shard = {"name": "ours", "setting": {"run": "ours", "weights": "/a/cache/smoke/runs/denoisers/ours-1"},
             "metrics": {"FID": {"mean": 0.1, "interval": 0.30000000000000004}}}
    data = (json.dumps(shard, indent=1) + "\n").encode()
    out = E.rebase_weights(data, "/a/cache/smoke", str(tmp_path / "smoke"))
    want = dict(shard, setting={"run": "ours", "weights": f"{tmp_path}/smoke/runs/denoisers/ours-1"})
    from motionduet_lite import io as mio
    mio.save_json(tmp_path / "want.json", want)                 # what the unsharded run writes here
    assert out == (tmp_path / "want.json").read_bytes()
    assert E.rebase_weights(data, "/a/cache/smoke", "/a/cache/smoke") == data
    assert E.rebase_weights(data, "/b/cache/smoke", "/x/smoke") == data


def test_machine_names_cpu_blas_and_renderer():
    m = R.machine(rendered=True)
    assert {"cpu", "cores", "torch", "numpy", "cpu_flags", "blas", "gl"} <= set(m)
    assert {"torch", "numpy"} <= set(m["blas"]) and {"arch", "simd"} <= set(m["cpu_flags"])
    assert {"renderer", "mesa"} <= set(m["gl"]) and "gl" not in R.machine()
    json.dumps(m)
