"""Notebook helpers: procedural motions are real 263 features, the video proxy is paired, the toy runs."""
import numpy as np
import torch

from motionduet_lite import demo
from motionduet_lite.features import features_to_joints, joints_to_features


def test_procedural_motion_roundtrips_through_features():
    rng = np.random.default_rng(0)
    for action in demo.ACTIONS:
        j = demo.procedural_joints(action, 41, rng)
        assert j.shape == (41, 22, 3) and np.isfinite(j).all()
        feats = joints_to_features(j, uniform=False)
        assert feats.shape == (40, 263)
        back = features_to_joints(feats)
        rel = lambda x: x - x[:, :1]
        assert np.abs(rel(back) - rel(j[:-1])).max() < 1e-4          # same poses, root-relative
    walk, stand = demo.procedural_joints("walk", 40, rng), demo.procedural_joints("stand", 40, rng)
    assert np.linalg.norm(walk[-1, 0] - walk[0, 0]) > 1.0 > np.linalg.norm(stand[-1, 0] - stand[0, 0])


def test_video_proxy_is_deterministic_and_paired():
    rng = np.random.default_rng(0)
    joints = [demo.procedural_joints(a, 40, rng) for a in ("walk", "wave")]
    v1, v2 = demo.video_proxy(joints, 4, 16), demo.video_proxy(joints, 4, 16)
    assert v1.shape == (2, 4, 16) and torch.equal(v1, v2)
    assert not torch.allclose(v1[0], v1[1])
    t = demo._hash_text(["a person walks", "a person walks", "someone waves"], 32)
    assert torch.equal(t[0], t[1]) and not torch.equal(t[0], t[2])


def test_toy_denoiser_and_mixture():
    x, y = demo.toy_mixture(100, np.random.default_rng(0))
    assert x.shape == (100, 2) and set(y.tolist()) <= {0, 1, 2}
    model = demo.ToyDenoiser()
    H = model.condition(y)
    assert model(x[:, None], torch.zeros(100, dtype=torch.long), H).shape == (100, 1, 2)
