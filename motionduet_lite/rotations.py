"""Rotation matrices about the axes and about any axis, in numpy, for every module that poses a skeleton.

    R = rot_y(yaw)                 # yaw (...,) -> (..., 3, 3), about the vertical Y axis
    R = rodrigues(axis, angle)     # unit axes (..., 3), angles (...,) -> (..., 3, 3)

Right-handed, applied to column vectors (R @ v), angles in radians: with HumanML3D's axes (Y up, the body facing
+Z, its left +X) rot_x pitches a limb forward or back, rot_y turns the body, rot_z rolls it sideways. Quaternions
and the 6D form are in quaternion.py (torch). Used by synth/poses.py (the generator), teach/motions.py (the
hand-made motions of the tests and notebooks).
"""
from __future__ import annotations

import numpy as np


def unit(v) -> np.ndarray:
    """v / |v| along the last axis (float64)."""
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rot_x(a) -> np.ndarray:
    """Rotations about X by angles a (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a) -> np.ndarray:
    """Rotations about the vertical Y axis (yaw) by angles a (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a) -> np.ndarray:
    """Rotations about Z by angles a (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rodrigues(axis: np.ndarray, angle) -> np.ndarray:
    """Rotations about unit axes (..., 3) by angles (...,) -> (..., 3, 3) (Rodrigues' formula)."""
    axis = unit(axis)
    angle = np.asarray(angle, dtype=np.float64)[..., None, None]
    K = np.zeros(axis.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = axis[..., 2], -axis[..., 1], axis[..., 0]
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)
