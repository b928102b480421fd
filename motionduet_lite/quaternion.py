"""Quaternions (w, x, y, z) and the continuous 6D rotation representation, batched, in torch.

HumanML3D stores joint rotations as quaternions internally and as "cont6d" (the first two columns of the
rotation matrix) in its 263 features. Matrix conversions come from kornia; the few operations kornia does not
offer with HumanML3D's exact conventions (qbetween, cont6d) are written here.
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np
import torch
from kornia.geometry.conversions import quaternion_to_rotation_matrix, rotation_matrix_to_quaternion
from torch import Tensor


def qnormalize(q: Tensor) -> Tensor:
    return q / q.norm(dim=-1, keepdim=True)


def qmul(q: Tensor, r: Tensor) -> Tensor:
    """Hamilton product q * r. q, r: (..., 4)."""
    w1, x1, y1, z1 = q.unbind(-1)
    w2, x2, y2, z2 = r.unbind(-1)
    return torch.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], dim=-1)


def qinv(q: Tensor) -> Tensor:
    """Inverse of a unit quaternion (its conjugate)."""
    return q * q.new_tensor([1.0, -1.0, -1.0, -1.0])


def qrot(q: Tensor, v: Tensor) -> Tensor:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4), broadcasting leading dims."""
    qvec = q[..., 1:]
    uv = torch.linalg.cross(qvec.expand_as(v), v, dim=-1)
    uuv = torch.linalg.cross(qvec.expand_as(v), uv, dim=-1)
    return v + 2 * (q[..., :1] * uv + uuv)


def qbetween(v0: Tensor, v1: Tensor) -> Tensor:
    """The shortest-arc rotation taking direction v0 to direction v1 (HumanML3D's qbetween). (..., 3) -> (..., 4)."""
    v = torch.linalg.cross(v0, v1, dim=-1)
    w = torch.sqrt((v0 ** 2).sum(-1, keepdim=True) * (v1 ** 2).sum(-1, keepdim=True)) + (v0 * v1).sum(-1, keepdim=True)
    return qnormalize(torch.cat([w, v], dim=-1))


def qfix(q: Tensor) -> Tensor:
    """Flip signs along time so consecutive quaternions stay in one hemisphere. q: (T, ..., 4)."""
    out = q.clone()
    dots = (q[1:] * q[:-1]).sum(-1)
    flip = (torch.cumsum((dots < 0).to(torch.int64), dim=0) % 2).bool()
    out[1:][flip] *= -1
    return out


def quat_from_axis_angle(axis: Tensor, angle: Tensor) -> Tensor:
    """Unit quaternion for a rotation of `angle` radians (...,) about `axis` (..., 3)."""
    axis = axis / axis.norm(dim=-1, keepdim=True)
    half = angle[..., None] / 2
    return torch.cat([torch.cos(half), torch.sin(half) * axis], dim=-1)


def quat_to_matrix(q: Tensor) -> Tensor:
    """(..., 4) -> (..., 3, 3)."""
    shape = q.shape[:-1]
    return quaternion_to_rotation_matrix(q.reshape(-1, 4)).reshape(*shape, 3, 3)


def matrix_to_quat(m: Tensor) -> Tensor:
    """(..., 3, 3) -> (..., 4), w >= 0."""
    shape = m.shape[:-2]
    q = rotation_matrix_to_quaternion(m.reshape(-1, 3, 3).contiguous(), eps=1e-12).reshape(*shape, 4)
    return torch.where(q[..., :1] < 0, -q, q)


def quat_to_cont6d(q: Tensor) -> Tensor:
    """HumanML3D's continuous 6D: the first two columns of the rotation matrix, [col0; col1]. (..., 4) -> (..., 6)."""
    m = quat_to_matrix(q)
    return torch.cat([m[..., :, 0], m[..., :, 1]], dim=-1)


def cont6d_to_matrix(c: Tensor) -> Tensor:
    """Gram-Schmidt back to a rotation matrix whose first two columns span the 6D input. (..., 6) -> (..., 3, 3)."""
    x = c[..., 0:3] / c[..., 0:3].norm(dim=-1, keepdim=True)
    z = torch.linalg.cross(x, c[..., 3:6], dim=-1)
    z = z / z.norm(dim=-1, keepdim=True)
    y = torch.linalg.cross(z, x, dim=-1)
    return torch.stack([x, y, z], dim=-1)


def cont6d_to_quat(c: Tensor) -> Tensor:
    return matrix_to_quat(cont6d_to_matrix(c))


def swing_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation matrices (..., 3, 3) taking directions a onto directions b (..., 3) (Rodrigues), numpy.

    The matrix form of `qbetween`, used where whole bone frames are composed (skinning, BVH export). When b = -a
    it returns a half turn about an axis perpendicular to a.
    """
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-12)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-12)
    v = np.cross(a, b)
    c = (a * b).sum(-1)
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    R = np.eye(3) + K + (K @ K) / np.maximum(1 + c, 1e-8)[..., None, None]
    anti = c < -1 + 1e-8
    if anti.any():
        alt = np.cross(a[anti], np.array([1.0, 0.0, 0.0]))
        small = np.linalg.norm(alt, axis=-1) < 1e-6
        alt[small] = np.cross(a[anti][small], np.array([0.0, 1.0, 0.0]))
        axis = alt / np.linalg.norm(alt, axis=-1, keepdims=True)
        R[anti] = 2 * axis[..., :, None] * axis[..., None, :] - np.eye(3)
    return R
