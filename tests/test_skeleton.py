import numpy as np
import pytest
import torch

from motionduet_lite import quaternion as Q
from motionduet_lite import skeleton as sk


def random_quats(*shape, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Q.qnormalize(torch.randn(*shape, 4, generator=g, dtype=torch.float64))


def test_topology():
    assert sk.PARENTS[0] == -1 and len(sk.PARENTS) == 22
    assert all(sk.PARENTS[i] < i for i in range(1, 22))
    assert sorted({j for c in sk.KINEMATIC_CHAIN for j in c}) == list(range(22))


def test_bone_lengths_match_real_clip(real_clip):
    j = real_clip["joints"]
    lengths = np.linalg.norm(j[:, 1:] - j[:, sk.PARENTS[1:]], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(sk.BONE_LENGTHS[1:], lengths.shape), atol=2e-6)


def test_quaternion_basics():
    q, r = random_quats(10), random_quats(10, seed=1)
    v = torch.randn(10, 3, dtype=torch.float64)
    np.testing.assert_allclose(Q.qrot(Q.qmul(q, r), v), Q.qrot(q, Q.qrot(r, v)), atol=1e-12)
    np.testing.assert_allclose(Q.qrot(Q.qinv(q), Q.qrot(q, v)), v, atol=1e-12)
    m = Q.quat_to_matrix(q)
    np.testing.assert_allclose((m @ v[..., None])[..., 0], Q.qrot(q, v), atol=1e-12)
    back = Q.matrix_to_quat(m)
    np.testing.assert_allclose(torch.minimum((back - q).abs().amax(-1), (back + q).abs().amax(-1)), 0, atol=1e-9)
    np.testing.assert_allclose(Q.cont6d_to_matrix(Q.quat_to_cont6d(q)), m, atol=1e-12)
    a, b = torch.randn(10, 3, dtype=torch.float64), torch.randn(10, 3, dtype=torch.float64)
    rotated = Q.qrot(Q.qbetween(a, b), a)
    np.testing.assert_allclose(rotated / rotated.norm(dim=-1, keepdim=True), b / b.norm(dim=-1, keepdim=True), atol=1e-12)


def test_ik_fk_round_trip_on_random_pose_sequence():
    # random local rotations -> joints -> IK -> FK must reproduce the joints exactly (bone directions + lengths)
    T = 30
    quat = random_quats(T, 22, seed=3)
    joints = sk.forward_kinematics(quat, torch.zeros(T, 3, dtype=torch.float64) + torch.tensor([0.0, 0.9, 0.0]))
    back = sk.forward_kinematics(sk.inverse_kinematics(joints), joints[:, 0])
    np.testing.assert_allclose(back, joints, atol=1e-10)


def test_ik_fk_round_trip_on_real_clip(real_clip):
    j = real_clip["joints"].astype(np.float64)
    back = sk.forward_kinematics(sk.inverse_kinematics(j), j[:, 0]).numpy()
    np.testing.assert_allclose(back, j, atol=2e-6)


def test_hierarchical_fk_rest_pose_and_rotation():
    T = 4
    eye = torch.eye(3, dtype=torch.float64).expand(T, 22, 3, 3).clone()
    rest = sk.fk_hierarchical(eye, torch.tensor([0.0, 1.0, 0.0]).expand(T, 3))
    np.testing.assert_allclose(rest[0], sk.rest_pose(1.0), atol=1e-12)
    # rotating the root rotates the whole body rigidly about the pelvis
    R = Q.quat_to_matrix(Q.quat_from_axis_angle(torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64), torch.tensor(0.7, dtype=torch.float64)))
    eye[:, 0] = R
    turned = sk.fk_hierarchical(eye, torch.tensor([0.0, 1.0, 0.0]).expand(T, 3))
    np.testing.assert_allclose(turned[0] - turned[0, 0], (R @ (rest[0] - rest[0, 0]).T).T, atol=1e-12)


def test_mirror_is_an_involution_and_swaps_sides():
    j = sk.rest_pose()[None] + np.random.default_rng(0).normal(0, 0.01, (5, 22, 3))
    m = sk.mirror_joints(j)
    np.testing.assert_allclose(sk.mirror_joints(m), j)
    np.testing.assert_allclose(m[:, 1, 0], -j[:, 2, 0])


def test_uniform_skeleton_rescales_bones():
    j = sk.rest_pose()[None].repeat(3, 0) * 1.3
    u = sk.uniform_skeleton(j)
    lengths = np.linalg.norm(u[:, 1:] - u[:, sk.PARENTS[1:]], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(sk.BONE_LENGTHS[1:], lengths.shape), atol=1e-9)


@pytest.mark.parametrize("bad", [np.zeros((10, 21, 3)), np.zeros((10, 22)), np.full((3, 22, 3), np.nan)])
def test_bad_joints_raise_clear_error(bad):
    with pytest.raises(ValueError, match="joints"):
        sk.inverse_kinematics(bad)


def test_swing_matrix_including_opposite_vectors():
    u = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.3, -0.2, 0.9]])
    v = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-0.5, 0.1, 0.2]])
    R = Q.swing_matrix(u, v)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)
    np.testing.assert_allclose(np.einsum("tij,tj->ti", R, unit(u)), unit(v), atol=1e-12)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    # the same rotation as the quaternion qbetween (away from the antipodal case)
    qm = Q.quat_to_matrix(Q.qbetween(torch.from_numpy(u[1:]), torch.from_numpy(v[1:]))).numpy()
    np.testing.assert_allclose(R[1:], qm, atol=1e-12)
