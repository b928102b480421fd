"""HumanML3D's 263-dim motion features: joints -> features, features -> joints, and normalisation.

Per frame (the sequence loses one frame, T joints -> T-1 feature rows):

    [0]        root angular velocity about Y (half-angle increments, as HumanML3D stores them)
    [1:3]      root linear velocity on XZ, in the root's own frame
    [3]        root height
    [4:67]     21 joints' positions relative to the root on XZ, rotated to face +Z ("ric")
    [67:193]   21 joints' local rotations, continuous 6D
    [193:259]  22 joints' velocities in the root frame
    [259:263]  foot contacts (left ankle, left toe, right ankle, right toe)

`joints_to_features` follows HumanML3D's `process_file` step by step (uniform skeleton, floor, centre, face
+Z, IK, velocities, contacts); `features_to_joints` is its `recover_from_ric`. Format facts:
docs/paper_notes.md#representation. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from . import skeleton as sk
from .quaternion import qinv, qmul, qrot, quat_to_cont6d

N_FEATURES = 263
FEATURE_GROUPS: dict[str, slice] = {
    "root_rot_vel": slice(0, 1),
    "root_lin_vel": slice(1, 3),
    "root_height": slice(3, 4),
    "ric": slice(4, 67),
    "rot6d": slice(67, 193),
    "local_vel": slice(193, 259),
    "foot_contact": slice(259, 263),
}


def check_features(feats, name: str = "features") -> None:
    shape = tuple(feats.shape)
    if len(shape) < 2 or shape[-1] != N_FEATURES:
        raise ValueError(f"{name}: expected shape (..., T, {N_FEATURES}) (frames x HumanML3D features), got {shape}")
    finite = torch.isfinite(feats).all() if isinstance(feats, Tensor) else np.isfinite(feats).all()
    if not finite:
        raise ValueError(f"{name}: contains NaN or infinite values")


def canonicalize(joints: np.ndarray, uniform: bool = True) -> np.ndarray:
    """HumanML3D's pre-processing: uniform skeleton, on the floor, first root at the XZ origin, facing +Z.

    joints: (T, 22, 3) -> (T, 22, 3) float64.
    """
    sk.check_joints(joints)
    pos = np.asarray(joints, dtype=np.float64)
    if uniform:
        pos = sk.uniform_skeleton(pos)
    pos = pos.copy()
    pos[..., 1] -= pos.min(axis=(0, 1))[1]                      # put on the floor
    pos -= pos[0, 0] * np.array([1.0, 0.0, 1.0])                 # first-frame root at XZ origin
    q0 = sk.root_rotation(pos[:1])                                # first frame faces +Z
    return qrot(q0.expand(*pos.shape[:-1], 4), torch.from_numpy(pos)).numpy()


def foot_contacts(pos: np.ndarray, thre: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """1 where a foot joint moves less than sqrt(thre) between frames. (T, 22, 3) -> 2 x (T-1, 2)."""
    d = ((pos[1:] - pos[:-1]) ** 2).sum(-1)
    return (d[:, sk.FEET_LEFT] < thre).astype(np.float64), (d[:, sk.FEET_RIGHT] < thre).astype(np.float64)


def joints_to_features(joints: np.ndarray, feet_thre: float = 0.002, uniform: bool = True) -> np.ndarray:
    """Joint positions (T, 22, 3) -> HumanML3D features (T-1, 263), float32.

    With uniform=False the retargeting step is skipped (use it when joints are already on the uniform skeleton,
    as everything the generator makes is).
    """
    if len(joints) < 2:
        raise ValueError(f"joints: need at least 2 frames to compute velocities, got {len(joints)}")
    pos = canonicalize(joints, uniform)
    feet_l, feet_r = foot_contacts(pos, feet_thre)
    P = torch.from_numpy(pos)
    quat = sk.inverse_kinematics(P, smooth_forward=True)       # (T, 22, 4)
    r_rot = quat[:, 0]                                           # (T, 4) root yaw, identity at frame 0
    cont6d = quat_to_cont6d(quat)                                # (T, 22, 6)
    velocity = qrot(r_rot[1:], P[1:, 0] - P[:-1, 0])             # (T-1, 3) root velocity in the root frame
    r_velocity = qmul(r_rot[1:], qinv(r_rot[:-1]))               # (T-1, 4) yaw increment
    # ric: joints relative to the root on XZ, then rotated into the root's facing frame
    local = P.clone()
    local[..., 0] -= P[:, 0:1, 0]
    local[..., 2] -= P[:, 0:1, 2]
    local = qrot(r_rot[:, None].expand(-1, sk.N_JOINTS, 4), local)
    local_vel = qrot(r_rot[:-1, None].expand(-1, sk.N_JOINTS, 4), P[1:] - P[:-1])   # (T-1, 22, 3)
    root = torch.cat([torch.arcsin(r_velocity[:, 2:3]), velocity[:, [0, 2]], local[:-1, 0, 1:2]], dim=-1)
    T1 = len(pos) - 1
    data = torch.cat([root,
                      local[:-1, 1:].reshape(T1, -1),
                      cont6d[:-1, 1:].reshape(T1, -1),
                      local_vel.reshape(T1, -1),
                      torch.from_numpy(feet_l), torch.from_numpy(feet_r)], dim=-1)
    return data.numpy().astype(np.float32)


def _root_rot_pos(data: Tensor) -> tuple[Tensor, Tensor]:
    """Integrate root yaw velocity and XZ velocity. data: (..., T, 263) -> quat (..., T, 4), pos (..., T, 3)."""
    ang = torch.zeros_like(data[..., 0])
    ang[..., 1:] = data[..., :-1, 0]
    ang = torch.cumsum(ang, dim=-1)
    zeros = torch.zeros_like(ang)
    r_quat = torch.stack([torch.cos(ang), zeros, torch.sin(ang), zeros], dim=-1)
    r_pos = torch.zeros(*data.shape[:-1], 3, dtype=data.dtype, device=data.device)
    r_pos[..., 1:, 0] = data[..., :-1, 1]
    r_pos[..., 1:, 2] = data[..., :-1, 2]
    r_pos = torch.cumsum(qrot(qinv(r_quat), r_pos), dim=-2)
    r_pos[..., 1] = data[..., 3]
    return r_quat, r_pos


def features_to_joints(feats, check: bool = True):
    """HumanML3D features (..., T, 263) -> joint positions (..., T, 22, 3) (HumanML3D's recover_from_ric).

    Accepts numpy (returns numpy) or torch (returns torch, differentiable, on the input's device and dtype).
    """
    if check:
        check_features(feats)
    is_np = not isinstance(feats, Tensor)
    data = torch.from_numpy(np.asarray(feats)) if is_np else feats
    r_quat, r_pos = _root_rot_pos(data)
    ric = data[..., 4:67].reshape(*data.shape[:-1], sk.N_JOINTS - 1, 3)
    ric = qrot(qinv(r_quat[..., None, :]).expand(*ric.shape[:-1], 4), ric)
    ric = ric + torch.stack([r_pos[..., 0], torch.zeros_like(r_pos[..., 0]), r_pos[..., 2]], -1)[..., None, :]
    joints = torch.cat([r_pos[..., None, :], ric], dim=-2)
    return joints.numpy() if is_np else joints


def mean_std(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and HumanML3D's group-averaged Std over a list of (T, 263) arrays. Returns two (263,) float32."""
    if not arrays:
        raise ValueError("mean_std: got no motions; expected a non-empty list of (T, 263) arrays")
    data = np.concatenate([np.asarray(a, dtype=np.float64) for a in arrays], axis=0)
    check_features(data, "mean_std input")
    mean, std = data.mean(0), data.std(0)
    for sl in FEATURE_GROUPS.values():
        std[sl] = std[sl].mean()
    if (std <= 0).any():
        raise ValueError("mean_std: a feature group has zero variance; the dataset is too small or degenerate")
    return mean.astype(np.float32), std.astype(np.float32)


def normalize(feats, mean, std):
    return (feats - mean) / std


def denormalize(feats, mean, std):
    return feats * std + mean
