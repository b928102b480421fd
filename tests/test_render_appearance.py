"""Per-clip appearances (render/appearance.py): seeded draws, the held-out set outside their ranges, varied
renders that differ from the fixed one and repeat (on emulated older processors too), and a default config
whose renders are what they were."""
import dataclasses
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import config as C
from motionduet_lite import io as mio
from motionduet_lite import teach
from motionduet_lite.render import appearance as A
from motionduet_lite.render import job
from motionduet_lite.render.body import build_body, rest_joints
from motionduet_lite.render.cameras import project

REPO = Path(__file__).resolve().parents[1]
RC = C.load("lite").render
IDS = [f"{i:06d}" for i in range(40)] + ["M000003", "000003M"]


def test_same_seed_and_clip_give_the_same_appearance_in_any_order():
    first = [A.draw(RC, c) for c in IDS]
    again = [A.draw(dataclasses.replace(RC, workers=7), c) for c in reversed(IDS)][::-1]   # another order, config
    assert first == again
    assert A.draw(dataclasses.replace(RC, appearance_seed=1), IDS[0]) != first[0]


def test_different_clips_get_different_appearances():
    apps = [A.draw(RC, c) for c in IDS]
    assert len({(a.shirt, a.trousers, a.camera_distance) for a in apps}) == len(IDS)
    for field in ("shirt_pattern", "sleeves", "floor", "background"):          # every option is drawn
        assert len({getattr(a, field) for a in apps}) >= 2, field
    assert np.std([a.camera_elevation_deg for a in apps]) > 3
    assert np.std([a.light_azimuth_deg for a in apps]) > 60


def test_draws_stay_inside_their_stated_ranges():
    lo_h, hi_h = A.camera_height_range(RC)
    for c in [f"{i:06d}" for i in range(300)]:
        a = A.draw(RC, c)
        for rgb in (a.shirt, a.trousers):
            h, _, v = A.rgb_hsv(rgb)
            assert not RC.hue_gap[0] + 0.01 < h < RC.hue_gap[1] - 0.01, (c, rgb, h)     # uint8 rounding margin
            assert RC.value[0] - 0.01 <= v <= RC.value[1] + 0.01
        assert RC.camera_distance_range[0] <= a.camera_distance <= RC.camera_distance_range[1]
        assert RC.camera_elevation_deg[0] <= a.camera_elevation_deg <= RC.camera_elevation_deg[1]
        assert lo_h <= a.camera_height <= hi_h
        assert RC.light_elevation_deg[0] <= a.light_elevation_deg <= RC.light_elevation_deg[1]
        assert abs(sum(x * x for x in a.light_direction()) - 1) < 1e-5


def test_held_out_appearances_lie_outside_the_training_ranges():
    assert len(A.HELD_OUT) == 4
    for app in A.HELD_OUT:
        out = A.outside_training(RC, app)
        assert all(out.values()), (app.name, out)
        assert app.camera_height > A.camera_height_range(RC)[1] + 0.3
    picks = {A.held_out(RC, c) for c in IDS}
    assert picks <= set(A.HELD_OUT) and len(picks) >= 3                      # clips spread over the set
    assert A.held_out(RC, "000007") == A.held_out(dataclasses.replace(RC, appearance_seed=5), "000007")
    with pytest.raises(ValueError, match="inside the training ranges"):
        A.check_held_out(dataclasses.replace(RC, hue_gap=(0.45, 0.5)))
    with pytest.raises(ValueError, match="camera_distance"):
        A.check_held_out(dataclasses.replace(RC, camera_distance_range=(2.8, 4.5)))


def test_the_body_stays_in_frame_for_every_draw_and_the_held_out_cameras():
    rest = rest_joints()[None]                                               # a standing body, 1 frame
    tall = rest.copy()
    for wrist, dx in ((20, 0.12), (21, -0.12)):                               # hands raised over the head
        tall[0, wrist] = rest[0, 15] + np.array([dx, 0.3, 0.0])
    for app in [A.draw(RC, f"{i:06d}") for i in range(200)] + list(A.HELD_OUT):
        cams = A.appearance_cameras(rest[:, 0], app, RC)
        for pose in (rest, tall):
            px = project(pose, cams, 64)
            assert (px > 0).all() and (px < 64).all(), app


def test_sin_cos_and_colour_maths():
    for x in np.linspace(-math.pi, math.pi, 101):
        s, c = A.sin_cos(x)
        assert abs(s - math.sin(x)) < 1e-15 and abs(c - math.cos(x)) < 1e-15
    with pytest.raises(ValueError, match="pi"):
        A.sin_cos(4.0)
    assert A.to_uint8(A.hsv_to_rgb(0.0, 1.0, 1.0)) == (255, 0, 0)
    assert A.to_uint8(A.hsv_to_rgb(1 / 3, 1.0, 1.0)) == (0, 255, 0)
    h, s, v = A.rgb_hsv(A.to_uint8(A.hsv_to_rgb(0.62, 0.5, 0.7)))
    assert abs(h - 0.62) < 0.01 and abs(s - 0.5) < 0.02 and abs(v - 0.7) < 0.01


def test_body_colours_follow_the_clothes_pattern_and_sleeves():
    body = build_body()
    base = A.HELD_OUT[0]
    part = {p.name: i for i, p in enumerate(body.parts)}
    solid = A.body_colors(body, base)
    torso = body.part == part["torso"]
    assert len(np.unique(solid[torso], axis=0)) == 1
    striped = A.body_colors(body, dataclasses.replace(base, shirt_pattern="stripes", sleeves="short"))
    assert len(np.unique(striped[torso], axis=0)) == 2
    forearm = body.part == part["left_forearm"]
    assert (striped[forearm] == base.skin).all() and (solid[forearm] == base.shirt).all()
    assert solid.dtype == np.uint8 and solid.shape == body.colors.shape


def test_the_smoke_profile_renders_one_look_and_the_lite_profile_many():
    cfg = C.load("smoke")
    assert cfg.render.appearance == "fixed" and not cfg.render.held_out
    settings = job.render_settings(cfg)
    assert sorted(settings["render"]) == sorted(["resolution", "n_frames", "views", "camera_distance",
                                                 "camera_height", "fov_deg", "track_root", "sole", "backend"])
    assert "appearance_code" not in settings
    lite = C.load("lite")
    assert lite.render.appearance == "varied" and lite.render.held_out
    shipped = mio.load_json(REPO / "weights" / "lite" / "encoders" / "shipped.json")["inputs"]["render"]
    assert mio.config_hash(job.render_settings(lite)) == shipped          # the shipped encoders match the profile
    fixed = C.load("lite", ["render.appearance=fixed"])
    assert mio.config_hash(job.render_settings(fixed)) != shipped
    assert job.job_config(C.load("smoke", ["render.held_out=true"]), Path(".")) == job.job_config(cfg, Path("."))


def test_bad_appearance_settings_are_one_line_errors():
    with pytest.raises(ValueError, match="render.appearance=wild"):
        C.load("smoke", ["render.appearance=wild"])
    with pytest.raises(ValueError, match="render.camera_elevation_deg"):
        C.load("smoke", ["render.camera_elevation_deg=12,-6"])
    with pytest.raises(ValueError, match="render.patterns"):
        C.load("smoke", ["render.patterns=plaid"])


def _state(resolution=32, n_frames=3):
    from motionduet_lite.render.renderer import Renderer
    from motionduet_lite.render.skinning import skinning_weights
    cfg = dataclasses.replace(RC, resolution=resolution, n_frames=n_frames)
    body = build_body()
    return {"cfg": cfg, "body": body, "weights": skinning_weights(body), "renderer": Renderer(body, resolution)}


@pytest.mark.render
def test_varied_render_differs_from_the_fixed_one_and_repeats():
    joints = teach.swing_motion(12)
    s1, s2 = _state(), _state()
    try:
        fixed, _ = job.render_motion(joints, None, s1)
        app = A.draw(s1["cfg"], "000001")
        varied, _ = job.render_motion(joints, None, s1, appearance=app)
        assert varied.shape == fixed.shape and np.abs(varied.astype(int) - fixed).mean() > 5
        assert np.array_equal(job.render_motion(joints, None, s1, appearance=app)[0], varied)
        assert np.array_equal(job.render_motion(joints, None, s2, appearance=app)[0], varied)   # a fresh renderer
        other, _ = job.render_motion(joints, None, s1, appearance=A.draw(s1["cfg"], "000002"))
        assert not np.array_equal(other, varied)
        held, _ = job.render_motion(joints, None, s1, appearance=A.HELD_OUT[1])
        assert not np.array_equal(held, varied)
        # back to the fixed look: the same bytes as before any appearance was set
        assert np.array_equal(job.render_motion(joints, None, s1)[0], fixed)
    finally:
        s1["renderer"].close()
        s2["renderer"].close()


@pytest.mark.render
def test_default_render_bytes_are_unchanged():
    """The fixed path is the code path from before appearances existed, written out here (the rig of
    cameras.make_cameras on a Renderer that never had an appearance set), and gives the same bytes. (On this
    project's machine a demo clip's video had sha256 5c1570ff92a3569a... both before render/appearance.py was
    added and after; the smoke cache's first six clips re-rendered to their manifest's hashes.)"""
    from motionduet_lite.render.cameras import make_cameras
    from motionduet_lite.render.skinning import skin_motion
    joints = teach.swing_motion(20)
    s, ref = _state(32, 4), _state(32, 4)
    try:
        video, _ = job.render_motion(joints, None, s)
        cfg, sub = ref["cfg"], joints[job.sample_frames(len(joints), 4)]
        verts, normals = skin_motion(ref["body"], ref["weights"], sub, None, normals=True)
        cams = make_cameras(sub[:, 0], cfg.views, cfg.camera_distance, cfg.camera_height, cfg.fov_deg, cfg.track_root)
        ref["renderer"].set_floor(float(joints[..., 1].min()) - cfg.sole)
        expected = ref["renderer"].render_clip(verts, cams, normals)
    finally:
        s["renderer"].close()
        ref["renderer"].close()
    assert s["renderer"].appearance is None and np.array_equal(video, expected)


@pytest.mark.render
def test_held_out_job_renders_the_test_clips_a_second_time(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=20)
    (root / "test.txt").write_text("000002\n")
    over = ["render.resolution=16", "render.n_frames=2", "render.appearance=varied", "render.held_out=true"]
    m = job.run_job("smoke", over, root=root, out=tmp_path / "r", workers=1, progress=False)
    held = mio.load_json(tmp_path / "r" / "held_out" / "manifest.json")
    assert sorted(m["clips"]) == ["000000", "000001", "000002"] and sorted(held["clips"]) == ["000002"]
    assert held["config"]["appearances"] == "held_out" and m["config"]["appearance_code"] == A.APPEARANCE_VERSION
    assert held["clips"]["000002"]["sha256"] != m["clips"]["000002"]["sha256"]
    again = job.run_job("smoke", over, root=root, out=tmp_path / "r", workers=1, progress=False)   # resumes
    assert again["clips"] == m["clips"]
    assert json.loads((tmp_path / "r" / "held_out" / "manifest.json").read_text())["clips"] == held["clips"]


CHILD = r"""
import dataclasses, hashlib, json, sys
import numpy as np
from motionduet_lite import config, teach
from motionduet_lite.render import appearance as A, job
rc = dataclasses.replace(config.load("smoke").render, resolution=32, n_frames=3)
apps = [A.draw(rc, c) for c in ("000001", "000002", "000005")] + [A.held_out(rc, "000003")]
rec = {"draws": hashlib.sha256(json.dumps([a.to_dict() for a in apps]).encode()).hexdigest()[:16],
       "cameras": hashlib.sha256(b"".join(A.appearance_cameras(np.zeros((1, 3)), a, rc).position.tobytes()
                                           for a in apps)).hexdigest()[:16],
       "stills": hashlib.sha256(job.appearance_stills(rc, teach.swing_motion(12)[6], apps, "east", 32).tobytes()
                                ).hexdigest()[:16]}
print(json.dumps(rec))
sys.stdout.flush()
import os; os._exit(0)
"""


@pytest.mark.render
def test_varied_renders_are_the_same_under_emulated_older_cpus():
    """The draws, the cameras and the pixels of varied and held-out appearances do not change when numpy, OpenBLAS
    and llvmpipe are told to use an older processor's code (as tests/test_render_cpu_independence.py does for
    the fixed render)."""
    def child(extra):
        env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE",
                                                                 "LP_NATIVE_VECTOR_WIDTH")}
        env.update({"PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                    "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}, **extra)
        r = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=REPO, capture_output=True, text=True,
                           check=False, timeout=120)
        assert r.returncode == 0, f"{extra}: exit {r.returncode}\n{r.stderr[-2000:]}"
        return json.loads(r.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(2) as pool:                                  # two fresh processes at a time
        got = list(pool.map(child, ({}, {"NPY_DISABLE_CPU_FEATURES": "X86_V3", "OPENBLAS_CORETYPE": "Prescott",
                                         "LP_NATIVE_VECTOR_WIDTH": "128"})))
    assert got[0] == got[1]
