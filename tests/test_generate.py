"""`generate` writes by extension with a JSON sidecar, refuses bad requests before sampling, names the user's
path when a write fails (and keeps nothing), and `show` reads everything it writes."""
import json

import numpy as np
import pytest
import torch

from motionduet_lite import bvh, cli, config, features
from motionduet_lite import generate as G
from motionduet_lite import motion_files
from motionduet_lite.pipeline import MotionDuetPipeline, weights_hash


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("w") / "pipe"
    cfg = config.load("smoke", {"text": {"name": "hash"}})
    mean, std = np.linspace(-0.1, 0.1, 263).astype(np.float32), np.full(263, 0.05, np.float32)
    MotionDuetPipeline.from_config(cfg, mean, std).save_pretrained(folder)
    return folder


def _generate(weights, out, *extra, texts=("a person walks forward",), length=("12",)):
    argv = ["generate", "--weights", str(weights), "--out", str(out), "--steps", "2", "--seed", "3"]
    for t in texts:
        argv += ["--text", t]
    return cli.main(argv + ["--length", *length, *extra])


@pytest.fixture()
def no_sampling(monkeypatch):
    """Fail the test if the DDIM run starts (the error must come before it)."""
    def boom(*a, **k):
        raise AssertionError("sampling started")
    monkeypatch.setattr(MotionDuetPipeline, "__call__", boom)


@pytest.mark.parametrize("ext", [".npy", ".bvh", ".gif", ".mp4", ".npz"])
def test_each_format_with_sidecar_and_show(weights, tmp_path, ext, capsys):
    out = tmp_path / f"walk{ext}"
    assert _generate(weights, out) == 0
    side = json.loads((tmp_path / f"walk{ext}.json").read_text())
    assert side["texts"] == ["a person walks forward"] and side["lengths"] == [12] and side["seed"] == 3
    assert side["weights_sha256"] == weights_hash(weights) and side["steps"] == 2 and side["mode"] == "auto"
    assert side["config"]["denoiser"]["d_model"] == 32 and side["files"] == [str(out)]
    expected = {f"walk{ext}", f"walk{ext}.json"} | ({f"walk{ext}.npz"} if ext in (".gif", ".mp4") else set())
    assert {p.name for p in tmp_path.iterdir()} == expected
    # the same motion, read back from what was written (the .npz of the same call is the reference)
    assert _generate(weights, tmp_path / "ref.npz") == 0
    with np.load(tmp_path / "ref.npz") as z:
        ref = z["joints"][0, :12]
        assert z["features"].shape == (1, 12, 263) and list(z["texts"]) == ["a person walks forward"]
    joints, caption = motion_files.read_motion(out)
    assert caption == "a person walks forward" and joints.shape == (12, 22, 3)
    if ext == ".bvh":       # a BVH has one length per bone: what bvh's own IK + FK make of the motion, to print precision
        offsets, local = bvh.solve(ref)
        ref = bvh.fk(offsets, local, ref[:, 0].astype(np.float64))
    np.testing.assert_allclose(joints, ref, atol=1e-5)
    if ext == ".npy":                               # HumanML3D layout, de-normalised
        f = np.load(out)
        assert f.shape == (12, 263) and f.dtype == np.float32
        np.testing.assert_allclose(features.features_to_joints(f), ref, atol=1e-5)
    png = tmp_path / "show.png"
    capsys.readouterr()
    assert cli.main(["show", str(out), "--out", str(png)]) == 0 and png.stat().st_size > 1000
    assert "12 frames" in capsys.readouterr().out


def test_several_texts(weights, tmp_path):
    texts = ("a person walks forward", "a man waves", "someone jumps")
    assert _generate(weights, tmp_path / "m.bvh", texts=texts, length=("12", "8", "16")) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["m-0.bvh", "m-0.bvh.json", "m-1.bvh", "m-1.bvh.json", "m-2.bvh", "m-2.bvh.json"]
    for k, (t, n) in enumerate(zip(texts, (12, 8, 16))):
        side = json.loads((tmp_path / f"m-{k}.bvh.json").read_text())
        assert side["texts"] == [t] and side["lengths"] == [n] and side["index"] == k and len(side["files"]) == 3
        assert bvh.read_bvh(tmp_path / f"m-{k}.bvh").shape == (n, 22, 3)
    assert _generate(weights, tmp_path / "all.npz", texts=texts, length=("12", "8", "16")) == 0
    with np.load(tmp_path / "all.npz") as z:
        assert z["joints"].shape == (3, 16, 22, 3) and z["lengths"].tolist() == [12, 8, 16]
        assert list(z["texts"]) == list(texts)
    joints, caption = motion_files.read_motion(tmp_path / "all.npz", index=1)
    assert caption == "a man waves" and joints.shape == (8, 22, 3)
    with pytest.raises(ValueError, match=r"--index 5: .*holds 3 clip"):
        motion_files.read_motion(tmp_path / "all.npz", index=5)


@pytest.mark.parametrize("args,message", [
    (dict(out="walk.txt"), r"--out .*walk\.txt: unknown extension '\.txt'; expected one of \.npy, \.bvh"),
    (dict(out="walk"), r"unknown extension '\(none\)'"),
    (dict(out="file/walk.npz"), r"--out .*file/walk\.npz: cannot write there \(.*file is a file, not a folder\)"),
    (dict(out="folder.npz"), r"--out .*folder\.npz: is a folder"),
    (dict(length=("200",)), r"--length 200: above the trained maximum of 196 frames"),
    (dict(length=("0",)), r"--length: expected frames >= 1, got 0"),
    (dict(length=("8", "9")), r"--length: expected one value or one per --text \(1\), got 2"),
    (dict(extra=("--omega", "-1")), r"--omega: expected a weight >= 0"),
    (dict(extra=("--steps", "0")), r"--steps: expected 1\.\.1000 DDIM steps, got 0"),
    (dict(extra=("--video", "nothing.npy")), r"nothing\.npy"),
    (dict(extra=("--device", "nosuch")), r"--device nosuch"),
])
def test_errors_before_sampling(weights, tmp_path, monkeypatch, capsys, no_sampling, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.npz").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    rc = _generate(weights, args.get("out", "walk.npz"), *args.get("extra", ()), length=args.get("length", ("12",)))
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert __import__("re").search(message, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_fractional_length_is_refused(weights, tmp_path, no_sampling):
    with pytest.raises(SystemExit):                               # argparse: "invalid int value: '12.5'"
        _generate(weights, tmp_path / "w.npz", length=("12.5",))
    assert list(tmp_path.iterdir()) == []


def test_allow_long_samples_past_the_maximum(weights, tmp_path):
    with pytest.warns(UserWarning, match="exceed the trained maximum"):
        assert _generate(weights, tmp_path / "long.npy", "--allow-long", length=("200",)) == 0
    assert np.load(tmp_path / "long.npy").shape == (200, 263)


def test_a_failed_write_names_the_users_path_and_keeps_nothing(weights, tmp_path, monkeypatch, capsys):
    real = bvh.write_bvh
    calls = []

    def full_disk(path, joints, *a, **k):
        calls.append(path)
        if len(calls) == 2:                                       # the second clip hits a full disk mid-write
            from motionduet_lite.io import atomic_path
            with atomic_path(path):
                raise OSError(28, "No space left on device")
        return real(path, joints, *a, **k)

    monkeypatch.setattr(bvh, "write_bvh", full_disk)
    rc = _generate(weights, tmp_path / "m.bvh", texts=("walk", "wave"))
    err = capsys.readouterr().err.strip().splitlines()[-1]       # after the DDIM progress bar
    assert rc == 2
    assert f"--out {tmp_path / 'm-1.bvh'}: could not write (No space left on device); nothing was kept" in err
    assert ".tmp" not in err
    assert list(tmp_path.iterdir()) == []                         # m-0.bvh and its sidecar removed, no temp files


def test_show_errors(tmp_path, capsys):
    (tmp_path / "x.gif").write_bytes(b"GIF89a")
    rc = cli.main(["show", str(tmp_path / "x.gif"), "--out", str(tmp_path / "y.png")])
    assert rc == 2 and "an animation holds pixels, not a motion" in capsys.readouterr().err
    rc = cli.main(["show", str(tmp_path / "x.gif"), "--out", str(tmp_path / "y.txt")])
    assert rc == 2 and "expected a file ending in .gif, .mp4, .png, .bvh" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.gif"]


def test_output_paths():
    assert G.output_paths("a/w.bvh", 1) == [G.Path("a/w.bvh")]
    assert G.output_paths("a/w.bvh", 2) == [G.Path("a/w-0.bvh"), G.Path("a/w-1.bvh")]
    assert G.output_paths("a/w.npz", 3) == [G.Path("a/w.npz")]


def test_read_bvh_inverts_write_bvh(tmp_path):
    """read_bvh is an ordinary BVH reader: on a clip with constant bones it returns the joints written."""
    from motionduet_lite import skeleton as sk
    rng = np.random.default_rng(0)
    T = 10
    rot = torch.from_numpy(np.stack([np.eye(3)] * 22)[None].repeat(T, 0))
    ang = torch.from_numpy(rng.uniform(-0.6, 0.6, (T, 22)))
    c, s = torch.cos(ang), torch.sin(ang)
    rx = torch.zeros(T, 22, 3, 3, dtype=torch.float64)
    rx[..., 0, 0], rx[..., 1, 1], rx[..., 1, 2], rx[..., 2, 1], rx[..., 2, 2] = 1, c, -s, s, c
    rot = rx @ rot
    root = torch.from_numpy(np.c_[np.linspace(0, 1, T), np.full(T, 0.9), np.linspace(0, 2, T)])
    joints = sk.fk_hierarchical(rot, root).numpy()
    path = bvh.write_bvh(tmp_path / "x.bvh", joints)
    np.testing.assert_allclose(bvh.read_bvh(path), joints, atol=1e-5)
    np.testing.assert_allclose(bvh.read_bvh(bvh.write_bvh(tmp_path / "cm.bvh", joints, scale=100), scale=100), joints,
                               atol=1e-5)
    (tmp_path / "cut.bvh").write_text(path.read_text()[:-400])
    with pytest.raises(ValueError, match="cut.bvh: the MOTION section is truncated"):
        bvh.read_bvh(tmp_path / "cut.bvh")


def test_read_only_folder_is_refused_before_sampling(weights, tmp_path, capsys, no_sampling):
    """sysfs refuses new files even to root (chmod alone does not stop root), so it stands in for a read-only disk."""
    import tempfile
    try:
        with tempfile.TemporaryFile(dir="/sys"):
            pytest.skip("/sys is writable here")
    except OSError:
        pass
    rc = _generate(weights, "/sys/walk.npz")
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("motionduet-lite generate: error: --out /sys/walk.npz: cannot write in /sys ("), err


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_seed_beyond_64_bits_is_refused_before_loading(weights, tmp_path, monkeypatch, capsys):
    def no_load(*a, **k):
        raise AssertionError("weights loaded")
    monkeypatch.setattr(MotionDuetPipeline, "from_pretrained", no_load)
    argv = ["generate", "--weights", str(weights), "--text", "a person walks", "--out", str(tmp_path / "m.npy"),
            "--seed", str(2 ** 70)]
    assert cli.main(argv) == 2
    _one_line_error(capsys, "--seed", str(2 ** 70), "64 bits")
    G.check_seed(2 ** 64 - 1)
    G.check_seed(-5)                                          # torch wraps negative seeds: still accepted


def test_nan_in_video_features_names_the_file(weights, tmp_path, capsys, no_sampling):
    v = np.zeros((1, 8, 128), np.float32)
    v[0, 2, 7] = np.nan
    np.save(tmp_path / "v.npy", v)
    assert _generate(weights, tmp_path / "m.npy", "--video", str(tmp_path / "v.npy")) == 2
    _one_line_error(capsys, "--video", str(tmp_path / "v.npy"), "NaN", "[0, 2, 7]")


def test_a_length_that_cannot_fit_in_memory_is_refused_before_sampling(weights, tmp_path, capsys, no_sampling):
    assert _generate(weights, tmp_path / "m.npy", "--allow-long", length=("100000",)) == 2
    err = _one_line_error(capsys, "--length 100000", "GB", "available")
    pipe = MotionDuetPipeline.from_pretrained(weights)
    need = G.decode_memory_bytes(pipe, 1, 100000)
    assert need >= pipe.vae.cfg.n_heads * 100000 ** 2 * 4                # at least the attention scores
    assert G.decode_memory_bytes(pipe, 2, 100) == 2 * G.decode_memory_bytes(pipe, 1, 100)
    G.check_memory(pipe, [196], torch.device("cpu"), available=10 ** 9)  # an ordinary length fits
    with pytest.raises(ValueError, match="--length 196.*available"):
        G.check_memory(pipe, [196], torch.device("cpu"), available=1000)
    assert "cpu" in err


def test_pipe_text_none_is_a_clear_value_error(weights):
    pipe = MotionDuetPipeline.from_pretrained(weights)
    with pytest.raises(ValueError, match="^text: expected a caption .*got NoneType"):
        pipe(None, 12)
    with pytest.raises(ValueError, match="^text: expected a caption .*got int"):
        pipe(3, 12)
    with pytest.raises(ValueError, match="^seed: .*64 bits"):
        pipe(["a person walks"], 12, seed=2 ** 70)
