"""Hand-made motions for tests and notebooks, on HumanML3D's skeleton, with known geometry.

    joints = procedural_joints("walk", 61, rng)   # walk | run | wave | stand on the uniform skeleton (T, 22, 3)
    joints = swing_motion(T=40, speed=0.02)       # the render body's rest pose, limbs swinging (T, 22, 3)
    root = write_demo_dataset(folder, n=4)        # a tiny HumanML3D-layout folder of swing motions

procedural_joints is the stand-in motion of notebooks 05-07 when no generated data set is there; swing_motion
keeps every bone's length exactly (rotations about each limb's root joint), so skinning and the cleaning rules
can be checked on motions whose geometry is known (notebook 02, tests of render/ and clean/).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import skeleton as sk
from ..io import atomic_write_text, save_json, save_npy
from ..render.body import rest_joints
from ..rotations import rot_x, rot_y, rot_z
from ..skeleton import rest_pose

PROCEDURAL_ACTIONS = {  # label -> (captions, forward speed m/frame, leg swing rad, arm swing rad, wave)
    "walk": (["a person walks forward", "someone walks straight ahead"], 0.06, 0.45, 0.35, False),
    "run": (["a person runs forward quickly", "someone jogs ahead"], 0.14, 0.85, 0.7, False),
    "wave": (["a person waves with the right hand", "someone stands and waves"], 0.0, 0.0, 0.05, True),
    "stand": (["a person stands still", "someone stays in place"], 0.0, 0.0, 0.03, False),
}
LEGS = {"right": (2, 5, 8, 11), "left": (1, 4, 7, 10)}
ARMS = {"right": (17, 19, 21), "left": (16, 18, 20)}


def _swing(joints: np.ndarray, chain: tuple, R: np.ndarray) -> None:
    """Rotate the joints of a chain below its first joint by R (T, 3, 3), in place. joints: (T, 22, 3)."""
    pivot = joints[:, chain[0]:chain[0] + 1]                                      # (T, 1, 3)
    idx = list(chain[1:])
    joints[:, idx] = np.einsum("tij,tnj->tni", R, joints[:, idx] - pivot) + pivot


def procedural_joints(action: str, n_frames: int, rng: np.random.Generator) -> np.ndarray:
    """A simple action on the uniform skeleton: (T, 22, 3) metres, y up, walking along +z."""
    _, speed, leg, arm, wave = PROCEDURAL_ACTIONS[action]
    speed, leg, arm = (x * rng.uniform(0.8, 1.2) for x in (speed, leg, arm))
    t = np.arange(n_frames, dtype=np.float64)
    freq = (0.16 if action == "run" else 0.1) * rng.uniform(0.9, 1.1)
    phase = 2 * np.pi * freq * t + rng.uniform(0, 2 * np.pi)
    joints = np.repeat(rest_pose()[None], n_frames, axis=0)                       # (T, 22, 3)
    for side, sign in (("right", 1.0), ("left", -1.0)):
        _swing(joints, LEGS[side], rot_x(sign * leg * np.sin(phase)))
        _swing(joints, ARMS[side], rot_x(-sign * arm * np.sin(phase)))
    if wave:                                                                      # right arm up, forearm waves
        _swing(joints, ARMS["right"], rot_z(np.full(n_frames, 2.6)))
        _swing(joints, ARMS["right"][1:], rot_z(0.5 * np.sin(2 * np.pi * 0.15 * t)))
    joints[:, :, 1] += 0.02 * (leg > 0) * np.abs(np.sin(phase))[:, None]          # a little bounce
    yaw = rng.uniform(-0.01, 0.01) * t                                            # a gentle turn, rad
    root = joints[:, :1].copy()
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    rel = joints - root
    joints[..., 0], joints[..., 2] = c * rel[..., 0] + s * rel[..., 2], -s * rel[..., 0] + c * rel[..., 2]
    joints[..., 0] += root[..., 0]
    joints[..., 2] += root[..., 2]
    step = speed * np.stack([np.sin(yaw), np.cos(yaw)], -1)                        # travel along the heading
    joints[:, :, [0, 2]] += np.cumsum(step, axis=0)[:, None]
    return joints.astype(np.float32)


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
