"""The skinned body for any motion, to look at: a generated motion (or any (T, 22, 3) joints) drawn on the
project's body by the render stage's own code, larger than the encoders' 64 px frames and with one or two
cameras side by side.

    frames = preview.body_frames(joints, resolution=192)          # (F, H, W * views, 3) uint8, every frame
    frames = preview.body_frames(joints, frames=idx)              # only the frames idx (strided playback)

Nothing here re-implements the render: the body is body.build_body(), the weights skinning.skinning_weights(),
and each clip goes through job.render_motion() (skinning, cameras that follow the root, the floor under the
lowest joint, the renderer's headless pyvista plotter), with a RenderConfig whose resolution, frame count and
views are the preview's. `generate --body skinned`, viz.body_animation / viz.body_gallery, notebook 00 and the
gallery study draw with it. It needs the headless OpenGL stack the render stage needs (EGL by default,
renderer.headless says which system packages provide it).
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from .. import skeleton as sk
from ..config import RenderConfig
from .body import Body, build_body
from .job import render_motion
from .renderer import Renderer
from .skinning import skinning_weights

PREVIEW_VIEWS = ("east", "south")       # a side view and the front view: steps read in one, hands in the other
PREVIEW_RESOLUTION = 192                # pixels per view, square


@functools.lru_cache(maxsize=1)
def body_and_weights() -> tuple[Body, np.ndarray]:
    """The render stage's body mesh and its skinning weights (built once per process)."""
    body = build_body()
    return body, skinning_weights(body)


def preview_config(resolution: int = PREVIEW_RESOLUTION, views=PREVIEW_VIEWS, n_frames: int = 16,
                   backend: str = "egl") -> RenderConfig:
    """The render stage's settings (camera distance, height, field of view, root tracking, sole) with the
    preview's resolution, views and frame count."""
    views = tuple(views)
    if not views:
        raise ValueError("views: expected at least one of east, south, west, north")
    return dataclasses.replace(RenderConfig(), resolution=int(resolution), views=views, n_frames=int(n_frames),
                               backend=backend)


class BodyPreview:
    """One headless renderer for many previews (close it, or use `with`)."""

    def __init__(self, resolution: int = PREVIEW_RESOLUTION, views=PREVIEW_VIEWS, backend: str = "egl"):
        self.cfg = preview_config(resolution, views, backend=backend)
        self.body, self.weights = body_and_weights()
        self.renderer = Renderer(self.body, self.cfg.resolution, backend)

    def frames(self, joints, frames=None) -> np.ndarray:
        """Images (F, H, W * views, 3) uint8 of `joints` (T, 22, 3) at the frame indices `frames` (default
        every frame), the views side by side in the order given."""
        j = np.asarray(joints.detach().cpu().numpy() if hasattr(joints, "detach") else joints, dtype=np.float64)
        sk.check_joints(j)
        if j.ndim != 3 or len(j) < 1:
            raise ValueError(f"joints: expected one motion of shape (T, 22, 3) with T >= 1, got {j.shape}")
        idx = np.arange(len(j)) if frames is None else np.asarray(frames, dtype=np.int64)
        if idx.ndim != 1 or len(idx) < 1 or idx.min() < 0 or idx.max() >= len(j):
            raise ValueError(f"frames: expected indices in 0..{len(j) - 1}, got {idx.tolist()[:8]}")
        sub = j[idx]
        cfg = dataclasses.replace(self.cfg, n_frames=len(sub))     # render_motion samples n_frames of `sub`: all
        state = {"cfg": cfg, "body": self.body, "weights": self.weights, "renderer": self.renderer}
        video, _ = render_motion(sub, None, state)                  # (C, F, H, W, 3)
        return np.concatenate(list(video), axis=2)                  # (F, H, C * W, 3)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> "BodyPreview":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def body_frames(joints, frames=None, resolution: int = PREVIEW_RESOLUTION, views=PREVIEW_VIEWS,
                backend: str = "egl") -> np.ndarray:
    """The skinned body of one motion (T, 22, 3): images (F, H, W * views, 3) uint8 (see BodyPreview.frames)."""
    with BodyPreview(resolution, views, backend) as p:
        return p.frames(joints, frames)
