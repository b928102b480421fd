"""Skinned multi-view videos of HumanML3D motions (paper App. "HumanML3D Visualization").

    body.py       trimesh body in an A-pose around the 22-joint skeleton, coloured by side and facing
    skinning.py   linear-blend skinning weights and transforms; the "skinning error" anomalies
    cameras.py    the east / south / west / north cameras and projection through them
    appearance.py per-clip appearances drawn from seeded ranges (render.appearance="varied"), the held-out set
    renderer.py   headless pyvista (EGL) renderer, one plotter reused for every frame
    job.py        `motionduet-lite render`: all clips x 4 views, sharded, resumable, with a manifest

Output: <stage_dir(profile, "renders")>/videos/<ID>.npy, uint8 (4, F, H, W, 3), views east, south, west, north;
manifest.json {"config", "clips": {ID: {"sha256", "frames", "shape"}}}; with render.held_out, the test clips
again under the held-out appearances in <renders>/held_out/ (the same layout).
Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import load_npy

VIEWS = ("east", "south", "west", "north")


def load_video(root: str | Path, clip_id: str) -> np.ndarray:
    """One rendered clip, uint8 (4, F, H, W, 3) in view order east, south, west, north.

    root: a render folder (the one holding videos/ and manifest.json, e.g. stage_dir(profile, "renders")).
    """
    path = Path(root) / "videos" / f"{clip_id}.npy"
    if not path.is_file():
        raise FileNotFoundError(f"no rendered video for clip {clip_id!r} at {path}; run `motionduet-lite render`")
    video = load_npy(path)
    if video.dtype != np.uint8 or video.ndim != 5 or video.shape[-1] != 3:
        raise ValueError(f"{path}: expected uint8 (views, F, H, W, 3), got {video.dtype} {video.shape}")
    return video
