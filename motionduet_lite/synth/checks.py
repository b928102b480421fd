"""Plausibility measures computed from joint positions only: foot skating, ground contact, joint angles.

They work on any (T, 22, 3) clip (ours or a real HumanML3D new_joints file), so the generator's numbers can be
compared with real data. Heights are relative to the clip's floor (HumanML3D puts the lowest joint at y = 0).
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np

from .. import skeleton as sk
from ..features import foot_contacts
from .poses import angle_between

FOOT_JOINTS = sk.FEET_LEFT + sk.FEET_RIGHT            # (7, 10, 8, 11): ankle, toe per side


def foot_skating(joints: np.ndarray, fps: int = 20, thre: float = 0.002, low: float = 0.05,
                 fast: float = 0.025) -> dict:
    """How much the feet slide while they should be planted.

    contact_speed_*: horizontal speed (m/s) of ankles and toes in frames HumanML3D labels as contacts
    (squared displacement < thre) while the joint is near the floor (ankle < 9 cm, toe < 4 cm; a foot held up
    and carried along can pass HumanML3D's speed-only test). skate_ratio: share of toe-frames within `low` m of the floor that move more
    than `fast` m per frame on the ground plane (the usual "foot skating ratio").
    """
    sk.check_joints(joints)
    j = np.asarray(joints, dtype=np.float64)
    j = j - np.array([0.0, j[..., 1].min(), 0.0])
    fl, fr = foot_contacts(j, thre)
    contact = np.concatenate([fl, fr], axis=1).astype(bool)                   # (T-1, 4) in FOOT_JOINTS order
    hvel = np.linalg.norm((j[1:, FOOT_JOINTS] - j[:-1, FOOT_JOINTS])[..., [0, 2]], axis=-1)   # (T-1, 4) m/frame
    heights = j[1:, FOOT_JOINTS][..., 1]
    planted = contact & (heights < np.array([0.09, 0.04, 0.09, 0.04]))     # labelled contact and on the floor
    speed = hvel[planted] * fps
    toes = [1, 3]
    near = j[1:, FOOT_JOINTS][..., 1][:, toes] < low
    skate = near & (hvel[:, toes] > fast)
    return {"contact_speed_mean": float(speed.mean()) if speed.size else 0.0,
            "contact_speed_p95": float(np.percentile(speed, 95)) if speed.size else 0.0,
            "contact_frames": int(planted.sum()),
            "skate_ratio": float(skate.sum() / max(near.sum(), 1))}


def ground_contact(joints: np.ndarray, thre: float = 0.002) -> dict:
    """Penetration and floating, from heights above the clip's floor.

    penetration: how far the lowest joint lies below the level the planted toes stand on (the 5th percentile
    of toe heights in contact frames; 0 when the feet define the floor). float_p05: that level itself above
    the lowest joint (0 when the feet stand on the floor rather than above it).
    """
    sk.check_joints(joints)
    j = np.asarray(joints, dtype=np.float64)
    y = j[..., 1] - j[..., 1].min()
    fl, fr = foot_contacts(j, thre)
    toe_h = np.concatenate([y[1:, 10][fl[:, 1] > 0], y[1:, 11][fr[:, 1] > 0]])
    level = float(np.percentile(toe_h, 5)) if toe_h.size else 0.0
    non_foot = np.setdiff1d(np.arange(sk.N_JOINTS), FOOT_JOINTS)
    return {"penetration": max(0.0, level - float(y.min())),
            "float_p05": level,
            "min_non_foot_height": float(y[:, non_foot].min())}


def joint_angles(joints: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame joint angles in degrees, each (T, 2) for [left, right] unless noted.

    knee_flex / elbow_flex: 0 straight, larger = more bent. knee_forward: > 0 when the knee is in front of the
    hip-ankle line (a knee bending backwards is < 0). foot_knee: the paper's App. C angle between hip - knee and
    foot - ankle (valid in [75, 180]). head_tilt (T,): angle of neck -> head from the chest's up direction.
    trunk_flex (T,): angle of pelvis -> spine3 from vertical.
    """
    j = np.asarray(joints, dtype=np.float64)
    out = {}
    hips, knees, ankles, toes = (1, 2), (4, 5), (7, 8), (10, 11)
    sh, el, wr = (16, 17), (18, 19), (20, 21)
    out["knee_flex"] = np.stack([180 - angle_between(j[:, h] - j[:, k], j[:, a] - j[:, k])
                                 for h, k, a in zip(hips, knees, ankles)], -1)
    out["elbow_flex"] = np.stack([180 - angle_between(j[:, s] - j[:, e], j[:, w] - j[:, e])
                                  for s, e, w in zip(sh, el, wr)], -1)
    fwd = []
    for h, k, a, t in zip(hips, knees, ankles, toes):
        foot = j[:, t] - j[:, a]
        foot[:, 1] = 0
        foot /= np.linalg.norm(foot, axis=-1, keepdims=True) + 1e-9
        fwd.append(((j[:, k] - 0.5 * (j[:, h] + j[:, a])) * foot).sum(-1))
    out["knee_forward"] = np.stack(fwd, -1)
    out["foot_knee"] = np.stack([angle_between(j[:, h] - j[:, k], j[:, t] - j[:, a])
                                 for h, k, a, t in zip(hips, knees, ankles, toes)], -1)
    chest_up = j[:, 12] - j[:, 9]
    out["head_tilt"] = angle_between(j[:, 15] - j[:, 12], chest_up)
    out["trunk_flex"] = angle_between(j[:, 9] - j[:, 0], np.array([0.0, 1.0, 0.0]))
    return out


# Human ranges (degrees) a clean clip must stay inside; anomalies (anomalies.py) are built to leave them.
LIMITS = {"knee_flex": (-1.0, 150.0), "elbow_flex": (-1.0, 155.0), "trunk_flex": (0.0, 130.0),
          "head_tilt": (0.0, 50.0), "knee_forward": (-0.01, 1.0)}


def angle_violations(joints: np.ndarray) -> dict[str, float]:
    """For each LIMITS entry, the share of frames outside the human range (0 everywhere for a clean clip)."""
    ang = joint_angles(joints)
    return {k: float(((ang[k] < lo) | (ang[k] > hi)).any(axis=-1).mean() if ang[k].ndim > 1
                     else ((ang[k] < lo) | (ang[k] > hi)).mean()) for k, (lo, hi) in LIMITS.items()}


def bone_length_error(joints: np.ndarray) -> float:
    """Largest deviation (m) of any bone from the uniform skeleton's length."""
    j = np.asarray(joints, dtype=np.float64)
    lengths = np.linalg.norm(j[:, 1:] - j[:, sk.PARENTS[1:]], axis=-1)
    return float(np.abs(lengths - sk.BONE_LENGTHS[1:]).max())
