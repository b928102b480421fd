"""Faults from outside the program: a full disk, a read-only folder, Ctrl-C and kill -9 during `data build`.

Each gives one line naming the user's path, leaves nothing partial where the user looks, and the rerun resumes
to the same bytes as an uninterrupted run. A full disk is simulated by making os.write fail with ENOSPC (every
write of motionduet_lite.io ends there); a read-only folder by EROFS from the same place or from mkstemp.
"""
import errno
import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import cli, config
from motionduet_lite import io as mio
from motionduet_lite.synth import build as B
from motionduet_lite.synth import ensure_dataset

REPO = Path(__file__).resolve().parent.parent


def digest(root):
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(root).rglob("*")) if p.is_file()}


def beside(path):
    """Everything next to `path` whose name contains its name (hidden staging folders included)."""
    return sorted(q.name for q in Path(path).parent.iterdir() if Path(path).name in q.name)


class FullDisk:
    """os.write raises ENOSPC once `budget` more bytes have been written (a disk filling up mid-job)."""

    def __init__(self, monkeypatch, budget: int, err=errno.ENOSPC):
        self.left, self.err, self.real = budget, err, os.write
        monkeypatch.setattr(os, "write", self)

    def __call__(self, fd, data):
        if self.left < len(data):
            raise OSError(self.err, os.strerror(self.err))
        self.left -= len(data)
        return self.real(fd, data)


def one_line_naming(text, path, kept: str | None = None):
    """The one error line names `path` as what could not be written (never a temporary name); `kept`: the
    staging folder a resumable job says it keeps, after the failed path."""
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    err = [ln for ln in lines if "error:" in ln]
    assert len(err) == 1 and f"cannot write {path}:" in err[0], text
    failed, _, rest = err[0].partition(";")
    assert ".tmp" not in failed and ".partial" not in failed, err[0]       # the user's path, not a temp name
    if kept is None:
        assert "nothing partial was left" in rest and ".partial" not in rest, err[0]
    else:
        assert f"stay in {kept} so that rerunning resumes" in rest and "nothing partial" not in rest, err[0]
    assert "Traceback" not in text
    return err[0]


def test_full_disk_keeps_the_old_file_and_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "out" / "x.npy"
    mio.save_npy(target, np.arange(10.0))
    FullDisk(monkeypatch, budget=64)
    with pytest.raises(mio.WriteError) as e:
        mio.save_npy(target, np.zeros(1000))
    msg = str(e.value)
    assert msg.startswith(f"cannot write {target}: No space left on device") and "\n" not in msg
    assert e.value.errno == errno.ENOSPC and e.value.filename == str(target)
    np.testing.assert_array_equal(np.load(target), np.arange(10.0))        # the previous version is intact
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.npy"]   # no temporary left


def test_read_only_folder(tmp_path, monkeypatch):
    def refuse(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(tmp_path / "ro" / ".x.abc.tmp.json"))
    monkeypatch.setattr(mio.tempfile, "mkstemp", refuse)
    with pytest.raises(mio.WriteError, match=r"cannot write .*ro/x.json: Read-only file system"):
        mio.save_json(tmp_path / "ro" / "x.json", {"a": 1})
    if os.geteuid() != 0:                                                # a real unwritable folder (root ignores modes)
        monkeypatch.undo()
        (tmp_path / "locked").mkdir(mode=0o555)
        with pytest.raises(mio.WriteError, match="Permission denied"):
            mio.save_json(tmp_path / "locked" / "y.json", {"a": 1})


def test_library_writers_get_the_users_path(tmp_path):
    """A library that writes to the temporary path itself (imageio, matplotlib) still reports the user's path."""
    target = tmp_path / "fig.png"
    with pytest.raises(mio.WriteError, match=f"cannot write {target}: No space"):
        with mio.atomic_path(target) as tmp:
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    assert list(tmp_path.iterdir()) == []


def small(n=12):
    return config.load("smoke", {"data": {"n_base": n}}).data


def test_data_build_full_disk_then_resume(tmp_path, monkeypatch, capsys):
    ref = B.build_dataset(small(), tmp_path / "ref", workers=1, progress=False)
    out = tmp_path / "mine"
    argv = ["data", "build", "--profile", "smoke", "--set", "data.n_base=12", "--out", str(out)]
    FullDisk(monkeypatch, budget=600_000)                       # room for a few clips, not for all
    assert cli.main(argv + ["--quiet"]) == 1
    line = one_line_naming(capsys.readouterr().err, out, kept=B.staging_dir(out))   # what stays, and why
    assert "No space left on device" in line and "rerun" in line
    assert not out.exists()                                      # nothing partial at the user's path
    made = _committed(out)
    assert 0 < made < 12
    monkeypatch.undo()
    assert cli.main(argv) == 0
    assert f"{made} of 12 base clips already made" in capsys.readouterr().out
    assert digest(out) == digest(ref)                            # same bytes as a build that never stopped
    assert beside(out) == ["mine"]


def _build_cmd(out, n):
    return [sys.executable, "-m", "motionduet_lite.cli", "data", "build", "--profile", "smoke",
            "--set", f"data.n_base={n}", "--out", str(out)]


def _committed(out) -> int:
    """Clip records a build has committed (a write cut short leaves `.<stem>.<random>.tmp.json`, not counted)."""
    done = B.staging_dir(out) / ".done"
    return len(list(done.glob("[0-9]*.json"))) if done.is_dir() else 0


def _start_and_stop(out, n, sig, after):
    """Start a build in a subprocess, send `sig` once `after` clips are committed; return (rc, stderr)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    p = subprocess.Popen(_build_cmd(out, n), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 300 and p.poll() is None:
        if _committed(out) >= after:
            p.send_signal(sig)
            break
        time.sleep(0.05)
    _, err = p.communicate(timeout=300)
    return p.returncode, err


def test_sigint_and_sigkill_during_build_resume(tmp_path):
    n = 20
    out = tmp_path / "data"
    rc, err = _start_and_stop(out, n, signal.SIGINT, after=5)
    assert rc == 130, err
    assert "interrupted; rerun the same command to resume where it stopped" in err and "Traceback" not in err
    assert not out.exists() and B.staging_dir(out).is_dir()
    first = _committed(out)
    rc, _ = _start_and_stop(out, n, signal.SIGKILL, after=first + 5)
    assert rc == -signal.SIGKILL
    second = _committed(out)
    assert first < second < n
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    r = subprocess.run(_build_cmd(out, n), env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{second} of {n} base clips already made" in r.stdout
    assert beside(out) == ["data"]                               # the staging folder is gone
    ref = B.build_dataset(small(n), tmp_path / "ref", workers=1, progress=False)
    assert digest(out) == digest(ref)


def test_leftovers_of_killed_builds_are_removed(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(gone.stdout)                                      # a process id that no longer runs
    cache = tmp_path / "cache" / "smoke"
    junk = [cache / f".data.new-{dead}.building-{dead}", cache / f"data.new-{dead}", cache / f"data.old-{dead}",
            cache / ".data.new.partial"]                         # the last: a partial build of other settings
    for j in junk:
        (j / "new_joint_vecs").mkdir(parents=True)
        (j / "new_joint_vecs" / "000000.npy").write_bytes(b"x" * 1000)
    alive = cache / f"data.new-{os.getpid()}"                    # a build still running is left alone
    alive.mkdir()
    root = ensure_dataset("smoke", ["data.n_base=4"])
    assert all(not j.exists() for j in junk) and alive.is_dir()
    assert sorted(q.name for q in cache.iterdir()) == sorted(["data", alive.name])
    assert (root / "metadata.json").is_file()



def full_disk_at(cid):
    """The render task, except that the disk is full (ENOSPC from os.write) for a clip with a marker file."""
    from motionduet_lite.render import job
    marker = job._W["out"] / f"full-{cid}"
    if marker.exists():
        marker.unlink()
        real = os.write

        def refuse(fd, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        os.write = refuse
        try:
            return _real_render(cid)
        finally:
            os.write = real
    return _real_render(cid)


def _real_render(cid):
    from motionduet_lite.render import job
    return job.__dict__.get("_real_render_clip_id", job.render_clip_id)(cid)


@pytest.mark.render
def test_render_full_disk_then_resume(tmp_path, monkeypatch, capsys):
    from motionduet_lite import teach
    from motionduet_lite.render import job
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=20)
    over = ["--set", "render.resolution=16", "--set", "render.n_frames=2"]
    clean = tmp_path / "clean"
    assert cli.main(["render", "--profile", "smoke", "--root", str(root), "--out", str(clean), *over]) == 0
    out = tmp_path / "out"
    (out / "videos").mkdir(parents=True)
    (out / "full-000001").touch()
    monkeypatch.setattr(job, "_real_render_clip_id", job.render_clip_id, raising=False)
    monkeypatch.setattr(job, "render_clip_id", full_disk_at)
    argv = ["render", "--profile", "smoke", "--root", str(root), "--out", str(out), *over]
    capsys.readouterr()
    assert cli.main(argv) == 1
    line = one_line_naming(capsys.readouterr().err, out / "videos" / "000001.npy")
    assert "No space left on device" in line
    kept = sorted(mio.load_json(out / "manifest.json")["clips"])                  # finished clips are kept
    assert "000000" in kept and "000001" not in kept
    assert sorted(p.name for p in (out / "videos").iterdir()) == [f"{c}.npy" for c in kept]   # no partial video
    assert cli.main(argv) == 0                                                    # the rerun resumes
    assert mio.load_json(out / "manifest.json")["clips"] == mio.load_json(clean / "manifest.json")["clips"]


def test_data_build_into_a_read_only_folder(tmp_path, monkeypatch, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    real_mkdir = Path.mkdir

    def no_mkdir(self, *a, **k):                  # a read-only mount: nothing can be created under `ro`
        if str(self).startswith(str(ro)):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return real_mkdir(self, *a, **k)
    monkeypatch.setattr(Path, "mkdir", no_mkdir)
    out = ro / "data"
    assert cli.main(["data", "build", "--profile", "smoke", "--set", "data.n_base=3", "--out", str(out), "--quiet"]) == 1
    line = one_line_naming(capsys.readouterr().err, out)
    assert "Read-only file system" in line
    assert list(ro.iterdir()) == []
