"""The HumanML3D 22-joint skeleton: topology, the uniform bone lengths, forward and inverse kinematics.

Conventions follow HumanML3D (docs/paper_notes.md#representation): Y up, the body faces +Z, the subject's left is +X.
Quaternions are (w, x, y, z). Walkthrough: notebooks/01_motion_data.ipynb

HumanML3D's kinematics has one quirk worth knowing: every kinematic chain restarts from the root rotation, so
the first bone of an arm chain (spine3 -> collar) is rotated relative to the pelvis, not to the spine. The local
rotations stored in the 263 features follow that convention; `forward_kinematics` / `inverse_kinematics` here
reproduce it exactly. For authoring poses the usual parent-child hierarchy is nicer: `fk_hierarchical`.
"""
from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d
from torch import Tensor

from .quaternion import qbetween, qinv, qmul, qrot

N_JOINTS = 22
JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
)
# right leg, left leg, spine + head, right arm, left arm
KINEMATIC_CHAIN = ((0, 2, 5, 8, 11), (0, 1, 4, 7, 10), (0, 3, 6, 9, 12, 15), (9, 14, 17, 19, 21), (9, 13, 16, 18, 20))
RAW_OFFSETS = np.array([
    [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0],
    [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0],
    [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0]], dtype=np.float64)   # rest directions of each bone


def _parents() -> np.ndarray:
    p = -np.ones(N_JOINTS, dtype=np.int64)
    for chain in KINEMATIC_CHAIN:
        for a, b in zip(chain[:-1], chain[1:]):
            p[b] = a
    return p


PARENTS = _parents()
# Bone lengths (metres) of the uniform HumanML3D skeleton, joint i's bone = (PARENTS[i] -> i). Measured from the
# real clip 012314 in HumanML3D's new_joints (constant over its 170 frames to 5e-7).
BONE_LENGTHS = np.array([
    0.0, 0.103074, 0.1098835, 0.1315683, 0.3936233, 0.3901882, 0.1431903, 0.4324335, 0.4256438, 0.0573647,
    0.1433816, 0.1494191, 0.2193602, 0.1374869, 0.143383, 0.1030391, 0.1316141, 0.1229842, 0.2568398,
    0.263092, 0.2660116, 0.2698759])
UNIFORM_OFFSETS = RAW_OFFSETS * BONE_LENGTHS[:, None]
FACE_JOINTS = (2, 1, 17, 16)     # r_hip, l_hip, r_shoulder, l_shoulder: `across` = (r_hip - l_hip) + (r_sh - l_sh)
FEET_LEFT = (7, 10)
FEET_RIGHT = (8, 11)
LEFT_JOINTS = (1, 4, 7, 10, 13, 16, 18, 20)
RIGHT_JOINTS = (2, 5, 8, 11, 14, 17, 19, 21)
# A standing height for the uniform skeleton's rest pose: pelvis above the lowest joint.
REST_PELVIS_HEIGHT = float(-(UNIFORM_OFFSETS[[2, 5, 8]].sum(0)[1]))


def _t(x, dtype=torch.float64) -> Tensor:
    return x.to(dtype) if isinstance(x, Tensor) else torch.as_tensor(np.asarray(x), dtype=dtype)


def check_joints(joints, name: str = "joints") -> None:
    """Raise a clear error unless `joints` is a finite (..., 22, 3) array."""
    shape = tuple(joints.shape)
    if len(shape) < 2 or shape[-2:] != (N_JOINTS, 3):
        raise ValueError(f"{name}: expected shape (..., {N_JOINTS}, 3) (frames x joints x xyz), got {shape}")
    bad = ~torch.isfinite(joints).all() if isinstance(joints, Tensor) else not np.isfinite(joints).all()
    if bad:
        raise ValueError(f"{name}: contains NaN or infinite values")


def offsets_from_joints(joints: np.ndarray) -> np.ndarray:
    """Per-joint offsets RAW_OFFSETS * measured bone length, from one pose (22, 3) (HumanML3D get_offsets_joints)."""
    lengths = np.linalg.norm(joints[1:] - joints[PARENTS[1:]], axis=-1)
    return RAW_OFFSETS * np.concatenate([[0.0], lengths])[:, None]


def forward_kinematics(quat, root_pos, offsets=UNIFORM_OFFSETS) -> Tensor:
    """Joint positions from HumanML3D local rotations (chains restart from the root rotation).

    quat: (..., 22, 4) local rotations (quat[..., 0, :] is the root's); root_pos: (..., 3); offsets: (22, 3)
    or (..., 22, 3). Returns (..., 22, 3) as float64 torch.
    """
    quat, root_pos, offsets = _t(quat), _t(root_pos), _t(offsets)
    offsets = offsets.expand(*quat.shape[:-2], N_JOINTS, 3)
    joints = [None] * N_JOINTS
    joints[0] = root_pos
    for chain in KINEMATIC_CHAIN:
        R = quat[..., 0, :]
        for i in range(1, len(chain)):
            R = qmul(R, quat[..., chain[i], :])
            joints[chain[i]] = qrot(R, offsets[..., chain[i], :]) + joints[chain[i - 1]]
    return torch.stack(joints, dim=-2)


def root_rotation(joints, smooth_forward: bool = False, ik_order: bool = False) -> Tensor:
    """Per-frame rotation taking the body's forward direction to +Z (a rotation about Y). (T, 22, 3) -> (T, 4).

    forward = normalize(cross(up, across)), across = (r_hip - l_hip) + (r_shoulder - l_shoulder); HumanML3D
    smooths forward with a Gaussian of sigma 20 frames when computing the 263 features.

    ik_order: HumanML3D's IK unpacks the same four face joints in another order (`l_hip, r_hip, sdr_r, sdr_l`),
    so inside IK the hip term is reversed: across = (l_hip - r_hip) + (r_shoulder - l_shoulder), which leaves
    mostly the shoulders. The real clip's features were made that way (its root yaw matches this reading and
    not the consistent one; tests/test_features.py), so `inverse_kinematics` reproduces it to stay compatible.
    """
    j = _t(joints)
    r_hip, l_hip, r_sh, l_sh = FACE_JOINTS
    hips = j[:, l_hip] - j[:, r_hip] if ik_order else j[:, r_hip] - j[:, l_hip]
    across = hips + (j[:, r_sh] - j[:, l_sh])
    across = across / across.norm(dim=-1, keepdim=True)
    forward = torch.linalg.cross(torch.tensor([[0.0, 1.0, 0.0]], dtype=j.dtype).expand_as(across), across, dim=-1)
    if smooth_forward:
        forward = torch.from_numpy(gaussian_filter1d(forward.numpy(), 20, axis=0, mode="nearest"))
    forward = forward / forward.norm(dim=-1, keepdim=True)
    target = torch.tensor([[0.0, 0.0, 1.0]], dtype=j.dtype).expand_as(forward)
    return qbetween(forward, target)


def inverse_kinematics(joints, smooth_forward: bool = False) -> Tensor:
    """Local rotations (HumanML3D convention) whose FK reproduces the bone directions of `joints`.

    joints: (T, 22, 3). Returns (T, 22, 4) float64. The root rotation of frame 0 is set to identity, as in
    HumanML3D (clips are pre-rotated to face +Z at frame 0); the root yaw uses HumanML3D's IK face-joint order
    (see `root_rotation`). Twist about each bone is the minimal one (qbetween).
    """
    j = _t(joints)
    check_joints(j)
    T = j.shape[0]
    root_quat = root_rotation(j, smooth_forward, ik_order=True).clone()
    root_quat[0] = torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=j.dtype)
    quat = torch.zeros(T, N_JOINTS, 4, dtype=j.dtype)
    quat[..., 0] = 1.0
    quat[:, 0] = root_quat
    raw = torch.from_numpy(RAW_OFFSETS)
    for chain in KINEMATIC_CHAIN:
        R = root_quat
        for a, b in zip(chain[:-1], chain[1:]):
            u = raw[b].expand(T, 3)
            v = j[:, b] - j[:, a]
            v = v / v.norm(dim=-1, keepdim=True)
            R_loc = qmul(qinv(R), qbetween(u, v))
            quat[:, b] = R_loc
            R = qmul(R, R_loc)
    return quat


def uniform_skeleton(joints: np.ndarray, target_offsets: np.ndarray = UNIFORM_OFFSETS) -> np.ndarray:
    """Retarget a joint sequence (T, 22, 3) to the uniform skeleton: same bone directions, uniform lengths.

    HumanML3D scales the root trajectory by the ratio of leg lengths (knee + shin of the right leg).
    """
    src = offsets_from_joints(joints[0])
    scale = (np.abs(target_offsets[5]).max() + np.abs(target_offsets[8]).max()) / (np.abs(src[5]).max() + np.abs(src[8]).max())
    quat = inverse_kinematics(joints)
    return forward_kinematics(quat, joints[:, 0] * scale, target_offsets).numpy()


def fk_hierarchical(local_rot, root_pos, offsets=UNIFORM_OFFSETS) -> Tensor:
    """Ordinary parent-child FK: each joint's rotation composes with its parent's (convenient for authoring).

    local_rot: (..., 22, 3, 3) rotation of bone (parent -> child) frames, index 0 = root orientation.
    Joint i's position = pos[parent] + R_world[parent] @ offsets[i]. Returns (..., 22, 3).
    """
    local_rot, root_pos, offsets = _t(local_rot), _t(root_pos), _t(offsets)
    world = [None] * N_JOINTS
    pos = [None] * N_JOINTS
    world[0], pos[0] = local_rot[..., 0, :, :], root_pos
    for i in range(1, N_JOINTS):
        p = int(PARENTS[i])
        pos[i] = pos[p] + (world[p] @ offsets[i].unsqueeze(-1)).squeeze(-1)
        world[i] = world[p] @ local_rot[..., i, :, :]
    return torch.stack(pos, dim=-2)


def mirror_joints(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's mirror: negate X and swap left/right joints. (..., 22, 3) -> (..., 22, 3)."""
    out = joints.copy()
    out[..., 0] *= -1
    out[..., LEFT_JOINTS + RIGHT_JOINTS, :] = out[..., RIGHT_JOINTS + LEFT_JOINTS, :]
    return out


def rest_pose(root_height: float | None = None) -> np.ndarray:
    """The uniform skeleton standing in its rest pose (arms down, feet forward), (22, 3)."""
    quat = np.zeros((N_JOINTS, 4))
    quat[:, 0] = 1.0
    root = np.array([0.0, REST_PELVIS_HEIGHT if root_height is None else root_height, 0.0])
    return forward_kinematics(quat, root).numpy()
