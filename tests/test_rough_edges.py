"""A new user's first mistakes end in one line that names the flag or file (no traceback, no work done first):
show's and data stats' numeric flags, a file that is not a motion, a pickled .npy, a dataset folder missing
part of the HumanML3D layout (data check and reproduce --set data.root), overrides data build would ignore, a
full disk during data build (what stays and why), and an error raised while a progress bar is open."""
import errno
import io
import sys
import types

import numpy as np
import pytest
from tqdm import tqdm

from motionduet_lite import cli, config, synth
from motionduet_lite import dataset as D
from motionduet_lite import io as mio
from motionduet_lite.repro import reproduce


def one_line(capsys, *needles) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return synth.build_dataset(config.load("smoke", {"data": {"n_base": 6}}).data,
                               tmp_path_factory.mktemp("d") / "data", workers=1, progress=False)


def no_dataset_build(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the dataset was built")
    monkeypatch.setattr(synth, "ensure_dataset", boom)


def test_show_max_frames_must_be_positive(tmp_path, capsys, monkeypatch):
    no_dataset_build(monkeypatch)
    np.save(tmp_path / "j.npy", np.zeros((10, 22, 3)))
    assert cli.main(["show", str(tmp_path / "j.npy"), "--max-frames", "-3", "--out", str(tmp_path / "o.gif")]) == 2
    one_line(capsys, "--max-frames=-3", ">= 1")
    assert cli.main(["show", "000001", "--index", "-1", "--out", str(tmp_path / "o.gif")]) == 2
    one_line(capsys, "--index=-1")


def test_show_names_a_file_that_is_not_a_motion_before_building_anything(tmp_path, capsys, monkeypatch):
    no_dataset_build(monkeypatch)
    (tmp_path / "README.md").write_text("# hello\n")
    assert cli.main(["show", str(tmp_path / "README.md"), "--out", str(tmp_path / "o.png")]) == 2
    err = one_line(capsys, "README.md: not a motion file", ".md")
    assert "README.md.npy" not in err


def test_a_pickled_npy_is_named_as_such(tmp_path, capsys):
    np.save(tmp_path / "p.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="pickled object array.*allow_pickle=False") as e:
        mio.load_npy(tmp_path / "p.npy")
    assert "truncated" not in str(e.value)
    assert cli.main(["show", str(tmp_path / "p.npy"), "--out", str(tmp_path / "o.png")]) == 2
    one_line(capsys, "p.npy: holds a pickled object array")


def test_data_stats_sample_must_be_positive(built, capsys):
    assert cli.main(["data", "stats", str(built), "--sample", "0"]) == 2
    one_line(capsys, "--sample=0", ">= 1")
    with pytest.raises(ValueError, match="plausibility_sample"):
        synth.stats.dataset_stats(built, 0)


@pytest.mark.parametrize("missing", ["train.txt", "test.txt", "all.txt", "Mean.npy", "Std.npy", "texts",
                                     "new_joint_vecs"])
def test_data_check_sees_the_whole_layout(built, tmp_path, capsys, missing):
    import shutil
    root = tmp_path / "copy"
    shutil.copytree(built, root)
    target = root / missing
    shutil.rmtree(target) if target.is_dir() else target.unlink()
    problems = D.check_folder(root)
    assert problems and any(str(target) in p for p in problems), problems
    assert cli.main(["data", "check", str(root)]) == 1
    assert str(target) in capsys.readouterr().err


def test_data_check_optional_splits(built, tmp_path, capsys):
    import shutil
    root = tmp_path / "copy"
    shutil.copytree(built, root)
    (root / "val.txt").unlink()
    (root / "train_val.txt").unlink()
    assert D.check_folder(root) == []                          # val / train_val: checked only when present
    assert "val" not in synth.stats.dataset_stats(root, 5)["splits"]


def test_reproduce_checks_data_root_before_any_stage(tmp_path, monkeypatch):
    (tmp_path / "HumanML3D" / "new_joint_vecs").mkdir(parents=True)
    ran = []
    monkeypatch.setattr(reproduce, "STAGES", {k: (lambda cfg, _k=k, **kw: ran.append(_k)) for k in reproduce.STAGES})
    with pytest.raises(ValueError) as e:
        reproduce.run_stages("smoke", [f"data.root={tmp_path / 'HumanML3D'}"])
    msg = str(e.value)
    assert "\n" not in msg and "data.root=" in msg and "HumanML3D-layout" in msg and "data check" in msg, msg
    assert ran == []


def test_data_build_refuses_overrides_it_would_ignore(tmp_path, capsys):
    argv = ["data", "build", "--profile", "smoke", "--out", str(tmp_path / "d"), "--set", "denoiser.d_model=64",
            "data.n_base=6", "vae.steps=3"]
    assert cli.main(argv) == 2
    one_line(capsys, "--set", "data build", "denoiser, vae")
    assert not (tmp_path / "d").exists()


def test_full_disk_during_build_says_what_stays(tmp_path, monkeypatch):
    out = tmp_path / "d"
    real_write = mio.os.write
    count = {"n": 0}

    def write(fd, data):                     # the disk fills after a few files
        count["n"] += 1
        if count["n"] > 40:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)
    monkeypatch.setattr(mio.os, "write", write)
    with pytest.raises(OSError) as e:
        synth.build_dataset(config.load("smoke", {"data": {"n_base": 6}}).data, out, workers=1, progress=False)
    msg = str(e.value)
    assert "nothing partial" not in msg and ".d.partial" in msg and "resumes" in msg, msg
    assert "\n" not in msg
    # a plain failed write still says nothing partial was left
    assert "nothing partial was left" in str(mio.write_error(tmp_path / "x", OSError(errno.ENOSPC, "full")))


def test_an_error_after_a_progress_bar_starts_on_a_fresh_line(monkeypatch, capsys):
    stream = io.StringIO()
    mod = types.ModuleType("fake_bar_command")
    mod.add_arguments = lambda p: None

    def run(args):
        bar = tqdm(total=10, file=stream, desc="work")
        bar.update(3)
        raise ValueError("bad input")              # the bar is still open, on the current line
    mod.run = run
    monkeypatch.setitem(sys.modules, "fake_bar_command", mod)
    monkeypatch.setattr(cli, "COMMANDS", cli.COMMANDS + [("fake", "fake_bar_command", "a test command")])
    assert cli.main(["fake"]) == 2
    assert stream.getvalue().endswith("\n"), repr(stream.getvalue()[-40:])      # the bar's line was ended
    assert not [b for b in tqdm._instances if not b.disable]
    one_line(capsys, "motionduet-lite fake: error: bad input")
