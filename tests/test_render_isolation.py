"""Render workers are separate processes: one that dies (an abort inside VTK/Mesa) is replaced with a logged
warning, the clips it finished are kept, and the job ends with every clip rendered."""
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from motionduet_lite import config
from motionduet_lite.io import load_json
from motionduet_lite import teach
from motionduet_lite.render import job
from motionduet_lite.synth import build_dataset

REPO = Path(__file__).resolve().parent.parent
RENDER = job.render_clip_id          # the real task, also in the worker processes that import this module
OVER = ["render.resolution=16", "render.n_frames=2"]


def abort_once(cid):
    """The render task, except that a clip with a marker file in the output folder aborts its worker once
    (SIGABRT, exit code 134, as glibc's `corrupted double-linked list` does)."""
    out = job._W["out"]
    marker = out / f"abort-{cid}"
    if marker.exists():
        marker.unlink()
        os.abort()
    if (out / f"abort-always-{cid}").exists():
        os.abort()
    with open(out / "rendered.log", "a") as f:
        f.write(cid + "\n")
    return RENDER(cid)


@pytest.mark.render
def test_a_worker_abort_is_restarted_and_finished_clips_kept(tmp_path, monkeypatch, caplog):
    root = teach.write_demo_dataset(tmp_path / "data", n=4, T=20)
    clean = job.run_job("smoke", OVER, root=root, out=tmp_path / "clean", workers=1, progress=False)
    out = tmp_path / "out"
    out.mkdir()
    (out / "abort-000002").touch()
    monkeypatch.setattr(job, "render_clip_id", abort_once)
    with caplog.at_level(logging.WARNING, logger=job.__name__):
        got = job.run_job("smoke", OVER, root=root, out=out, workers=1, progress=False)
    assert any("worker process died" in r.getMessage() and "2 clips finished since the last start are kept"
               in r.getMessage() for r in caplog.records), caplog.text
    assert got["clips"] == clean["clips"]                                   # every clip, the same bytes
    assert (out / "rendered.log").read_text().split() == ["000000", "000001", "000002", "000003"]  # none twice
    assert not (out / "abort-000002").exists()


@pytest.mark.render
def test_a_clip_that_always_aborts_stops_the_job_with_one_line(tmp_path, monkeypatch):
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=20)
    out = tmp_path / "out"
    out.mkdir()
    (out / "abort-always-000001").touch()
    monkeypatch.setattr(job, "render_clip_id", abort_once)
    monkeypatch.setattr(job, "MAX_RESTARTS", 0)
    with pytest.raises(job.RenderWorkerDied, match=r"died 1 times in a row .*e\.g\. 000001\); finished clips are kept"):
        job.run_job("smoke", OVER, root=root, out=out, workers=1, progress=False)
    assert sorted(load_json(out / "manifest.json")["clips"]) == ["000000"]   # the finished clip is kept


@pytest.mark.slow
@pytest.mark.render
def test_fifty_smoke_clips_in_a_row_without_an_abort(tmp_path):
    """The job's own process, as the CLI runs it, renders 50 smoke clips and exits 0 with no worker restart."""
    data = config.load("smoke", {"data": {"n_base": 25}}).data
    root = build_dataset(data, tmp_path / "data", workers=1, progress=False)
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1",
           "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}
    r = subprocess.run([sys.executable, "-m", "motionduet_lite.cli", "render", "--profile", "smoke",
                        "--root", str(root), "--out", str(tmp_path / "out")],
                       env=env, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "worker process died" not in r.stderr
    assert len(load_json(tmp_path / "out" / "manifest.json")["clips"]) == 50
