"""Teaching scaffolding: procedural motions are real 263 features, the video proxy is paired, the toys run, sizes."""
import numpy as np
import pytest
import torch

from motionduet_lite import config, teach
from motionduet_lite.teach.blobs import BLOB_PATHS, toy_clips
from motionduet_lite.features import features_to_joints, joints_to_features


def test_procedural_motion_roundtrips_through_features():
    rng = np.random.default_rng(0)
    for action in teach.PROCEDURAL_ACTIONS:
        j = teach.procedural_joints(action, 41, rng)
        assert j.shape == (41, 22, 3) and np.isfinite(j).all()
        feats = joints_to_features(j, uniform=False)
        assert feats.shape == (40, 263)
        back = features_to_joints(feats)
        rel = lambda x: x - x[:, :1]
        assert np.abs(rel(back) - rel(j[:-1])).max() < 1e-4          # same poses, root-relative
    walk, stand = teach.procedural_joints("walk", 40, rng), teach.procedural_joints("stand", 40, rng)
    assert np.linalg.norm(walk[-1, 0] - walk[0, 0]) > 1.0 > np.linalg.norm(stand[-1, 0] - stand[0, 0])


def test_video_proxy_is_deterministic_and_paired():
    rng = np.random.default_rng(0)
    joints = [teach.procedural_joints(a, 40, rng) for a in ("walk", "wave")]
    v1, v2 = teach.video_proxy(joints, 4, 16), teach.video_proxy(joints, 4, 16)
    assert v1.shape == (2, 4, 16) and torch.equal(v1, v2)
    assert not torch.allclose(v1[0], v1[1])
    t = teach.hash_text(["a person walks", "a person walks", "someone waves"], 32)
    assert torch.equal(t[0], t[1]) and not torch.equal(t[0], t[2])


def test_toy_denoiser_and_mixture():
    x, y = teach.toy_mixture(100, np.random.default_rng(0))
    assert x.shape == (100, 2) and set(y.tolist()) <= {0, 1, 2}
    model = teach.ToyDenoiser()
    H = model.condition(y)
    assert model(x[:, None], torch.zeros(100, dtype=torch.long), H).shape == (100, 1, 2)


def test_sizes_per_profile():
    smoke, lite = teach.sizes("smoke"), teach.sizes("lite")
    assert 0 < smoke.n_held < smoke.n <= lite.n and smoke.vae_steps < lite.vae_steps
    c = config.load("lite")
    assert (lite.vae_steps, lite.den_steps, lite.lr) == (c.vae.steps, c.denoiser.steps, c.vae.lr)
    with pytest.raises(ValueError, match="profile"):
        teach.sizes("paper")


def test_blob_clips_follow_their_paths():
    videos, motion, paths = toy_clips(8, num_frames=6, size=16, seed=0)
    assert videos.shape == (8, 4, 6, 16, 16, 3) and videos.dtype == np.uint8 and motion.shape == (8, 6, 6)
    assert paths == [BLOB_PATHS[i % 4] for i in range(8)]
    assert np.array_equal(videos[0, 1, 0], np.rot90(videos[0, 0, 0]))          # the four cameras are rotations
    again = toy_clips(8, num_frames=6, size=16, seed=0)
    assert np.array_equal(videos, again[0]) and np.array_equal(motion, again[1])


def test_swing_motion_keeps_bone_lengths(tmp_path):
    from motionduet_lite import skeleton
    j = teach.swing_motion(30, amplitude=0.8, speed=0.02, turn=1.0)
    bones = np.linalg.norm(j[:, 1:] - j[:, skeleton.PARENTS[1:]], axis=-1)
    assert np.abs(bones - bones[0]).max() < 1e-9 and j[..., 1].min() == pytest.approx(0.0)
    root = teach.write_demo_dataset(tmp_path / "d", n=3, T=12)
    assert (root / "new_joints" / "000002.npy").is_file() and (root / "all.txt").read_text().split() == ["000000", "000001", "000002"]


def test_tiny_trainers_cache_and_score(tmp_path, monkeypatch):
    from motionduet_lite.teach import standin
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    monkeypatch.setattr(standin, "text_features", lambda c, caps: (teach.hash_text(caps, c.denoiser.text_dim), "hash"))
    cfg = config.load("smoke")
    data = teach.motion_text_video(cfg, n=12, n_frames=40, use_dataset=False)
    cfg = teach.fit_config(cfg, data)
    assert cfg.denoiser.video_dim == data["video"].shape[2] and cfg.denoiser.text_dim == data["text"].shape[1]
    train, held = teach.split(data, n_held=3)
    assert len(train["captions"]) == 9 and len(held["captions"]) == 3
    vae, hist = teach.tiny_vae(cfg, train, steps=3)
    assert len(hist["loss"]) == 3
    vae2, hist2 = teach.tiny_vae(cfg, train, steps=3)                          # cached: the same weights back
    assert hist2 == hist and all(torch.equal(a, b) for a, b in zip(vae.state_dict().values(), vae2.state_dict().values()))
    pipe, _ = teach.tiny_pipeline(cfg, train, vae, den_steps=3)
    err = teach.denoising_error(pipe, held, with_video=True, n_t=2)
    assert np.isfinite(err) and err > 0
