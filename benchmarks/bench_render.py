"""Render and cleaning throughput, against a bare pyvista loop measured in the same process.

    python benchmarks/bench_render.py [--clips 24] [--resolution 64] [--json out.json]

Prints: images/s of a bare pyvista loop on the same mesh (set points, render, screenshot, nothing else);
images/s of the render job with 1 worker (skinning, four cameras, saving, manifest included) and its ratio to
the bare loop (goal >= 0.8); the job with 2 workers and its speed-up (goal >= 1.6x); peak memory; the
projected time for the lite set; cleaning time per clip for each landmark source.

    python benchmarks/bench_render.py --appearance [--profile smoke] [--root DATA] [--clips 6] [--repeats 4]
        [--set render.resolution=64 ...] [--json results/lite/render_appearance_time.json]

Time per clip of the render with the fixed appearance and with the varied one (render/appearance.py), measured
in the same process on the same clips, the two modes alternating (fixed, varied, varied, fixed, ...) so that
a change in the machine's load falls on both: per repeat, each mode renders every clip once (skinning,
cameras, the appearance's draw and set-up, four views; no file writes); the medians over repeats and their
ratio varied / fixed (goal <= 1.5), in wall-clock and CPU time; then the render job (1 worker process, files
and manifest included) once per mode on the same clips. Several runs are kept in one JSON, keyed by profile.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from motionduet_lite import config  # noqa: E402
from motionduet_lite import teach  # noqa: E402
from motionduet_lite.render import job  # noqa: E402


def bare_loop(resolution: int, n_images: int) -> tuple[float, float]:
    """(wall, CPU) images/s of the plainest pyvista loop on the same scene: move points and normals, render,
    screenshot; one fixed camera, no skinning, no file writes. Checks that the body is really drawn."""
    from motionduet_lite.render.body import build_body
    from motionduet_lite.render.renderer import BACKGROUND, floor_mesh, floor_texture, headless, pin_llvmpipe
    from motionduet_lite.render.skinning import skin_motion, skinning_weights
    headless("egl")
    pin_llvmpipe()                           # the llvmpipe settings the job renders with
    import pyvista as pv
    body = build_body()
    verts, normals = skin_motion(body, skinning_weights(body), teach.swing_motion(16), normals=True)
    p = pv.Plotter(off_screen=True, window_size=(resolution, resolution))
    p.set_background(BACKGROUND)
    mesh = pv.PolyData(body.vertices.copy(), np.hstack([np.full((len(body.faces), 1), 3), body.faces]).ravel())
    mesh.point_data["rgb"] = body.colors
    mesh.point_data["Normals"] = body.normals.copy()
    mesh.point_data.active_normals_name = "Normals"
    p.add_mesh(mesh, scalars="rgb", rgb=True)
    p.add_mesh(floor_mesh(pv, -0.02), texture=floor_texture(pv))
    p.screenshot(return_img=True)            # the first render resets the camera to fit the scene: then set it
    p.camera.position, p.camera.focal_point, p.camera.view_angle = (0, 0.9, 3.0), (0, 0.9, 0), 40.0
    p.camera.up = (0.0, 1.0, 0.0)
    p.camera.clipping_range = (0.1, 50.0)    # VTK does not reset it by itself: a stale range draws nothing
    t, c = time.perf_counter(), time.process_time()
    for i in range(n_images):
        mesh.points[:] = verts[i % 16]
        mesh.point_data["Normals"][:] = normals[i % 16]
        mesh.Modified()
        p.render()
        img = p.screenshot(return_img=True)
    wall, cpu = n_images / (time.perf_counter() - t), n_images / (time.process_time() - c)
    fg = (np.abs(img.astype(float) - np.array(BACKGROUND) * 255).sum(-1) > 30).mean()
    assert fg > 0.05, f"bare loop drew almost nothing ({fg:.1%} foreground): camera or clipping is wrong"
    p.close()
    return wall, cpu


def job_rate(root: Path, n_clips: int, workers: int, resolution: int) -> tuple[float, float]:
    """(wall, CPU) images/s of run_job on n_clips demo clips; CPU counts this process and its workers."""
    cfg = config.load("lite")
    over = [f"render.resolution={resolution}"]
    images = n_clips * len(cfg.render.views) * cfg.render.n_frames
    with tempfile.TemporaryDirectory() as out:
        c0 = _cpu()
        t = time.perf_counter()
        job.run_job("lite", over, root=root, out=out, workers=workers, limit=n_clips, progress=False)
        wall = time.perf_counter() - t
        cpu = _cpu() - c0
    return images / wall, images / cpu


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def clean_rates(root: Path) -> dict:
    from motionduet_lite.clean import landmarks as LM
    from motionduet_lite.clean import score as SC
    with tempfile.TemporaryDirectory() as out:
        m = SC.run_clean("lite", root=root, sources=["projected", "skinned"], out=out, progress=False)
        res = dict(m["timing_s_per_clip"])
        if LM.mediapipe_available():
            m = SC.run_clean("lite", root=root, sources=["mediapipe"], mediapipe_clips=8, out=out, progress=False)
            res["mediapipe"] = m["timing_s_per_clip"]["mediapipe"]
            res["mediapipe_inference_s_per_frame"] = m["mediapipe"]["seconds_per_frame"]
    return res


def appearance_times(profile: str, overrides: list[str], root: Path, n_clips: int, repeats: int) -> dict:
    """Per-clip render time with the fixed and the varied appearance, in this process, alternating modes."""
    from motionduet_lite.dataset import load_joints
    from motionduet_lite.render.body import build_body
    from motionduet_lite.render.renderer import Renderer
    from motionduet_lite.render.skinning import skinning_weights
    cfg = config.load(profile, overrides)
    rc = cfg.render
    ids = job.clip_ids(root)[:n_clips]
    if len(ids) < n_clips:
        raise ValueError(f"--clips {n_clips}: {root} holds only {len(ids)} clips")
    meta = job.load_metadata(root)
    clips = [(c, load_joints(root / "new_joints" / f"{c}.npy"), (meta.get(c) or {}).get("anomaly")) for c in ids]
    body = build_body()
    state = {"cfg": rc, "body": body, "weights": skinning_weights(body),
             "renderer": Renderer(body, rc.resolution, rc.backend)}

    def one_pass(mode: str) -> tuple[float, float]:
        t, c = time.perf_counter(), time.process_time()
        for cid, joints, anomaly in clips:
            video, _ = job.render_motion(joints, anomaly, state, appearance=job.clip_appearance(rc, cid, mode))
            assert video.shape[:2] == (len(rc.views), rc.n_frames)
        return (time.perf_counter() - t) / len(clips), (time.process_time() - c) / len(clips)

    one_pass("varied")                                   # warm-up: first textures, lights, shader variants
    one_pass("fixed")
    runs = {"fixed": [], "varied": []}
    for r in range(repeats):
        for mode in (("fixed", "varied") if r % 2 == 0 else ("varied", "fixed")):
            runs[mode].append(one_pass(mode))
    state["renderer"].close()
    med = {m: (float(np.median([w for w, _ in v])), float(np.median([c for _, c in v]))) for m, v in runs.items()}
    with tempfile.TemporaryDirectory() as out:            # warm-up: starts the worker server (kept for the runs)
        job.run_job(cfg, None, root=root, out=out, workers=1, limit=1, progress=False)
    job_runs = {"fixed": [], "varied": []}
    for mode in ("fixed", "varied", "varied", "fixed"):  # the render job end to end, one worker process
        with tempfile.TemporaryDirectory() as out:
            t0, c0 = time.perf_counter(), _cpu()
            job.run_job(cfg, [f"render.appearance={mode}", "render.held_out=false"], root=root, out=out,
                        workers=1, limit=n_clips, progress=False)
            job_runs[mode].append(((time.perf_counter() - t0) / n_clips, (_cpu() - c0) / n_clips))
    job_s = {m: {"wall_s_per_clip": float(np.mean([w for w, _ in v])), "cpu_s_per_clip": float(np.mean([c for _, c in v]))}
             for m, v in job_runs.items()}
    from motionduet_lite import paths
    cache = paths.cache_root()
    data = f"<cache>/{root.relative_to(cache)}" if root.is_relative_to(cache) else str(root)
    return {"profile": profile, "overrides": overrides, "data": data, "clips": ids, "repeats": repeats,
            "resolution": rc.resolution, "frames": rc.n_frames, "views": len(rc.views),
            "per_clip_s": {m: {"wall": med[m][0], "cpu": med[m][1],
                               "each_repeat_wall": [w for w, _ in runs[m]], "each_repeat_cpu": [c for _, c in runs[m]]}
                           for m in runs},
            "ratio_varied_to_fixed": {"wall": med["varied"][0] / med["fixed"][0],
                                      "cpu": med["varied"][1] / med["fixed"][1]},
            "goal_ratio_at_most": 1.5,
            "job_1worker": job_s | {"runs_each": 2, "ratio_varied_to_fixed_wall": job_s["varied"]["wall_s_per_clip"]
                                    / job_s["fixed"]["wall_s_per_clip"],
                                    "ratio_varied_to_fixed_cpu": job_s["varied"]["cpu_s_per_clip"]
                                    / job_s["fixed"]["cpu_s_per_clip"]},
            "cpus": os.cpu_count(), "load_avg_after": os.getloadavg(),
            "what": "per clip: skinning, cameras, the appearance's draw and renderer set-up, every view rendered "
                    "and read back; no file writes (job_1worker: the render job with files and manifest, its "
                    "worker's start-up included)"}


def appearance_main(a) -> None:
    root = Path(a.root) if a.root else job.dataset_root(config.load(a.profile))
    r = appearance_times(a.profile, a.set or [], root, a.clips, a.repeats)
    f, v = r["per_clip_s"]["fixed"], r["per_clip_s"]["varied"]
    print(f"{a.profile} ({r['resolution']} px, {r['frames']} frames x {r['views']} views), {a.clips} clips, "
          f"{a.repeats} repeats")
    print(f"per clip   fixed {f['wall'] * 1000:7.1f} ms wall {f['cpu'] * 1000:7.1f} ms CPU")
    print(f"           varied {v['wall'] * 1000:6.1f} ms wall {v['cpu'] * 1000:7.1f} ms CPU")
    print(f"ratio varied / fixed: wall {r['ratio_varied_to_fixed']['wall']:.2f}, CPU "
          f"{r['ratio_varied_to_fixed']['cpu']:.2f} (goal <= 1.5); render job (1 worker): wall "
          f"{r['job_1worker']['ratio_varied_to_fixed_wall']:.2f}, CPU {r['job_1worker']['ratio_varied_to_fixed_cpu']:.2f}")
    if a.json:
        path = Path(a.json)
        saved = json.loads(path.read_text()) if path.is_file() else {}
        saved.setdefault("about", "benchmarks/bench_render.py --appearance: time per clip of the render with "
                                  "the fixed and the varied appearance, measured in the same run")
        saved.setdefault("runs", {})[a.profile if not a.set else f"{a.profile} {' '.join(a.set)}"] = r
        path.write_text(json.dumps(saved, indent=1) + "\n")
        print(path)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", type=int, default=None, help="clips per measurement (default 24; --appearance: 6)")
    ap.add_argument("--resolution", type=int, default=config.load("lite").render.resolution)
    ap.add_argument("--lite-clips", type=int, default=4000)
    ap.add_argument("--json", default=None)
    ap.add_argument("--appearance", action="store_true", help="only time the fixed against the varied appearance")
    ap.add_argument("--profile", default="smoke", help="--appearance: the profile whose render settings to use")
    ap.add_argument("--root", default=None, help="--appearance: a HumanML3D-layout folder (default: the profile's)")
    ap.add_argument("--repeats", type=int, default=4, help="--appearance: passes per mode")
    ap.add_argument("--set", nargs="*", default=None, help="--appearance: config overrides, e.g. render.resolution=64")
    a = ap.parse_args()
    if a.appearance:
        a.clips = a.clips or 6
        appearance_main(a)
        return
    a.clips = a.clips or 24
    cfg = config.load("lite")
    per_clip = len(cfg.render.views) * cfg.render.n_frames
    with tempfile.TemporaryDirectory() as tmp:
        root = teach.write_demo_dataset(Path(tmp) / "data", n=2 * a.clips, T=80)
        bare = bare_loop(a.resolution, 4 * per_clip)
        one = job_rate(root, a.clips, 1, a.resolution)
        bare2 = bare_loop(a.resolution, 4 * per_clip)          # again, to bracket the load on a shared machine
        two = job_rate(root, 2 * a.clips, 2, a.resolution)
        cleaning = clean_rates(Path(root))
    bare = tuple((x + y) / 2 for x, y in zip(bare, bare2))
    peak_mb = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024
    r = {"resolution": a.resolution, "images_per_clip": per_clip,
         "bare_loop_img_s": {"wall": bare[0], "cpu": bare[1]}, "job_1worker_img_s": {"wall": one[0], "cpu": one[1]},
         "job_vs_bare": {"wall": one[0] / bare[0], "cpu": one[1] / bare[1]},
         "job_2workers_img_s": {"wall": two[0], "cpu": two[1]}, "speedup_2workers_wall": two[0] / one[0],
         "peak_rss_mb": peak_mb, "lite_set_minutes_2workers": a.lite_clips * per_clip / two[0] / 60,
         "clean_s_per_clip": cleaning, "cpus": os.cpu_count(), "load_avg": os.getloadavg()}
    print(f"images/s at {a.resolution} px            wall     CPU-time")
    print(f"bare pyvista loop (same scene)   {bare[0]:7.1f}  {bare[1]:7.1f}")
    print(f"render job, 1 worker             {one[0]:7.1f}  {one[1]:7.1f}   ratio to bare: wall {one[0] / bare[0]:.2f}, "
          f"CPU {one[1] / bare[1]:.2f} (goal >= 0.80)")
    print(f"render job, 2 workers            {two[0]:7.1f}  {two[1]:7.1f}   speed-up (wall) {two[0] / one[0]:.2f} x "
          f"(goal >= 1.6)")
    print(f"peak RSS {peak_mb:.0f} MB; lite set ({a.lite_clips} clips) ~{r['lite_set_minutes_2workers']:.1f} min "
          f"with 2 workers at this rate")
    for k, v in cleaning.items():
        print(f"cleaning {k:24s} {v * 1000:8.1f} ms")
    print(f"(machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; other jobs share the CPUs, so "
          f"wall-clock ratios move with the load, CPU-time ratios much less)")
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=1))


if __name__ == "__main__":
    main()
