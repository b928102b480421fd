import numpy as np
import pytest
import torch

from motionduet_lite import features as F
from motionduet_lite import skeleton as sk
from motionduet_lite.quaternion import qnormalize


def walking_joints(T=60, seed=0):
    """A small procedural motion: the rest pose translating forward and turning, with swinging limbs."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) / 20.0
    quat = np.zeros((T, 22, 4)); quat[..., 0] = 1.0
    yaw = 0.3 * t
    quat[:, 0] = np.stack([np.cos(yaw / 2), 0 * t, np.sin(yaw / 2), 0 * t], -1)
    for j, phase in [(1, 0.0), (2, np.pi), (18, np.pi), (19, 0.0), (4, 0.5)]:  # quat[j] turns the bone into j
        a = 0.4 * np.sin(2 * np.pi * t + phase) + rng.normal(0, 0.01, T)
        quat[:, j] = np.stack([np.cos(a / 2), np.sin(a / 2), 0 * t, 0 * t], -1)
    root = np.stack([0.3 * np.sin(yaw) / 0.3, sk.REST_PELVIS_HEIGHT + 0.02 * np.sin(4 * np.pi * t), 0.3 * t * 3], -1)
    return sk.forward_kinematics(torch.from_numpy(quat), torch.from_numpy(root)).numpy()


def test_real_clip_joints_recovered_exactly(real_clip):
    rec = F.features_to_joints(real_clip["vecs"])
    assert rec.shape == real_clip["joints"].shape
    assert np.abs(rec - real_clip["joints"]).max() <= 1e-5


def test_real_clip_features_recomputed_closely(real_clip):
    feats = F.joints_to_features(real_clip["joints"], uniform=True)
    ref = real_clip["vecs"][: len(feats)]
    err = {k: np.abs(feats[:, s] - ref[:, s]).max() for k, s in F.FEATURE_GROUPS.items()}
    # measured: root_rot_vel 3.0e-4, root_lin_vel 1.4e-4, root_height 4.8e-7, ric 6.8e-3, rot6d 1.3e-2,
    # local_vel 4.1e-4, contacts 0. The residual comes from HumanML3D's Gaussian smoothing of the facing
    # direction (sigma 20 frames) reaching the clip's end: the source had one more frame, which we lack.
    bounds = dict(root_rot_vel=1e-3, root_lin_vel=1e-3, root_height=1e-5, ric=2e-2, rot6d=3e-2,
                  local_vel=1e-3, foot_contact=0.0)
    for k, b in bounds.items():
        assert err[k] <= b, (k, err[k])
    # away from the smoothed end the match is much tighter
    inner = {k: np.abs(feats[:-30, s] - ref[:-30, s]).max() for k, s in F.FEATURE_GROUPS.items()}
    assert inner["ric"] < 2e-3 and inner["rot6d"] < 3e-3 and inner["root_rot_vel"] < 2e-4


def test_real_mean_std_are_group_averaged(real_clip):
    std = real_clip["std"]
    for sl in F.FEATURE_GROUPS.values():
        np.testing.assert_allclose(std[sl], std[sl].mean(), rtol=1e-6)


def test_round_trip_joints_features_joints():
    j = walking_joints()
    feats = F.joints_to_features(j, uniform=False)
    assert feats.shape == (len(j) - 1, 263) and feats.dtype == np.float32
    rec = F.features_to_joints(feats.astype(np.float64))
    canon = F.canonicalize(j, uniform=False)[:-1]
    np.testing.assert_allclose(rec, canon, atol=1e-6)
    # features of the recovered joints are the features again, up to the facing smoothing (sigma 20 frames),
    # which sees one frame fewer; positions and contacts do not depend on it
    again = F.joints_to_features(rec, uniform=False)
    np.testing.assert_allclose(again[:, 3], feats[:-1, 3], atol=1e-6)
    np.testing.assert_array_equal(again[:, 259:], feats[:-1, 259:])
    np.testing.assert_allclose(again[:, 4:67], feats[:-1, 4:67], atol=5e-3)


def test_canonical_frame():
    c = F.canonicalize(walking_joints(), uniform=False)
    assert abs(c[..., 1].min()) < 1e-12                      # on the floor
    np.testing.assert_allclose(c[0, 0, [0, 2]], 0, atol=1e-12)  # first root at the XZ origin
    across = (c[0, 2] - c[0, 1]) + (c[0, 17] - c[0, 16])
    fwd = np.cross([0, 1, 0], across); fwd /= np.linalg.norm(fwd)
    np.testing.assert_allclose(fwd, [0, 0, 1], atol=1e-9)   # faces +Z


def test_torch_recovery_is_differentiable_and_matches_numpy():
    feats = F.joints_to_features(walking_joints(), uniform=False)
    t = torch.from_numpy(feats).requires_grad_(True)
    out = F.features_to_joints(t)
    out.sum().backward()
    assert t.grad is not None and torch.isfinite(t.grad).all()
    np.testing.assert_allclose(out.detach().numpy(), F.features_to_joints(feats), atol=1e-6)
    batched = F.features_to_joints(torch.stack([t.detach(), t.detach()]))
    assert batched.shape == (2, len(feats), 22, 3)


def test_foot_contacts_threshold():
    j = np.repeat(sk.rest_pose()[None], 5, 0)
    j[3:, 7] += [0.1, 0, 0]                                    # left ankle jumps 10 cm between frames 2 and 3
    fl, fr = F.foot_contacts(j, 0.002)
    assert fl[:, 0].tolist() == [1, 1, 0, 1] and fr.all()


def test_mean_std_normalize_round_trip():
    arrays = [F.joints_to_features(walking_joints(seed=s), uniform=False) for s in range(3)]
    mean, std = F.mean_std(arrays)
    assert mean.shape == std.shape == (263,)
    x = arrays[0]
    np.testing.assert_allclose(F.denormalize(F.normalize(x, mean, std), mean, std), x, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("bad, msg", [(np.zeros((10, 262)), "263"), (np.full((4, 263), np.nan), "NaN")])
def test_bad_features_raise(bad, msg):
    with pytest.raises(ValueError, match=msg):
        F.features_to_joints(bad)


def test_bad_joints_raise():
    with pytest.raises(ValueError, match="at least 2 frames"):
        F.joints_to_features(np.zeros((1, 22, 3)))
    with pytest.raises(ValueError, match="22, 3"):
        F.joints_to_features(np.zeros((5, 24, 3)))
    with pytest.raises(ValueError, match="no motions"):
        F.mean_std([])
