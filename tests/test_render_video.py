"""Cameras, the headless renderer and the resumable render job (render/cameras.py, renderer.py, job.py)."""
import numpy as np
import pytest

from motionduet_lite.render import cameras as C
from motionduet_lite import teach
from motionduet_lite.render import job, load_video


def test_cameras_compass_and_projection():
    root = np.array([[0.0, 0.9, 0.0], [1.0, 0.9, 2.0]])
    cams = C.make_cameras(root, distance=3.0, height=0.9)
    np.testing.assert_allclose(cams.position[0, 1], [0, 0.9, 3.0])      # south camera in front (+Z)
    np.testing.assert_allclose(cams.position[1, 0], [4.0, 0.9, 2.0])    # east camera tracks the root
    px = C.project(root[:, None], cams, 64)                              # the root is at the image centre
    np.testing.assert_allclose(px, 32.0, atol=1e-9)
    # the subject's left (+X) appears on the image's right in the south view (it faces the camera)
    left = C.project(np.array([[[0.3, 0.9, 0.0]]]), cams, 64)[0, 1, 0]
    assert left[0] > 32
    fixed = C.make_cameras(root, track_root=False)
    np.testing.assert_allclose(fixed.focal[1], fixed.focal[0])
    with pytest.raises(ValueError, match="unknown view"):
        C.make_cameras(root, views=("up",))


def test_sample_frames_and_shard_parsing():
    np.testing.assert_array_equal(job.sample_frames(40, 4), [0, 13, 26, 39])
    assert job.parse_shard("1/3") == (1, 3) and job.parse_shard(None) == (0, 1)
    for bad in ("3/3", "a/b", "1"):
        with pytest.raises(ValueError, match="k/N"):
            job.parse_shard(bad)


@pytest.fixture(scope="module")
def renderer():
    from motionduet_lite.render.body import build_body
    from motionduet_lite.render.renderer import Renderer
    body = build_body()
    r = Renderer(body, resolution=48)
    yield r
    r.close()


@pytest.mark.render
def test_frames_show_the_body_from_four_sides(renderer):
    from motionduet_lite.render.renderer import BACKGROUND
    from motionduet_lite.render.skinning import skin_motion, skinning_weights
    body = renderer.body
    joints = teach.swing_motion(24, amplitude=0.8, speed=0.03)
    sub = joints[job.sample_frames(24, 4)]
    verts, normals = skin_motion(body, skinning_weights(body), sub, normals=True)
    cams = C.make_cameras(sub[:, 0], distance=3.0, height=0.9)
    video = renderer.render_clip(verts, cams, normals)                    # (4, F, H, W, 3)
    assert video.shape == (4, 4, 48, 48, 3) and video.dtype == np.uint8
    bg = (np.array(BACKGROUND) * 255).round()
    fg = np.abs(video.astype(float) - bg).sum(-1) > 30                    # not background
    assert fg.mean(axis=(2, 3)).min() > 0.05                             # every frame shows something
    for a in range(4):                                                    # views differ
        for b in range(a + 1, 4):
            assert np.abs(video[a].astype(int) - video[b]).mean() > 2
    assert np.abs(video[:, 0].astype(int) - video[:, -1]).mean() > 1      # and frames differ over time
    # the body stays in frame: projected joints fall inside the image and on non-background pixels
    px = C.project(sub, cams, 48)                                         # (F, 4, 22, 2)
    assert (px > 0).all() and (px < 48).all()
    pelvis = px[:, :, 0].round().astype(int)
    hits = [fg[c, f, pelvis[f, c, 1], pelvis[f, c, 0]] for f in range(4) for c in range(4)]
    assert np.mean(hits) > 0.9
    # south (front) and north (back) views differ in colour: light chest vs dark back at the chest pixel
    chest = C.project(sub[:, [9]], cams, 48)[0, :, 0].round().astype(int)
    south, north = video[1, 0][chest[1, 1], chest[1, 0]], video[3, 0][chest[3, 1], chest[3, 0]]
    assert south.astype(int).sum() > north.astype(int).sum() + 100


@pytest.mark.render
def test_render_is_deterministic_and_resumes_to_the_same_bytes(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=4, T=30)
    over = ["render.resolution=32", "render.n_frames=4"]
    full = job.run_job("smoke", over, root=root, out=tmp_path / "a", workers=1, progress=False)
    # interrupted run: two clips done, then a crash leaves a stray temporary file behind
    job.run_job("smoke", over, root=root, out=tmp_path / "b", workers=1, limit=2, progress=False)
    (tmp_path / "b" / "videos" / ".000003.npy.123.tmp").write_bytes(b"partial")
    before = (tmp_path / "b" / "videos" / "000000.npy").stat().st_mtime_ns
    resumed = job.run_job("smoke", over, root=root, out=tmp_path / "b", workers=1, progress=False)
    assert (tmp_path / "b" / "videos" / "000000.npy").stat().st_mtime_ns == before   # finished clip skipped
    assert resumed["clips"] == full["clips"]
    for cid in full["clips"]:
        a = (tmp_path / "a" / "videos" / f"{cid}.npy").read_bytes()
        b = (tmp_path / "b" / "videos" / f"{cid}.npy").read_bytes()
        assert a == b
        v = load_video(tmp_path / "a", cid)
        assert v.shape == (4, 4, 32, 32, 3) and v.dtype == np.uint8
    assert (tmp_path / "a" / "manifest.json").read_bytes() == (tmp_path / "b" / "manifest.json").read_bytes()
    # a regenerated clip (new joints) is re-rendered on the next run, and only that clip
    j = np.load(root / "new_joints" / "000002.npy")
    np.save(root / "new_joints" / "000002.npy", teach.swing_motion(30, amplitude=0.2).astype(np.float32))
    t_other = (tmp_path / "b" / "videos" / "000001.npy").stat().st_mtime_ns
    redo = job.run_job("smoke", over, root=root, out=tmp_path / "b", workers=1, progress=False)
    assert redo["clips"]["000002"]["sha256"] != full["clips"]["000002"]["sha256"]
    assert (tmp_path / "b" / "videos" / "000001.npy").stat().st_mtime_ns == t_other
    np.save(root / "new_joints" / "000002.npy", j)
    job.run_job("smoke", over, root=root, out=tmp_path / "b", workers=1, progress=False)
    # the worker count does not change the bytes, so it does not invalidate the renders
    again = job.run_job("smoke", over + ["render.workers=3"], root=root, out=tmp_path / "a", workers=1, progress=False)
    assert again["clips"] == full["clips"]
    # a changed config is refused unless forced
    with pytest.raises(ValueError, match="--force"):
        job.run_job("smoke", ["render.resolution=24", "render.n_frames=4"], root=root, out=tmp_path / "a",
                    workers=1, progress=False)
    # the skinning error is visible only in pixels: tagged clip 1 vs the same motion untagged
    # (demo dataset: clip 1 is tagged "swap left arm")
    prev = job.write_previews(tmp_path / "a", ["000001"])
    assert prev[0].stat().st_size > 0


@pytest.mark.render
def test_shards_merge_to_the_unsharded_manifest(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=3, T=20)
    over = ["render.resolution=16", "render.n_frames=2"]
    one = job.run_job("smoke", over, root=root, out=tmp_path / "one", workers=1, progress=False)
    for k in range(2):
        job.run_job("smoke", over, root=root, out=tmp_path / "sh", shard=(k, 2), workers=1, progress=False)
    from motionduet_lite.io import load_json
    assert len(load_json(tmp_path / "sh" / "manifest-0-of-2.json")["clips"]) == 2
    assert load_json(job.merge_shards(tmp_path / "sh"))["clips"] == one["clips"]


@pytest.mark.slow
@pytest.mark.render
def test_two_worker_processes_match_one_worker(tmp_path):
    """Worker processes (spawned, each with its own plotter) give the same bytes as one process."""
    root = teach.write_demo_dataset(tmp_path / "data", n=4, T=30)
    over = ["render.resolution=24", "render.n_frames=3"]
    one = job.run_job("smoke", over, root=root, out=tmp_path / "one", workers=1, progress=False)
    two = job.run_job("smoke", over, root=root, out=tmp_path / "two", workers=2, progress=False)
    assert one["clips"] == two["clips"]


def test_bad_inputs(tmp_path):
    from motionduet_lite.render import renderer as R
    with pytest.raises(ValueError, match="backend"):
        R.headless("opengl-please")
    with pytest.raises(FileNotFoundError, match="new_joints"):
        job.dataset_root("smoke", tmp_path)
    with pytest.raises(FileNotFoundError, match="render"):
        load_video(tmp_path, "000000")


def test_missing_headless_library_is_a_clear_error(monkeypatch):
    from motionduet_lite.render import renderer as R
    monkeypatch.setattr(R.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(R.HeadlessGLError, match="apt-get install libegl1"):
        R.headless("egl")


@pytest.mark.render
def test_nan_joints_are_rejected_by_the_job(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=1, T=10)
    from motionduet_lite.io import save_npy
    j = np.load(root / "new_joints" / "000000.npy")
    j[3, 4] = np.nan
    save_npy(root / "new_joints" / "000000.npy", j)
    with pytest.raises(ValueError, match="clip 000000: .*NaN"):
        job.run_job("smoke", root=root, out=tmp_path / "o", workers=1, progress=False)
