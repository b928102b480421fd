"""Four perspective cameras around the subject (east, south, west, north), and projection through them.

Paper App. "HumanML3D Visualization": four virtual cameras capture each motion from the east, south, west and
north. With HumanML3D's axes (Y up, the subject faces +Z at frame 0, its left is +X) we take

    south = +Z (in front of the subject at frame 0), north = -Z (behind), east = +X (its left), west = -X,

which is a right-handed compass (east x north = up). Cameras look horizontally at the subject from
`camera_distance` metres, at `camera_height`, and follow the root on XZ (`track_root`) or stay where the root
starts. Camera space is OpenGL's: x right, y up, z towards the viewer (the camera looks down -z).

Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

VIEW_DIRECTIONS = {"east": (1.0, 0.0, 0.0), "south": (0.0, 0.0, 1.0), "west": (-1.0, 0.0, 0.0),
                   "north": (0.0, 0.0, -1.0)}
UP = np.array([0.0, 1.0, 0.0])


@dataclass
class Cameras:
    position: np.ndarray    # (F, C, 3) camera centres
    focal: np.ndarray       # (F, C, 3) points looked at
    fov_deg: float          # vertical field of view (VTK's view angle)
    views: tuple[str, ...]

    def rotation(self) -> np.ndarray:
        """World -> camera rotation (F, C, 3, 3); rows are the camera's x, y, z axes."""
        z = self.position - self.focal
        z = z / np.linalg.norm(z, axis=-1, keepdims=True)
        x = np.cross(UP, z)
        x = x / np.linalg.norm(x, axis=-1, keepdims=True)
        y = np.cross(z, x)
        return np.stack([x, y, z], axis=-2)


def make_cameras(root: np.ndarray, views=("east", "south", "west", "north"), distance: float = 3.6,
                 height: float = 1.0, fov_deg: float = 40.0, track_root: bool = True) -> Cameras:
    """Cameras for each frame. root: (F, 3) pelvis positions -> Cameras with (F, C, 3) arrays."""
    root = np.asarray(root, dtype=np.float64)
    if root.ndim != 2 or root.shape[1] != 3:
        raise ValueError(f"root: expected shape (F, 3), got {root.shape}")
    unknown = [v for v in views if v not in VIEW_DIRECTIONS]
    if unknown:
        raise ValueError(f"unknown view(s) {unknown}; expected some of {list(VIEW_DIRECTIONS)}")
    target = root.copy() if track_root else np.repeat(root[:1], len(root), axis=0)
    target[:, 1] = height
    dirs = np.array([VIEW_DIRECTIONS[v] for v in views])                  # (C, 3)
    focal = np.repeat(target[:, None], len(views), axis=1)                # (F, C, 3)
    return Cameras(focal + distance * dirs[None], focal, float(fov_deg), tuple(views))


def to_camera(points: np.ndarray, cams: Cameras) -> np.ndarray:
    """World points (F, K, 3) into every camera's space: (F, C, K, 3) (x right, y up, z towards the viewer)."""
    rel = points[:, None] - cams.position[:, :, None]                     # (F, C, K, 3)
    return np.einsum("fcab,fckb->fcka", cams.rotation(), rel)


def project(points: np.ndarray, cams: Cameras, height: int, width: int | None = None) -> np.ndarray:
    """Pixel coordinates (F, C, K, 2) as (column, row), row 0 at the top, matching the renderer's frames."""
    width = width or height
    p = to_camera(points, cams)
    depth = -p[..., 2]                                                    # positive in front of the camera
    f = 1.0 / np.tan(np.radians(cams.fov_deg) / 2)
    u = f * p[..., 0] / depth * (height / width)                          # NDC in [-1, 1]
    v = f * p[..., 1] / depth
    return np.stack([(u + 1) / 2 * width, (1 - v) / 2 * height], axis=-1)
