"""Hand-made motions for tests and notebooks: the rest skeleton plus sinusoidal limb swings and a walk.

    joints = swing_motion(T=40)        # (T, 22, 3), uniform-skeleton bone lengths, feet on the floor

Bones keep their lengths exactly (rotations about each limb's root joint), so skinning and the cleaning
rules can be checked on motions with known geometry. Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import numpy as np

from .. import skeleton as sk
from .body import rest_joints


def rot_x(angle: np.ndarray) -> np.ndarray:
    """Rotations about X (pitch: a limb swinging forward/back). angle (...,) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(angle: np.ndarray) -> np.ndarray:
    """Rotations about the vertical Y axis (yaw). angle (...,) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _subtree(j: int) -> list[int]:
    out = [j]
    for k in range(sk.N_JOINTS):
        if sk.PARENTS[k] in out and k not in out:
            out.append(k)
    return out


def rotate_subtree(joints: np.ndarray, pivot: int, R: np.ndarray, include_pivot: bool = False) -> np.ndarray:
    """Rotate every joint below `pivot` about it, per frame. joints (T, 22, 3), R (T, 3, 3)."""
    out = joints.copy()
    kids = _subtree(pivot)[0 if include_pivot else 1:]
    out[:, kids] = joints[:, pivot, None] + np.einsum("tab,tkb->tka", R, joints[:, kids] - joints[:, pivot, None])
    return out


def swing_motion(T: int = 40, amplitude: float = 0.6, speed: float = 0.0, turn: float = 0.0,
                 seed: int = 0) -> np.ndarray:
    """Arms and legs swinging in opposition (a walk in place, or forward with `speed` m/frame), turning by
    `turn` radians over the clip. Returns (T, 22, 3)."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)
    phase = 2 * np.pi * t / 20.0 + rng.uniform(0, 2 * np.pi)
    a = amplitude * np.sin(phase)
    j = np.repeat(rest_joints()[None], T, axis=0)
    j = rotate_subtree(j, 16, rot_x(a))                       # left arm swings with the right leg
    j = rotate_subtree(j, 17, rot_x(-a))
    j = rotate_subtree(j, 18, rot_x(-0.4 - 0.3 * np.abs(a)))  # elbows bent forward
    j = rotate_subtree(j, 19, rot_x(-0.4 - 0.3 * np.abs(a)))
    j = rotate_subtree(j, 1, rot_x(-a))
    j = rotate_subtree(j, 2, rot_x(a))
    j = rotate_subtree(j, 4, rot_x(0.5 * np.maximum(a, 0)))   # knees bend backwards (shin goes back)
    j = rotate_subtree(j, 5, rot_x(0.5 * np.maximum(-a, 0)))
    yaw = turn * t / max(T - 1, 1)
    j = rotate_subtree(j, 0, rot_y(yaw), include_pivot=True)
    heading = np.stack([np.sin(yaw), np.zeros(T), np.cos(yaw)], -1)
    j += np.cumsum(speed * heading, axis=0)[:, None]
    j[..., 1] -= j[..., 1].min()
    return j


DEMO_TAGS = (None, {"type": "skinning_error", "params": {"kind": "swap", "limb": "arm", "side": "left"}},
             {"type": "skinning_error", "params": {"kind": "invert", "limb": "leg", "side": "right"}},
             {"type": "skinning_error", "params": {"kind": "collapse", "limb": "arm", "side": "right"}})


def write_demo_dataset(root, n: int = 4, T: int = 40, tags=DEMO_TAGS):
    """A tiny HumanML3D-layout folder (new_joints/, all.txt, train.txt, metadata.json) of swing motions.

    Clip i gets tags[i % len(tags)] as its anomaly; for tests and for notebooks run without the generator.
    """
    from pathlib import Path

    from ..io import atomic_write_text, save_json, save_npy
    root = Path(root)
    ids = [f"{i:06d}" for i in range(n)]
    clips = {}
    for i, cid in enumerate(ids):
        save_npy(root / "new_joints" / f"{cid}.npy",
                 swing_motion(T, speed=0.015 * (i % 3), turn=0.4 * i, seed=i).astype(np.float32))
        clips[cid] = {"n_frames": T, "mirror_of": None, "anomaly": tags[i % len(tags)]}
    atomic_write_text(root / "all.txt", "".join(f"{c}\n" for c in ids))
    atomic_write_text(root / "train.txt", "".join(f"{c}\n" for c in ids))
    save_json(root / "metadata.json", {"version": 1, "config": {"demo": True}, "clips": clips})
    return root
