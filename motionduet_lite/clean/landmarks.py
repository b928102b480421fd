"""Where the cleaning rules get their landmarks (N, K, 3), K = geometry.LANDMARKS, y up.

Three sources, from cheapest to most faithful to the paper:

  projected  the motion's skeleton joints, expressed in the render camera's space (no extra dependency).
             Shoulders, hips, knees, ankles are joints 16/17, 1/2, 4/5, 7/8; "foot" is the toe joint 10/11;
             the nose and ears are placed from the head joint and the head's facing (the skinning rotation
             of the head bone applied to the mesh's nose and ear offsets). Sees what is baked into the joints (data-quality and
             mild-deviation anomalies) but is blind by construction to skinning errors, which live in pixels.
  skinned    the same landmarks read off the skinned (possibly corrupted) mesh: each landmark is the mean of
             the mesh vertices around it; this sees skinning errors without any pose estimator.
  mediapipe  MediaPipe Pose (0.10.21, model_complexity=1) on rendered pixels, as in the paper; it needs
             numpy<2, so it runs in its own environment as a subprocess (`pose_worker.py`). Its 33 landmarks
             map to ours by MEDIAPIPE_INDEX; its world coordinates (x right, y down, z away) become y-up.

Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .. import paths
from .. import skeleton as sk
from ..render.body import EAR_OFFSET, NOSE_TIP, Body
from ..render.cameras import Cameras, project, to_camera
from ..render.skinning import bone_rotations, skin_motion
from .geometry import LANDMARKS

# landmark -> skeleton joint (the nose is derived, see nose_positions)
JOINT_OF = {"left_shoulder": 16, "right_shoulder": 17, "left_hip": 1, "right_hip": 2, "left_knee": 4,
            "right_knee": 5, "left_ankle": 7, "right_ankle": 8, "left_foot": 10, "right_foot": 11}
# MediaPipe Pose's 33 landmarks -> ours (0 nose, 11/12 shoulders, 23/24 hips, 25/26 knees, 27/28 ankles,
# 31/32 foot_index, 7/8 ears); MediaPipe's "left" is the person's left, like ours
MEDIAPIPE_INDEX = {"nose": 0, "left_ear": 7, "right_ear": 8, "left_shoulder": 11, "right_shoulder": 12, "left_hip": 23, "right_hip": 24,
                   "left_knee": 25, "right_knee": 26, "left_ankle": 27, "right_ankle": 28, "left_foot": 31,
                   "right_foot": 32}
# landmark -> (body part whose vertices stand for it, joint it surrounds) for the skinned source
SKIN_ANCHOR = {"nose": ("nose", 15), "left_shoulder": ("left_upper_arm", 16), "right_shoulder": ("right_upper_arm", 17),
               "left_hip": ("left_thigh", 1), "right_hip": ("right_thigh", 2), "left_knee": ("left_shin", 4),
               "right_knee": ("right_shin", 5), "left_ankle": ("left_shin", 7), "right_ankle": ("right_shin", 8),
               "left_foot": ("left_foot", 10), "right_foot": ("right_foot", 11),
               "left_ear": ("head", 15), "right_ear": ("head", 15)}
POSE_INSTALL = ("python3 -m venv .venv-pose && .venv-pose/bin/pip install mediapipe==0.10.21 "
                "(it pins numpy<2, so it cannot share the main environment)")


def head_points(joints: np.ndarray, rest: np.ndarray) -> dict[str, np.ndarray]:
    """Nose tip and ears per frame, from the head joint and the head bone's rotation (the mesh's offsets).

    joints (N, 22, 3) -> {"nose", "left_ear", "right_ear"}: (N, 3) each.
    """
    R = bone_rotations(joints, rest)[:, 15]
    mirror = np.array([-1.0, 1.0, 1.0])
    return {"nose": joints[:, 15] + R @ NOSE_TIP, "left_ear": joints[:, 15] + R @ EAR_OFFSET,
            "right_ear": joints[:, 15] + R @ (EAR_OFFSET * mirror)}


def nose_positions(joints: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Nose tip per frame. joints (N, 22, 3) -> (N, 3)."""
    return head_points(joints, rest)["nose"]


def world_landmarks(joints: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """The K landmarks in world coordinates from skeleton joints. (N, 22, 3) -> (N, K, 3)."""
    sk.check_joints(joints)
    head = head_points(joints, rest)
    out = np.zeros((len(joints), len(LANDMARKS), 3))
    for k, name in enumerate(LANDMARKS):
        out[:, k] = head[name] if name in head else joints[:, JOINT_OF[name]]
    return out


def in_camera(world: np.ndarray, cams: Cameras, view: str) -> np.ndarray:
    """World landmarks (N, K, 3) into one camera's space (x right, y up, z towards the viewer)."""
    c = cams.views.index(view)
    return to_camera(world, cams)[:, c]


def projected(joints: np.ndarray, cams: Cameras, view: str, rest: np.ndarray, resolution: int):
    """Source (b): skeleton landmarks in camera space (N, K, 3) and their pixels (N, K, 2) in that view."""
    w = world_landmarks(joints, rest)
    c = cams.views.index(view)
    return in_camera(w, cams, view), project(w, cams, resolution)[:, c]


def skin_anchor_ids(body: Body, radius: float = 0.06) -> dict[str, np.ndarray]:
    """Mesh vertex ids standing for each landmark: the anchor part's vertices within `radius` of the joint."""
    names = [p.name for p in body.parts]
    out = {}
    for lm, (part, joint) in SKIN_ANCHOR.items():
        ids = np.flatnonzero(body.part == names.index(part))
        if lm == "nose":   # the tip of the nose cone
            target = body.rest[15] + NOSE_TIP
        elif lm.endswith("ear"):
            target = body.rest[15] + EAR_OFFSET * (np.array([1.0, 1, 1]) if lm == "left_ear" else np.array([-1.0, 1, 1]))
        else:
            target = body.rest[joint]
        d = np.linalg.norm(body.vertices[ids] - target, axis=-1)
        near = ids[d <= max(radius, d.min() + 1e-6)]
        out[lm] = near
    return out


def skinned(joints: np.ndarray, body: Body, weights: np.ndarray, anomaly: dict | None, anchors=None) -> np.ndarray:
    """Source (c): landmarks read off the skinned (possibly corrupted) mesh, world coordinates (N, K, 3)."""
    anchors = anchors or skin_anchor_ids(body)
    verts = skin_motion(body, weights, joints, anomaly)                    # (N, V, 3)
    return np.stack([verts[:, anchors[name]].mean(1) for name in LANDMARKS], axis=1)


# ------------------------------------------------------------------------------------------------- MediaPipe
def pose_python() -> Path:
    """The interpreter of the pose environment: $MOTIONDUET_POSE_PYTHON or <repo>/.venv-pose/bin/python."""
    p = Path(os.environ.get("MOTIONDUET_POSE_PYTHON", paths.REPO_ROOT / ".venv-pose" / "bin" / "python"))
    if not p.is_file():
        raise FileNotFoundError(f"MediaPipe's environment was not found at {p}; create it with: {POSE_INSTALL}")
    return p


def mediapipe_available() -> bool:
    try:
        pose_python()
        return True
    except FileNotFoundError:
        return False


def run_mediapipe(frames: np.ndarray) -> dict:
    """MediaPipe Pose on frames (M, H, W, 3) uint8 in the pose environment.

    Returns world (M, 33, 3) in MediaPipe axes, visibility (M, 33), detected (M,), seconds (inference only).
    """
    frames = np.asarray(frames)
    if frames.dtype != np.uint8 or frames.ndim != 4 or frames.shape[-1] != 3:
        raise ValueError(f"frames: expected uint8 (M, H, W, 3), got {frames.dtype} {frames.shape}")
    py = pose_python()
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, frames=frames)
        # the pose environment is a different interpreter: give it a plain matplotlib backend (a notebook's
        # inline backend does not exist there) and none of this environment's import paths
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        env.update(GLOG_minloglevel="2", TF_CPP_MIN_LOG_LEVEL="3", MPLBACKEND="Agg")
        proc = subprocess.run([str(py), str(Path(__file__).with_name("pose_worker.py")), str(src), str(dst)],
                              capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise RuntimeError(f"MediaPipe worker failed ({py}):\n{proc.stderr[-2000:]}")
        with np.load(dst, allow_pickle=False) as d:
            return {k: d[k] for k in d.files}


def from_mediapipe(world33: np.ndarray) -> np.ndarray:
    """MediaPipe world landmarks (M, 33, 3) (x right, y down, z away) -> ours (M, K, 3), y up, z towards camera."""
    idx = [MEDIAPIPE_INDEX[n] for n in LANDMARKS]
    L = np.asarray(world33, dtype=np.float64)[:, idx]
    return L * np.array([1.0, -1.0, -1.0])
