"""Feature cache (resumable, byte-identical, tagged), the probe scores, and the stage jobs end to end."""
import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.encoders import cache, jobs, store
from motionduet_lite.encoders.data import VideoSet
from motionduet_lite.encoders.probe import probe_scores
from motionduet_lite.teach.blobs import toy_clips
from motionduet_lite.encoders.video import VideoViT


@pytest.fixture(scope="module")
def c():
    return config.load("smoke").video


@pytest.fixture(scope="module")
def videos(c):
    return VideoSet(toy_clips(6, c.num_frames, c.image_size, seed=1)[0])


def _bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.npy"))}


def test_cache_resumes_with_identical_bytes(c, videos, tmp_path):
    torch.manual_seed(0)
    enc = VideoViT.from_config(c).eval()
    tag = cache.feature_tag("test", enc)
    r = cache.build_features(enc, videos, tmp_path / "a", tag, progress=False)
    assert r["written"] == 6
    ref = _bytes(tmp_path / "a" / tag / "features")
    # interrupted after 2 clips (and a stray temp file from a killed write), then resumed
    r1 = cache.build_features(enc, videos, tmp_path / "b", tag, limit=2, progress=False)
    (tmp_path / "b" / tag / "features" / ".000004.npy.123.tmp").write_bytes(b"half")
    assert r1["written"] == 2 and len(list((tmp_path / "b" / tag / "features").glob("*.npy"))) == 2
    r2 = cache.build_features(enc, videos, tmp_path / "b", tag, progress=False)
    assert (r2["written"], r2["skipped"]) == (4, 2)
    assert _bytes(tmp_path / "b" / tag / "features") == ref
    feats = cache.load_features(tmp_path / "b", tag, videos.ids)
    tv = c.num_frames // c.tubelet_size
    assert feats.shape == (6, 4, tv, c.hidden_size) and feats.dtype == np.float32
    # a different encoder gets a different tag, and may not write into this one's folder
    other = VideoViT.from_config(c)
    assert cache.feature_tag("test", other) != tag
    rerendered = VideoSet(toy_clips(6, c.num_frames, c.image_size, seed=9)[0])
    assert cache.feature_tag("test", enc, videos) != cache.feature_tag("test", enc, rerendered)
    with pytest.raises(ValueError, match="another encoder"):
        cache.build_features(other, videos, tmp_path / "b", tag, progress=False)
    with pytest.raises(FileNotFoundError, match="expected an .npy"):
        cache.load_features(tmp_path / "b", tag, ["nope"])


def test_probe_separates_informative_from_random_features():
    rng = np.random.default_rng(0)
    N, V, Tv, Dm = 60, 4, 8, 20
    motion = rng.standard_normal((N, Tv, Dm))
    W = rng.standard_normal((Dm, 32))
    good = motion[:, None] @ W + 0.1 * rng.standard_normal((N, V, Tv, 32))   # linear in the motion
    bad = rng.standard_normal((N, V, Tv, 32))
    sg = probe_scores(good[:40], motion[:40], good[40:], motion[40:])
    sb = probe_scores(bad[:40], motion[:40], bad[40:], motion[40:])
    assert sg["r2"] > 0.95 and sg["r_at_1"] > 0.95
    assert sb["r2"] < 0.05 and sb["r_at_1"] < 0.3
    assert sg["chance_r_at_1"] == pytest.approx(1 / 20)
    with pytest.raises(ValueError, match="same N and Tv"):
        probe_scores(good[:40], motion[:39], good[40:], motion[40:])


def test_stage_jobs_end_to_end(c, tmp_path):
    """pretrain -> finetune -> distill -> features -> probe on toy clips; a rerun skips every finished stage."""
    torch.manual_seed(0)
    vids, motion, _ = toy_clips(12, c.num_frames, c.image_size, seed=2)
    vs = VideoSet(vids)
    train = np.arange(8)
    from motionduet_lite.encoders.finetune import check_targets
    y = check_targets(motion, 12, c.num_frames // c.tubelet_size, c.num_frames, c.tubelet_size)
    jobs.run_pretrain(c, vs, tmp_path / "pretrained", clips=train)
    jobs.run_finetune(c, vs, y, tmp_path / "finetuned", tmp_path / "pretrained", clips=train)
    jobs.run_distill(c, vs, y, tmp_path / "distilled", tmp_path / "finetuned", clips=train)
    assert all(store.is_done(tmp_path / s) for s in store.STAGES)
    index = jobs.run_features(tmp_path, vs, progress=False)
    assert set(index) == set(store.STAGES)
    scores = jobs.run_probe(tmp_path, vs.ids[:8], vs.ids[8:], dict(zip(vs.ids, y)))
    assert set(scores) == set(store.STAGES) and all(np.isfinite(s["r2"]) for s in scores.values())
    assert scores["distilled"]["params"] < scores["finetuned"]["params"]
    stamp = (tmp_path / "finetuned" / "model.safetensors").stat().st_mtime_ns
    jobs.run_finetune(c, vs, y, tmp_path / "finetuned", tmp_path / "pretrained", clips=train)
    assert (tmp_path / "finetuned" / "model.safetensors").stat().st_mtime_ns == stamp
    enc = store.load_encoder(tmp_path / "finetuned")
    assert enc.arch["hidden_size"] == c.hidden_size


def test_cli_all_on_a_small_render_folder(tmp_path, capsys):
    """The `motionduet-lite encoders all` path on a fake render folder + HumanML3D-layout data folder."""
    import argparse
    import json

    from motionduet_lite.repro import encoder_stage as cli

    c = config.load("smoke").video
    vids, _, _ = toy_clips(10, c.num_frames, c.image_size, seed=3)
    rng = np.random.default_rng(0)
    render, data = tmp_path / "renders", tmp_path / "data"
    (render / "videos").mkdir(parents=True)
    (data / "new_joint_vecs").mkdir(parents=True)
    ids = [f"{i:06d}" for i in range(10)]
    clips = {}
    for cid, v in zip(ids, vids):
        np.save(render / "videos" / f"{cid}.npy", v)
        T = int(rng.integers(30, 60))
        np.save(data / "new_joint_vecs" / f"{cid}.npy", rng.standard_normal((T - 1, 263)).astype(np.float32))
        clips[cid] = {"frames": np.round(np.linspace(0, T - 1, c.num_frames)).astype(int).tolist()}
    (render / "manifest.json").write_text(json.dumps({"config": {}, "clips": clips}))
    np.save(data / "Mean.npy", np.zeros(263, np.float32))
    np.save(data / "Std.npy", np.ones(263, np.float32))
    (data / "train.txt").write_text("\n".join(ids[:7]))
    (data / "test.txt").write_text("\n".join(ids[7:]))
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    out = tmp_path / "enc"
    args = parser.parse_args(["all", "--profile", "smoke", "--render-root", str(render), "--data-root", str(data),
                              "--out", str(out), "--set", "video.pretrain_steps=10", "video.finetune_steps=10",
                              "video.distill_steps=5", "video.student_finetune_steps=5"])
    assert cli.run(args) == 0
    index = json.loads((out / "features.json").read_text())
    assert set(index) == set(store.STAGES)
    assert np.load(out / index["finetuned"] / "features" / "000000.npy").shape == (4, c.num_frames // 2, c.hidden_size)
    assert set(json.loads((out / "probe.json").read_text())) == set(store.STAGES)
    bad = parser.parse_args(["pretrain", "--profile", "smoke", "--render-root", str(render), "--data-root",
                             str(data), "--out", str(out), "--set", "video.num_frames=16"])
    with pytest.raises(ValueError, match="expects 16 frames"):
        cli.run(bad)


def test_stage_jobs_give_the_same_bytes_for_the_same_seed(c, tmp_path):
    """Each stage seeds its own model (MAE, regression head, student): whatever torch's global RNG did before,
    the same seed writes the same weights, another seed other weights."""
    import dataclasses
    c = dataclasses.replace(c, pretrain_steps=3, finetune_steps=3, distill_steps=3, student_finetune_steps=3)
    vids, motion, _ = toy_clips(12, c.num_frames, c.image_size, seed=2)
    vs = VideoSet(vids)
    train = np.arange(8)
    from motionduet_lite.encoders.finetune import check_targets
    y = check_targets(motion, 12, c.num_frames // c.tubelet_size, c.num_frames, c.tubelet_size)

    def run(root, seed, noise):
        torch.manual_seed(noise)                                    # unrelated global RNG state
        jobs.run_pretrain(c, vs, root / "pretrained", clips=train, seed=seed)
        jobs.run_finetune(c, vs, y, root / "finetuned", root / "pretrained", clips=train, seed=seed + 1)
        jobs.run_distill(c, vs, y, root / "distilled", root / "finetuned", clips=train, seed=seed + 2)
        return {s: (root / s / "model.safetensors").read_bytes() for s in store.STAGES}

    a, b, other = run(tmp_path / "a", 5, 0), run(tmp_path / "b", 5, 123), run(tmp_path / "c", 6, 0)
    assert a == b
    assert all(a[s] != other[s] for s in store.STAGES)


def test_probe_scores_each_part_of_the_motion():
    """With 263-feature targets the probe reports R^2 by part: features that carry only the mirror-symmetric part
    of the joint positions read the pairs' symmetric part and not their side."""
    from motionduet_lite.encoders.probe import motion_groups
    rng = np.random.default_rng(1)
    N, V, Tv = 400, 2, 4
    motion = rng.standard_normal((N, Tv, 263))
    groups = motion_groups(motion)
    assert set(groups) == {"root", "centre_joints", "pairs_symmetric", "pairs_side", "foot_contacts"}
    assert groups["pairs_side"].shape == (N, Tv, 24) and groups["centre_joints"].shape == (N, Tv, 15)
    seen = np.concatenate([groups["pairs_symmetric"], groups["root"]], axis=-1)      # blind to the side
    feats = np.repeat(seen[:, None], V, axis=1) + 0.01 * rng.standard_normal((N, V, Tv, seen.shape[-1]))
    s = probe_scores(feats[:300], motion[:300], feats[300:], motion[300:])["r2_groups"]
    assert s["pairs_symmetric"] > 0.95 and s["root"] > 0.95
    assert s["pairs_side"] < 0.1 and s["centre_joints"] < 0.1
    assert motion_groups(motion[..., :20]) == {}
