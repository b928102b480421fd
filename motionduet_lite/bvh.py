"""BVH export: joint positions (T, 22, 3) -> a .bvh file (skeleton + per-frame rotations) that Blender,
MotionBuilder or any BVH reader can load.

Conventions of the file written here:

- Units: metres (pass `scale=100` for centimetres). Axes as in HumanML3D: Y up, the body faces +Z, its left
  is +X (right-handed). Frame Time 0.05 s (HumanML3D's 20 fps).
- Hierarchy: the 22 HumanML3D joints under their usual parents (`skeleton.PARENTS`), named as in
  `skeleton.JOINT_NAMES`; leaves (head, wrists, toes) get an End Site along their bone.
- Channels: the root (pelvis) has `Xposition Yposition Zposition` followed by rotations; every other joint has
  3 rotations. Torso joints (pelvis, spine, neck, head) use `Yrotation Xrotation Zrotation` (yaw outermost, so
  turning on the spot never hits gimbal lock); legs and arms use `Zrotation Yrotation Xrotation` (the bone
  axis Y in the middle; limbs rarely twist by 90 degrees). Angles in degrees. As in every BVH reader, the
  channel order is the order of multiplication: `Zrotation Yrotation Xrotation` means R = Rz @ Ry @ Rx
  (intrinsic), applied to column vectors.
- Rotations are ordinary parent-relative ones: a joint's world rotation W_j = W_parent @ R_j, and a child c sits
  at pos_j + W_j @ OFFSET_c. HumanML3D's own IK stores each bone's rotation at the bone's *end* and restarts
  every chain from the root, which a BVH cannot express, so this module does its own IK: the world rotation
  of each joint is the smallest turn (no added twist) of its parent's that points its bone along the data, and
  the two branching joints (pelvis: hips + spine; spine3: neck + collars) get a full frame from their child
  bones, so all three children land exactly.
- Offsets: bone lengths and rest directions of the uniform skeleton (`skeleton.RAW_OFFSETS`), with lengths
  measured from the motion (equal to `skeleton.BONE_LENGTHS` for HumanML3D-processed clips). The five bones
  leaving a branch (hips, spine1, neck, collars) take their rest vector from the motion (their mean in the
  branch's frame): in real HumanML3D clips the hips sit ~69 degrees apart rather than the rest pose's 180, and
  this keeps the branch rigid and exact.

When bone lengths and branch shapes are constant over the clip (true for real HumanML3D joints and for
everything the generator makes) the file reproduces the input positions to the printed precision (about 1e-6
m). A model's output, whose bone lengths wobble a little, gets its bone directions exactly but its lengths
from the mean, and the differences add up along each chain (1 mm of joint noise -> about 1 cm at the hands;
`fk_error` measures it). Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from . import skeleton as sk
from .io import atomic_write_text
from .quaternion import swing_matrix

FRAME_TIME = 0.05   # HumanML3D: 20 fps
TORSO_ORDER = "YXZ"
LIMB_ORDER = "ZYX"
TORSO_JOINTS = (0, 3, 6, 9, 12, 15)
# branching joint -> (child defining +X: left minus right, child defining up)
BRANCHES = {0: (1, 2, 3), 9: (13, 14, 12)}


def _children(j: int) -> list[int]:
    return [int(c) for c in np.flatnonzero(sk.PARENTS == j)]


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _branch_frame(joints: np.ndarray, j: int) -> np.ndarray:
    """World frame (T, 3, 3) of a branching joint: x from right child to left child, y towards the up child."""
    left, right, up = BRANCHES[j]
    x = _normalize(joints[:, left] - joints[:, right])
    z = _normalize(np.cross(x, joints[:, up] - joints[:, j]))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)                                  # columns = local axes in world


def solve(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets and parent-relative rotations whose ordinary FK reproduces `joints`.

    joints: (T, 22, 3). Returns offsets (22, 3) (offset of joint j from its parent, in the parent's frame;
    row 0 is zero) and local rotation matrices (T, 22, 3, 3) (row 0 = the root's world rotation).
    """
    if hasattr(joints, "detach"):                                        # torch tensors (a model's output) too
        joints = joints.detach().cpu().numpy()
    sk.check_joints(joints)
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3:
        raise ValueError(f"joints: expected one motion of shape (T, 22, 3), got {joints.shape}")
    T = joints.shape[0]
    bones = joints[:, 1:] - joints[:, sk.PARENTS[1:]]                  # (T, 21, 3)
    lengths = np.linalg.norm(bones, axis=-1)
    if (lengths < 1e-8).any():
        raise ValueError("joints: some bones have zero length (two joints coincide); cannot solve rotations")
    offsets = np.zeros((sk.N_JOINTS, 3))
    offsets[1:] = sk.RAW_OFFSETS[1:] * lengths.mean(0)[:, None]
    world = np.zeros((T, sk.N_JOINTS, 3, 3))
    for j in range(sk.N_JOINTS):                                         # PARENTS[j] < j: parents come first
        p = int(sk.PARENTS[j])
        kids = _children(j)
        if j in BRANCHES:
            with np.errstate(invalid="ignore", divide="ignore"):                 # degenerate frames: checked below
                world[:, j] = _branch_frame(joints, j)
            for c in kids:                                               # rest vector = mean in the branch frame
                offsets[c] = np.einsum("tji,tj->ti", world[:, j], joints[:, c] - joints[:, j]).mean(0)
        elif not kids:                                                   # leaf: nothing to point, no own turn
            world[:, j] = world[:, p]
        else:
            (c,) = kids
            u = _normalize(np.einsum("tij,j->ti", world[:, p], offsets[c]))   # where the bone points unturned
            v = _normalize(joints[:, c] - joints[:, j])
            world[:, j] = swing_matrix(u, v) @ world[:, p]
    if not np.isfinite(world).all():
        raise ValueError("joints: a degenerate pose (hips or collars in line with the spine); cannot solve rotations")
    local = world.copy()
    local[:, 1:] = np.swapaxes(world[:, sk.PARENTS[1:]], -1, -2) @ world[:, 1:]   # W_parent^T @ W_joint
    return offsets, local


def fk(offsets: np.ndarray, local: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
    """Ordinary BVH forward kinematics. offsets (22, 3), local (T, 22, 3, 3), root_pos (T, 3) -> (T, 22, 3)."""
    T = local.shape[0]
    world = np.zeros_like(local)
    pos = np.zeros((T, sk.N_JOINTS, 3))
    world[:, 0], pos[:, 0] = local[:, 0], root_pos
    for j in range(1, sk.N_JOINTS):
        p = int(sk.PARENTS[j])
        world[:, j] = world[:, p] @ local[:, j]
        pos[:, j] = pos[:, p] + world[:, p] @ offsets[j]
    return pos


def fk_error(joints: np.ndarray) -> float:
    """Largest distance (metres) between `joints` (T, 22, 3) and what the exported BVH's FK gives back."""
    joints = joints.detach().cpu().numpy() if hasattr(joints, "detach") else joints
    offsets, local = solve(joints)
    joints = np.asarray(joints, np.float64)
    return float(np.linalg.norm(fk(offsets, local, joints[:, 0]) - joints, axis=-1).max())


def _order(j: int) -> str:
    return TORSO_ORDER if j in TORSO_JOINTS else LIMB_ORDER


def to_bvh_text(joints: np.ndarray, scale: float = 1.0, frame_time: float = FRAME_TIME, decimals: int = 6) -> str:
    """The BVH file's text for a motion (T, 22, 3) in metres; `scale` multiplies every length (100 = cm)."""
    if not scale > 0 or not frame_time > 0:
        raise ValueError(f"to_bvh_text: scale and frame_time must be positive, got {scale}, {frame_time}")
    joints = joints.detach().cpu().numpy() if hasattr(joints, "detach") else joints
    offsets, local = solve(joints)
    root_pos = np.asarray(joints, dtype=np.float64)[:, 0] * scale                     # (T, 3)

    def numbers(values) -> str:
        return " ".join(f"{x:.{decimals}f}" for x in np.round(values, decimals) + 0.0)   # + 0.0: no "-0.000"

    lines, order = ["HIERARCHY"], []                # order: joints as the hierarchy lists them (depth-first)

    def emit(j: int, ind: str) -> None:
        order.append(j)
        rot = " ".join(f"{axis}rotation" for axis in _order(j))
        channels = f"6 Xposition Yposition Zposition {rot}" if j == 0 else f"3 {rot}"
        lines.extend([f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.JOINT_NAMES[j]}", f"{ind}{{",
                      f"{ind}  OFFSET {numbers(offsets[j] * scale)}", f"{ind}  CHANNELS {channels}"])
        kids = _children(j)
        for c in kids:
            emit(c, ind + "  ")
        if not kids:                                # End Site: 5 cm further along the last bone
            tip = offsets[j] / np.linalg.norm(offsets[j]) * 0.05 * scale
            lines.extend([f"{ind}  End Site", f"{ind}  {{", f"{ind}    OFFSET {numbers(tip)}", f"{ind}  }}"])
        lines.append(f"{ind}}}")

    emit(0, "")
    with warnings.catch_warnings():                 # at gimbal lock the angles are not unique, the matrix still is
        warnings.simplefilter("ignore", UserWarning)
        angles = [Rotation.from_matrix(local[:, j]).as_euler(_order(j), degrees=True) for j in order]  # (T, 3) each
    motion = np.concatenate([root_pos] + angles, axis=1)                               # (T, 3 + 3 * 22)
    lines += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {frame_time:.6f}"]
    lines += [numbers(row) for row in motion]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | os.PathLike, joints: np.ndarray, scale: float = 1.0, frame_time: float = FRAME_TIME) -> Path:
    """Export a motion (T, 22, 3) (metres, Y up) as a BVH file, atomically. Returns the path."""
    path = Path(path)
    if path.suffix.lower() != ".bvh":
        raise ValueError(f"write_bvh: expected a path ending in .bvh, got {path}")
    return atomic_write_text(path, to_bvh_text(joints, scale=scale, frame_time=frame_time))


def read_bvh(path: str | os.PathLike, scale: float = 1.0) -> np.ndarray:
    """Joint positions (T, 22, 3) from a BVH file with the 22 HumanML3D joints (as `write_bvh` makes them).

    Reads the hierarchy (names, offsets, channel orders) and the frames, then runs ordinary BVH forward
    kinematics; lengths are divided by `scale`. Joints are matched by name, so the hierarchy's order is free.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such BVH file")
    tokens = path.read_text(encoding="utf-8", errors="replace").split()
    try:
        motion_at = tokens.index("MOTION")
    except ValueError:
        raise ValueError(f"{path}: not a BVH file (no MOTION section)") from None
    joints: list[dict] = []              # in file order: name, parent index (into joints), offset, channels
    stack: list[int | None] = []
    i, pending = 0, None
    head = tokens[:motion_at]
    while i < len(head):
        tok = head[i]
        if tok in ("ROOT", "JOINT"):
            pending = {"name": head[i + 1], "parent": stack[-1] if stack else None}
            i += 2
        elif tok == "End":              # End Site: a block with an OFFSET and no channels
            pending = {"name": None, "parent": stack[-1] if stack else None}
            i += 2
        elif tok == "{":
            joints.append(pending or {"name": None, "parent": None})
            stack.append(len(joints) - 1)
            pending = None
            i += 1
        elif tok == "}":
            stack.pop()
            i += 1
        elif tok == "OFFSET":
            joints[stack[-1]]["offset"] = np.array([float(x) for x in head[i + 1:i + 4]])
            i += 4
        elif tok == "CHANNELS":
            n = int(head[i + 1])
            joints[stack[-1]]["channels"] = head[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    named = [j for j in joints if j["name"] is not None]
    missing = [n for n in sk.JOINT_NAMES if n not in {j["name"] for j in named}]
    if missing:
        raise ValueError(f"{path}: joint(s) {missing[:3]} missing; expected the 22 HumanML3D joints")
    try:
        n_frames = int(tokens[tokens.index("Frames:", motion_at) + 1])
        start = tokens.index("Time:", motion_at) + 2
        n_ch = sum(len(j.get("channels", [])) for j in named)
        values = np.array(tokens[start:start + n_frames * n_ch], dtype=np.float64).reshape(n_frames, n_ch)
    except (ValueError, IndexError):
        raise ValueError(f"{path}: the MOTION section is truncated or malformed") from None
    T = n_frames
    world = {}                                                             # file index -> (R (T,3,3), pos (T,3))
    col = 0
    for idx, j in enumerate(joints):
        if j["name"] is None:
            continue
        ch = j.get("channels", [])
        vals = values[:, col:col + len(ch)]
        col += len(ch)
        pos_local = np.broadcast_to(j["offset"], (T, 3)).copy()
        rot_axes = "".join(c[0].upper() for c in ch if c.endswith("rotation"))
        rot_vals = np.stack([vals[:, k] for k, c in enumerate(ch) if c.endswith("rotation")], axis=1) \
            if rot_axes else np.zeros((T, 0))
        for k, c in enumerate(ch):
            if c.endswith("position"):
                pos_local[:, "XYZ".index(c[0].upper())] = vals[:, k]
        R = Rotation.from_euler(rot_axes, rot_vals, degrees=True).as_matrix() if rot_axes else np.tile(np.eye(3), (T, 1, 1))
        if j["parent"] is None:
            world[idx] = (R, pos_local)
        else:
            Rp, pp = world[j["parent"]]
            world[idx] = (Rp @ R, pp + np.einsum("tij,tj->ti", Rp, pos_local))
    out = np.zeros((T, sk.N_JOINTS, 3))
    for idx, j in enumerate(joints):
        if j["name"] in sk.JOINT_NAMES:
            out[:, sk.JOINT_NAMES.index(j["name"])] = world[idx][1]
    return out / scale
