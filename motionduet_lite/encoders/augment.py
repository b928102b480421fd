"""Appearance augmentation for the video encoders' fine-tuning and distillation.

    x = augment(frames, rng, "scale+colour")     (B, F, H, W, 3) uint8 -> (B, F, H, W, 3) float in [0, 1]

Why: an encoder trained on renders whose cameras stand 3.0-3.6 m away, 5 degrees below to 12 above the body's
middle, reads the body's place and size in the frame as much as its motion, and the held-out appearances
(render/appearance.py, HELD_OUT: 3.8-4.2 m, 18-22 degrees, hues in a gap of the training draws) put the body
smaller and lower in the frame, in colours it never saw. The lite analogue of VideoMAE's pretraining on real video
of every kind is to show the encoder more kinds of framing and colour than the renders hold:

    scale     zoom by a factor in SCALE_RANGE (below 1 zooms out: the body smaller, the border colour
              continued around it), shifted by up to SHIFT of the frame each way
    colour    hue turned by any amount, saturation and brightness scaled within SATURATION_RANGE and
              BRIGHTNESS_RANGE (kornia.enhance)

One draw per clip, the same for all of its frames (a camera does not move within a clip), from the numpy
generator the training step already seeds, so a resumed run augments as an uninterrupted one. The motion target
does not change: none of these moves the body in its own frame. No flips: they swap left and right, which the
features keep apart.
"""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from kornia.enhance import adjust_brightness, adjust_hue, adjust_saturation
from torch import Tensor

AUGMENTS = ("none", "scale", "colour", "scale+colour")     # = config_checks CHOICES["video.augment"]
SCALE_RANGE = (0.7, 1.15)      # the held-out cameras stand up to 4.2 / 3.6 = 1.17x farther: zoom out to 0.7
SHIFT = 0.15                   # of the frame's half-width, each way (the held-out cameras look down more)
SATURATION_RANGE = (0.6, 1.4)
BRIGHTNESS_RANGE = (-0.15, 0.15)   # added to [0, 1] values


def _draws(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """The per-clip parameters, always drawn in one order (whatever the kind) so every kind sees the same draws."""
    return {"scale": rng.uniform(*SCALE_RANGE, n), "shift": rng.uniform(-SHIFT, SHIFT, (n, 2)),
            "hue": rng.uniform(-math.pi, math.pi, n), "saturation": rng.uniform(*SATURATION_RANGE, n),
            "brightness": rng.uniform(*BRIGHTNESS_RANGE, n)}


def augment(frames, rng: np.random.Generator, kind: str) -> Tensor:
    """`frames` (B, F, H, W, 3) uint8 (numpy or torch) augmented as `kind` (AUGMENTS), as float32 in [0, 1] in the
    same layout (what encoders.video.preprocess takes). kind "none" only converts."""
    if kind not in AUGMENTS:
        raise ValueError(f"video.augment must be one of {AUGMENTS}, got {kind!r}")
    x = torch.as_tensor(np.asarray(frames)) if not isinstance(frames, Tensor) else frames
    if x.ndim != 5 or x.shape[-1] != 3:
        raise ValueError(f"augment: expected frames shaped (B, F, H, W, 3), got {tuple(x.shape)}")
    x = x.float() / 255.0 if x.dtype == torch.uint8 else x.float()
    if kind == "none":
        return x
    b, f, h, w, _ = x.shape
    d = _draws(rng, b)
    x = x.permute(0, 1, 4, 2, 3).reshape(b * f, 3, h, w)                       # (B*F, 3, H, W)
    if "scale" in kind:
        theta = torch.zeros(b, 2, 3)
        inv = torch.from_numpy(1.0 / d["scale"]).float()                       # grid coordinates: the inverse map
        theta[:, 0, 0] = inv
        theta[:, 1, 1] = inv
        theta[:, :, 2] = torch.from_numpy(d["shift"]).float()
        grid = F.affine_grid(theta.repeat_interleave(f, 0), [b * f, 3, h, w], align_corners=False)
        x = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
    if "colour" in kind:
        per = lambda k: torch.from_numpy(d[k]).float().repeat_interleave(f)    # noqa: E731
        x = adjust_hue(x, per("hue"))
        x = adjust_saturation(x, per("saturation"))
        x = adjust_brightness(x, per("brightness")).clamp(0.0, 1.0)
    return x.reshape(b, f, 3, h, w).permute(0, 1, 3, 4, 2).contiguous()
