"""Each notebook's key figure matches the committed files it draws (motionduet-lite figures --check), and a
changed number in one of those files makes the check fail, naming the figure and the file."""
import json
import shutil

import pytest

from motionduet_lite import cli, paths
from motionduet_lite.teach import key_figures as K

REPO = paths.REPO_ROOT


def test_every_key_figure_matches_its_committed_sources():
    assert K.check() == []


def test_every_notebook_has_one_key_figure_and_the_course_lists_every_notebook():
    notebooks = sorted(p.stem for p in (REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    assert [les.notebook for les in K.COURSE] == notebooks
    keyed = [f.notebook for f in K.KEY_FIGURES if f.notebook]
    assert sorted(keyed) == notebooks                      # one each
    for f in K.KEY_FIGURES:
        assert (REPO / K.FIGURES / K.shown(f)).is_file(), f.name


def test_sidecars_hold_the_sources_sha256_and_the_png_sha256():
    for f in K.KEY_FIGURES:
        if f.numbers is None:
            continue
        side = json.loads((REPO / f.sidecar).read_text())
        assert side["png_sha256"] == K._sha256(REPO / K.FIGURES / f.name)
        assert side["sources"], f.name
        for src, entry in side["sources"].items():
            assert (REPO / src).is_file() and len(entry["sha256"]) == 64
            assert entry["numbers"], (f.name, src)


def _copy(fig, tmp_path):
    """A root holding copies of `fig`'s sources, its PNG and its sidecar."""
    side = json.loads((REPO / fig.sidecar).read_text())
    for rel in [*side["sources"], fig.sidecar, f"{K.FIGURES}/{fig.name}"]:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(REPO / rel, tmp_path / rel)
    return side


def test_a_changed_number_in_a_copied_source_makes_the_check_fail(tmp_path):
    fig = K.by_name("04_probe")
    _copy(fig, tmp_path)
    assert K.check_one(fig, tmp_path) is None                 # the copies match
    probe = json.loads((tmp_path / K.PROBE).read_text())
    probe["finetuned"]["r2"] += 0.05
    (tmp_path / K.PROBE).write_text(json.dumps(probe))
    line = K.check_one(fig, tmp_path)
    assert line is not None and "\n" not in line
    assert "figures/04_probe.png" in line and K.PROBE in line


def test_a_changed_row_of_a_table_makes_the_sweeps_check_fail(tmp_path):
    fig = K.by_name("09_sweeps")
    _copy(fig, tmp_path)
    table = json.loads((tmp_path / K.LAMBDA).read_text())
    row = next(r for r in table["rows"] if r["source"] == "ours" and r["key"] == "lambda_dash:100")
    row["cells"]["FID"]["mean"] = 4.2
    (tmp_path / K.LAMBDA).write_text(json.dumps(table))
    line = K.check_one(fig, tmp_path)
    assert line and "09_sweeps.png" in line and K.LAMBDA in line


def test_a_png_that_is_not_the_recorded_one_fails(tmp_path):
    fig = K.by_name("04_probe")
    _copy(fig, tmp_path)
    (tmp_path / K.FIGURES / fig.name).write_bytes(b"not the figure")
    assert "PNG" in K.check_one(fig, tmp_path)


def test_the_generated_blocks_are_current():
    assert K.stale() == []


def test_times_file_with_a_bad_header_is_one_clear_error(tmp_path):
    bad = tmp_path / "t.tsv"
    bad.write_text("# measured\nnotebook\tseconds\n")
    with pytest.raises(ValueError, match="t.tsv: expected a tab-separated header path wall_s"):
        K.read_times(bad)
    bad.write_text("path\twall_s\tuser_s\tsys_s\tload_avg_1_5_15\nnotebooks/00_quickstart.ipynb\tfast\t1\t1\t0 0 0\n")
    with pytest.raises(ValueError, match="wall_s 'fast' is not a number"):
        K.read_times(bad)


def test_minutes_show_a_dash_for_a_notebook_without_a_measurement(tmp_path):
    t = tmp_path / "t.tsv"
    t.write_text("# how\npath\twall_s\tuser_s\tsys_s\tload_avg_1_5_15\nnotebooks/05_duet.ipynb\t90\t80\t2\t1.0 1.0 1.0\n")
    times = K.read_times(t)
    assert K.minutes(times, "05_duet") == "1.5" and K.minutes(times, "06_dash") == "–"
    block = K.course_block(times)
    assert "| [05_duet](notebooks/05_duet.ipynb) | " in block and " | 1.5 | " in block


def test_the_command_checks(capsys):
    assert cli.main(["figures", "--check", "04_probe"]) == 0
    assert "match their committed sources" in capsys.readouterr().out
    assert cli.main(["figures", "--check", "no_such_figure"]) == 2


def _stage(seconds, config="c1", **extra):
    return {"seconds": seconds, "overrides": [], "config": config, "machine": {"cpu": "CPU X", "cores": 2}, **extra}


def test_a_merged_stage_log_counts_each_shards_grid_and_refuses_a_mismatched_shard(tmp_path):
    """A grid trained in shards (reproduce --shard i/n, then --merge): the README's total adds the shards'
    denoisers stages to the merged log, whose own denoisers stage only copied their files."""
    log = {"data": _stage(60), "denoisers": _stage(30, merge=True, summary={"shards": 2, "runs": 5})}
    (tmp_path / "results" / "lite" / "reproduce").mkdir(parents=True)
    (tmp_path / "results" / "lite" / "reproduce" / "stages.json").write_text(json.dumps(log))
    shards = tmp_path / "results" / "lite" / "shards"
    shards.mkdir()
    for i, s in enumerate((1200, 1800)):
        (shards / f"stages-shard-{i}-of-2.json").write_text(json.dumps({"data": _stage(5), "denoisers": _stage(s)}))
    m = K.main_job(tmp_path)
    assert m["grid_s"] == 3000 and m["total_s"] == 3090 and list(m["shards"]) == [
        "stages-shard-0-of-2.json", "stages-shard-1-of-2.json"]
    assert K.main_job_sentence(tmp_path).endswith(
        "adds up to 52 min, on CPU X, 2 cores (its grid in 2 shards run one after another, 20 + 30 min).\n")
    (shards / "stages-shard-1-of-2.json").write_text(json.dumps({"denoisers": _stage(1800, config="c2")}))
    with pytest.raises(ValueError, match="stages-shard-1-of-2.json: config c2 is not the merged run's c1"):
        K.main_job(tmp_path)
    (shards / "stages-shard-1-of-2.json").unlink()
    with pytest.raises(ValueError, match="1 shard logs with a denoisers stage, but .* read 2 shards"):
        K.main_job(tmp_path)
