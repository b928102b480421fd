import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionduet_lite import bvh
from motionduet_lite import skeleton as sk

bvhio = pytest.importorskip("bvhio")   # an independent BVH parser with its own FK


def bent_motion(T=48, seed=0):
    """A non-trivial motion on the uniform skeleton: a full turn, a tilted torso, big limb bends and twists."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)[:, None]
    phase, amp = rng.uniform(0, 2 * np.pi, (22, 3)), rng.uniform(0.2, 1.4, (22, 3))   # radians, up to 80 deg
    rotvec = amp[None] * np.sin(2 * np.pi * t[..., None] * rng.uniform(0.5, 2.0, (22, 3)) + phase)
    rotvec[:, 0] = [0.3, 0.0, 0.1] * np.sin(2 * np.pi * t)           # root tilt, then a full yaw turn on top
    local = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(T, 22, 3, 3)
    yaw = Rotation.from_euler("y", 2 * np.pi * t).as_matrix()
    local[:, 0] = yaw @ local[:, 0]
    local[:, 4] = Rotation.from_euler("x", 2.0 * t).as_matrix()    # knee bends to ~115 degrees
    root = np.concatenate([np.sin(3 * t), 0.9 + 0.05 * np.cos(7 * t), 2 * t], axis=1)
    return sk.fk_hierarchical(local, root).numpy()


def read_back(path):
    """Joint positions (T, 22, 3) as bvhio's own forward kinematics computes them from the file."""
    root = bvhio.readAsHierarchy(str(path))
    container = bvhio.readAsBvh(str(path), loadKeyFrames=False)
    out = np.zeros((container.FrameCount, sk.N_JOINTS, 3))
    for f in range(container.FrameCount):
        root.loadPose(f, recursive=True)
        for joint, _, _ in root.layout():
            out[f, sk.JOINT_NAMES.index(joint.Name)] = np.array(joint.PositionWorld)
    return out, container


def test_bvh_round_trip_procedural(tmp_path):
    joints = bent_motion()
    path = bvh.write_bvh(tmp_path / "bent.bvh", joints)
    back, container = read_back(path)
    assert container.FrameCount == len(joints) and container.FrameTime == pytest.approx(0.05)
    assert np.abs(back - joints).max() < 1e-4
    # and the motion really is non-trivial: the joints move by metres and the knee bends
    assert np.ptp(joints[:, 0, 2]) > 1.5


def test_bvh_round_trip_real_clip(tmp_path, real_clip):
    """Real HumanML3D joints: its branches (hips 69 deg apart) are not the rest pose's, still exact."""
    joints = real_clip["joints"].astype(np.float64)
    back, _ = read_back(bvh.write_bvh(tmp_path / "real.bvh", joints))
    assert np.abs(back - joints).max() < 1e-4


def test_bvh_scale_and_own_fk(tmp_path):
    import torch
    joints = bent_motion(T=10, seed=3)
    assert bvh.fk_error(joints) < 1e-9                      # our FK of the solved rotations, before printing
    assert bvh.to_bvh_text(torch.from_numpy(joints).requires_grad_(True)) == bvh.to_bvh_text(joints)
    back, _ = read_back(bvh.write_bvh(tmp_path / "cm.bvh", joints, scale=100.0))
    assert np.abs(back / 100.0 - joints).max() < 1e-4       # centimetres, same motion


def test_bvh_header_and_rest_offsets():
    joints = bent_motion(T=5)
    text = bvh.to_bvh_text(joints)
    assert text.startswith("HIERARCHY\nROOT pelvis")
    assert text.count("JOINT ") == 21 and text.count("End Site") == 5
    assert "CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation" in text
    offsets, _ = bvh.solve(joints)
    # the generator-style motion is on the uniform skeleton: its offsets are the uniform ones
    np.testing.assert_allclose(offsets, sk.UNIFORM_OFFSETS, atol=1e-9)


def test_bvh_bad_inputs(tmp_path):
    joints = bent_motion(T=4)
    with pytest.raises(ValueError, match=r"\(\.\.\., 22, 3\)"):
        bvh.write_bvh(tmp_path / "x.bvh", joints[:, :21])
    bad = joints.copy()
    bad[2, 5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        bvh.write_bvh(tmp_path / "x.bvh", bad)
    with pytest.raises(ValueError, match=r"\(T, 22, 3\)"):
        bvh.write_bvh(tmp_path / "x.bvh", joints[None])
    with pytest.raises(ValueError, match=r"\.bvh"):
        bvh.write_bvh(tmp_path / "x.txt", joints)
    collapsed = joints.copy()
    collapsed[:, 4] = collapsed[:, 1]
    with pytest.raises(ValueError, match="zero length"):
        bvh.solve(collapsed)
    flat = joints.copy()                                     # spine1 on the hip line: no pelvis frame exists
    hip_axis = flat[:, 1] - flat[:, 0]
    flat[:, 3] = flat[:, 0] + 0.13 * hip_axis / np.linalg.norm(hip_axis, axis=-1, keepdims=True)
    with pytest.raises(ValueError, match="degenerate"):
        bvh.solve(flat)
    assert not (tmp_path / "x.bvh").exists()
