"""Tiny synthetic clips for tests and notebook 04: coloured blobs moving along known paths.

    videos, motion, actions = toy_clips(n, num_frames=8, size=32)
      videos  (N, 4, F, H, W, 3) uint8   four "cameras": the scene seen rotated by 0/90/180/270 degrees
      motion  (N, F, 6) float32          per frame: distance from centre, speed, size, and their rates
      actions list[str]                  the path family: circle | line | zigzag | pulse

Stands in for renders + HumanML3D features where neither exists yet; the same code paths consume it.
"""
from __future__ import annotations

import numpy as np

BLOB_PATHS = ("circle", "line", "zigzag", "pulse")


def _path(action: str, t: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Centre (F, 2) in [-1, 1] and radius (F,) for one path family."""
    a, ph = rng.uniform(0.3, 0.6), rng.uniform(0, 2 * np.pi)
    speed = rng.uniform(0.7, 1.5)
    r = np.full_like(t, rng.uniform(0.18, 0.26))
    if action == "circle":
        xy = a * np.stack([np.cos(2 * np.pi * speed * t + ph), np.sin(2 * np.pi * speed * t + ph)], 1)
    elif action == "line":
        d = rng.normal(size=2)
        d /= np.linalg.norm(d)
        xy = np.outer(1.2 * a * (2 * t - 1) * speed / 1.5, d)
    elif action == "zigzag":
        xy = np.stack([a * (2 * t - 1), 0.4 * a * np.sign(np.sin(2 * np.pi * 2 * speed * t + ph))], 1)
    else:  # pulse: stays put, breathes
        xy = np.tile(rng.uniform(-0.3, 0.3, size=2), (len(t), 1))
        r = 0.22 + 0.1 * np.sin(2 * np.pi * speed * t + ph)
    return xy, r


def toy_clips(n: int, num_frames: int = 8, size: int = 32, seed: int = 0):
    """n clips of blobs, four views each: (videos (N, 4, F, H, W, 3) uint8, motion (N, F, 6), path names)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, num_frames)
    yy, xx = np.mgrid[0:size, 0:size]
    grid = np.stack([xx, yy], -1) / (size - 1) * 2 - 1                       # (H, W, 2) in [-1, 1]
    videos = np.zeros((n, 4, num_frames, size, size, 3), np.uint8)
    motion = np.zeros((n, num_frames, 6), np.float32)
    actions = []
    for i in range(n):
        action = BLOB_PATHS[i % len(BLOB_PATHS)]
        xy, r = _path(action, t, rng)
        colour = rng.uniform(80, 255, size=3)
        background = rng.uniform(0, 40, size=3)
        for f in range(num_frames):
            inside = (((grid - xy[f]) ** 2).sum(-1) < r[f] ** 2)[..., None]   # (H, W, 1)
            frame = np.where(inside, colour, background).astype(np.uint8)
            for v in range(4):                                               # four cameras around the scene
                videos[i, v, f] = np.rot90(frame, k=v)
        # Targets a camera turn cannot change (like HumanML3D's body-frame features): distance from the
        # centre, speed, size, and their rates of change.
        dist = np.linalg.norm(xy, axis=1)
        speed = np.linalg.norm(np.gradient(xy, t, axis=0), axis=1) / 4
        feats = np.stack([dist, speed, r * 4], 1)
        motion[i] = np.concatenate([feats, np.gradient(feats, t, axis=0) / 4], 1)
        actions.append(action)
    return videos, motion, actions
