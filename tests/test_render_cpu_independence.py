"""Renders do not depend on the processor's instruction sets (docs/reproducibility.md#renders-across-processors).

One machine can emulate an older processor for each library that picks its code by CPU feature: numpy's
dispatched loops (NPY_DISABLE_CPU_FEATURES), OpenBLAS's per-core kernels (OPENBLAS_CORETYPE), llvmpipe's
vector width (LP_NATIVE_VECTOR_WIDTH) and its instruction sets (GALLIUM_OVERRIDE_CPU_CAPS, which the renderer
pins). A few demo clips are rendered through the render job's own worker functions in a fresh process per
setting (each library reads its setting when it starts), and every setting must give the same bytes: the
rest mesh and weights, the vertices and normals handed to VTK, and the videos. One setting also adds one-ulp
noise to the skinned float64 vertices and normals (what another processor's last bits look like) and needs
the same videos. On the code before these measures, the OpenBLAS setting changed the rest mesh, the weights and
every clip's float32 vertices, and "sse4.1" changed one of the three videos.
"""
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import teach
from motionduet_lite.render import job

REPO = Path(os.environ.get("RENDER_TEST_REPO", Path(__file__).resolve().parent.parent))
OVER = ["render.resolution=32", "render.n_frames=6"]
SETTINGS = {   # four fresh processes (~5 s each, mostly imports), two at a time; docs/ has each switch alone
    "default": {},
    "numpy baseline loops + OpenBLAS Prescott kernels": {"NPY_DISABLE_CPU_FEATURES": "X86_V3",
                                                         "OPENBLAS_CORETYPE": "Prescott"},
    "llvmpipe 128-bit vectors + one-ulp noise in the skinning": {"LP_NATIVE_VECTOR_WIDTH": "128",
                                                                 "RENDER_TEST_ULP_NOISE": "1"},
    "llvmpipe told sse4.1 (pinned back)": {"GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"},
}

# Runs in the child: the job's worker set-up and task on each clip, plus hashes of the intermediate arrays.
CHILD = r"""
import dataclasses, hashlib, json, os, sys
import numpy as np
from motionduet_lite import config
from motionduet_lite.render import job, renderer, skinning
from motionduet_lite.render.body import snap

def h(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]

root, out = sys.argv[1], sys.argv[2]
cfg = config.resolve("smoke", json.loads(sys.argv[3]))
if os.environ.get("RENDER_TEST_ULP_NOISE"):      # +-1 ulp on every skinned coordinate, as another CPU might give
    rng, skin = np.random.default_rng(0), skinning.skin
    def noisy(*a, **k):
        out = skin(*a, **k)
        bump = lambda x: np.nextafter(x, np.where(rng.random(x.shape) < 0.5, -np.inf, np.inf))
        return tuple(bump(x) for x in out) if isinstance(out, tuple) else bump(out)
    skinning.skin = noisy
job.init_worker(dataclasses.asdict(cfg.render), root, out)
w = job._W
rec = {"gl": w["renderer"].gl_renderer, "body": h(w["body"].vertices) + h(w["body"].normals), "weights": h(w["weights"]),
       "clips": {}, "posed": {}}
for cid in job.clip_ids(root):
    rec["clips"][cid] = job.render_clip_id(cid)["sha256"]
    joints = job.load_joints(w["root"] / "new_joints" / f"{cid}.npy")
    sub = joints[job.sample_frames(len(joints), cfg.render.n_frames)]
    v, n = skinning.skin_motion(w["body"], w["weights"], sub, (w["meta"].get(cid) or {}).get("anomaly"), normals=True)
    rec["posed"][cid] = h(snap(v, renderer.VERTEX_GRID)) + h(snap(n, renderer.NORMAL_GRID))
print(json.dumps(rec))
sys.stdout.flush()
os._exit(0)
"""


def _render_in_child(root: Path, out: Path, env_extra: dict) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE",
                                                             "LP_NATIVE_VECTOR_WIDTH", "GALLIUM_OVERRIDE_CPU_CAPS")}
    env.update({"PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}, **env_extra)
    r = subprocess.run([sys.executable, "-c", CHILD, str(root), str(out), json.dumps(OVER)], env=env, cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"{env_extra}: exit {r.returncode}\n{r.stderr[-2000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.render
def test_renders_are_the_same_under_every_emulated_cpu(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=30)      # clip 1 carries a skinning-error tag
    with ThreadPoolExecutor(2) as pool:                                  # two children at a time: ~4 s each
        futures = {name: pool.submit(_render_in_child, root, tmp_path / f"out{i}", env)
                   for i, (name, env) in enumerate(SETTINGS.items())}
        got = {name: f.result() for name, f in futures.items()}
    ref = got["default"]
    assert ref["gl"].startswith("llvmpipe") and ref["gl"] == got["llvmpipe told sse4.1 (pinned back)"]["gl"], \
        "the llvmpipe pin (renderer.LLVMPIPE_ENV) did not reach Mesa"
    noisy = "llvmpipe 128-bit vectors + one-ulp noise in the skinning"
    assert "128 bits" in got[noisy]["gl"]                                     # the setting really took effect
    for name, rec in got.items():
        if name != noisy:
            assert (rec["body"], rec["weights"]) == (ref["body"], ref["weights"]), f"rest mesh / weights: {name}"
            assert rec["posed"] == ref["posed"], f"vertices or normals handed to VTK differ under {name}"
        cmp = job.compare_clip_hashes(rec["clips"], ref["clips"])
        assert cmp["identical"], f"videos differ under {name}: {cmp}"


def test_clip_hash_listing_round_trip_and_compare(tmp_path):
    sha = {f"{i:06d}": f"{i:02x}" * 32 for i in range(5)}
    manifest = {"config": {}, "clips": {cid: {"sha256": s, "frames": [0], "shape": [4, 1, 8, 8, 3]}
                                        for cid, s in sha.items()}}
    plain = job.write_clip_hashes(manifest, tmp_path / "videos_sha256.txt")
    gz = job.write_clip_hashes(manifest, tmp_path / "videos_sha256.txt.gz")
    lines = plain.read_text().splitlines()
    assert lines[0].startswith("#") and lines[1] == "000000 " + "00" * 6 and len(lines) == 6
    assert job.read_clip_hashes(gz) == job.read_clip_hashes(plain) == {c: s[:12] for c, s in sha.items()}
    assert gz.read_bytes() == job.write_clip_hashes(manifest, tmp_path / "again.txt.gz").read_bytes()  # no timestamp
    assert job.compare_clip_hashes(plain, manifest)["identical"]          # a listing against the full hashes
    other = dict(manifest, clips={**manifest["clips"], "000003": {"sha256": "f" * 64}, "000009": {"sha256": "e" * 64}})
    del other["clips"]["000000"]
    cmp = job.compare_clip_hashes(gz, other)
    assert cmp == {"clips_a": 5, "clips_b": 5, "common": 4, "differing": 1, "differing_ids": ["000003"],
                   "only_a": 1, "only_b": 1, "identical": False}
    (tmp_path / "bad.txt").write_text("000000 xyz\n")
    with pytest.raises(ValueError, match="bad.txt:1"):
        job.read_clip_hashes(tmp_path / "bad.txt")


@pytest.mark.render
def test_clip_hash_listing_of_a_smoke_render(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=20)
    over = ["render.resolution=16", "render.n_frames=2"]
    m = job.run_job("smoke", over, root=root, out=tmp_path / "a", workers=1, progress=False)
    listing = job.write_clip_hashes(tmp_path / "a", tmp_path / "a" / "videos_sha256.txt.gz")
    assert sorted(job.read_clip_hashes(listing)) == sorted(m["clips"])
    # another render of the same clips matches; one re-rendered from changed joints is named
    j = np.load(root / "new_joints" / "000002.npy")
    np.save(root / "new_joints" / "000002.npy", teach.swing_motion(20, amplitude=0.2).astype(np.float32))
    job.run_job("smoke", over, root=root, out=tmp_path / "b", workers=1, progress=False)
    np.save(root / "new_joints" / "000002.npy", j)
    cmp = job.compare_clip_hashes(listing, tmp_path / "b")
    assert (cmp["differing"], cmp["differing_ids"], cmp["common"]) == (1, ["000002"], 3)
