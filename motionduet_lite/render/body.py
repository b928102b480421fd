"""A simple body mesh built with trimesh around the 22-joint HumanML3D skeleton, in an A-pose.

The paper skins SMPL in an A-pose (App. "HumanML3D Visualization"); SMPL's licence forbids shipping it, so the
body here is made of capsules (limbs, neck), an ellipsoidal torso, pelvis and head, a nose, flat hands and
flat feet: about 5,000 triangles (2,600 vertices). Colours make the sides and the facing readable in a 64 px
frame: left limbs red, right limbs blue, chest light and back dark, a skin-coloured face with dark hair behind.

    body = build_body()          # Body(vertices (V, 3), faces (Fc, 3), colors (V, 3) uint8, part (V,), ...)

The same body on every processor: trimesh builds the primitives with numpy's sines and cosines and BLAS
products, whose last bits depend on the CPU (numpy's AVX-512 kernels, OpenBLAS's per-core kernels), so the
finished vertices and normals are snapped to a 2^-20 grid (`snap`, about a micrometre); the rest skeleton and
the bone segments use only + - * / and sqrt, which IEEE arithmetic rounds the same way everywhere
(docs/reproducibility.md#renders-across-processors).

Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from .. import skeleton as sk

# Rest directions of each bone (parent -> joint): an A-pose (arms 30 degrees out from the body) whose spine,
# neck, head, collars, shoulders, hips and feet point the way they do in a typical standing frame of the data
# (medians over the generated clips, in the body's facing frame), so a neutral frame gives a neutral mesh.
# HumanML3D's RAW_OFFSETS are IK conventions (collar -> shoulder points down there, the head forward), not a
# body shape. Bone lengths are the uniform skeleton's, so the mesh fits every (retargeted) clip.
_REST_DIRS = {
    1: (0.56, -0.82, -0.05), 2: (-0.56, -0.82, -0.05), 3: (0.0, 0.99, -0.17), 4: (0.03, -1.0, 0.0),
    5: (-0.03, -1.0, 0.0), 6: (0.0, 0.99, 0.1), 7: (0.0, -1.0, -0.05), 8: (0.0, -1.0, -0.05), 9: (0.0, 0.97, 0.24),
    10: (0.11, -0.34, 0.93), 11: (-0.11, -0.34, 0.93), 12: (0.0, 0.95, 0.3), 13: (0.5, 0.86, 0.1),
    14: (-0.5, 0.86, 0.1), 15: (0.0, 0.9, 0.44), 16: (0.99, -0.08, 0.1), 17: (-0.99, -0.08, 0.1),
    18: (0.5, -0.87, 0.0), 19: (-0.5, -0.87, 0.0), 20: (0.5, -0.87, 0.0), 21: (-0.5, -0.87, 0.0),
}
# The bone that a joint's rotation drives (joint -> its "primary" child); leaves extend along their parent bone.
PRIMARY_CHILD = {0: 3, 1: 4, 2: 5, 3: 6, 4: 7, 5: 8, 6: 9, 7: 10, 8: 11, 9: 12, 12: 15, 13: 16, 14: 17,
                 16: 18, 17: 19, 18: 20, 19: 21}
LEAF_LENGTH = {10: 0.06, 11: 0.06, 15: 0.12, 20: 0.10, 21: 0.10}   # segment length for leaf joints (metres)

HEAD_CENTER = np.array([0.0, 0.04, 0.0])     # head ellipsoid centre, relative to joint 15 (rest pose)
NOSE_TIP = np.array([0.0, 0.02, 0.11])       # tip of the nose cone, relative to joint 15 (rest pose)
EAR_OFFSET = np.array([0.085, 0.04, -0.01])  # left ear (+X; the right one mirrored), relative to joint 15
LEFT = np.array([205, 60, 55], np.uint8)       # the subject's left side (+X in the rest pose)
RIGHT = np.array([55, 95, 210], np.uint8)
CHEST = np.array([235, 230, 205], np.uint8)    # front of the torso (+Z)
BACK = np.array([70, 70, 80], np.uint8)
SKIN = np.array([235, 190, 150], np.uint8)
HAIR = np.array([60, 40, 30], np.uint8)
PELVIS = np.array([120, 120, 135], np.uint8)
BODY_GRID = 2.0 ** -20   # metres (unit vectors for normals): the rest mesh is snapped to this grid


def snap(x: np.ndarray, step: float) -> np.ndarray:
    """x rounded to the nearest multiple of `step` (a power of two, so the scaling is exact), float64.

    Two processors whose arithmetic differs in the last bits of x give the same snapped value unless x lies
    within that difference of a half-step: with differences of ~1e-16 and steps of ~1e-6 about once in 1e10.
    """
    x = np.asarray(x, dtype=np.float64)
    return np.round(x / step) * step


def _length(d: np.ndarray) -> float:
    """Euclidean length of a 3-vector with IEEE operations in a fixed order (np.linalg.norm of a 1-D array
    goes through BLAS's dot product, whose kernel depends on the processor)."""
    x, y, z = (float(c) for c in d)
    return math.sqrt(x * x + y * y + z * z)


def rest_joints(bone_lengths: np.ndarray = sk.BONE_LENGTHS, floor_clearance: float = 0.0) -> np.ndarray:
    """The A-pose rest skeleton (22, 3): bone lengths from `bone_lengths` (22,), lowest joint at `floor_clearance`."""
    bone_lengths = np.asarray(bone_lengths, dtype=np.float64)
    if bone_lengths.shape != (sk.N_JOINTS,):
        raise ValueError(f"bone_lengths: expected shape ({sk.N_JOINTS},), got {bone_lengths.shape}")
    joints = np.zeros((sk.N_JOINTS, 3))
    for j in range(1, sk.N_JOINTS):   # PARENTS[j] < j for the HumanML3D ordering
        d = np.asarray(_REST_DIRS[j], dtype=np.float64)
        joints[j] = joints[sk.PARENTS[j]] + bone_lengths[j] * d / _length(d)
    joints[:, 1] -= joints[:, 1].min() - floor_clearance
    return joints


def bone_segments(rest: np.ndarray) -> np.ndarray:
    """Segment (start, end) of the bone each joint's rotation moves, in the rest pose. (22, 3) -> (22, 2, 3)."""
    seg = np.zeros((sk.N_JOINTS, 2, 3))
    for j in range(sk.N_JOINTS):
        seg[j, 0] = rest[j]
        if j in PRIMARY_CHILD:
            seg[j, 1] = rest[PRIMARY_CHILD[j]]
        else:   # leaf: continue the parent bone's direction
            d = rest[j] - rest[sk.PARENTS[j]]
            seg[j, 1] = rest[j] + LEAF_LENGTH[j] * d / _length(d)
    return seg


@dataclass
class Part:
    name: str
    bones: tuple[int, ...]      # joints whose transforms may move this part's vertices (skinning candidates)
    side: str                   # "left" | "right" | "center"
    limb: str                   # "arm" | "leg" | "" (which skinning_error tags touch this part)


@dataclass
class Body:
    vertices: np.ndarray        # (V, 3) rest-pose positions, float64
    faces: np.ndarray           # (Fc, 3) int64 triangles
    colors: np.ndarray          # (V, 3) uint8
    part: np.ndarray            # (V,) index into `parts`
    parts: list[Part]
    rest: np.ndarray            # (22, 3) rest joints the mesh was built around
    normals: np.ndarray         # (V, 3) rest-pose vertex normals (skinned with the vertices, for smooth shading)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    def trimesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, vertex_colors=self.colors, process=False)


def _align(mesh: trimesh.Trimesh, a: np.ndarray, b: np.ndarray) -> trimesh.Trimesh:
    """Move a Z-axis primitive centred at the origin so that its axis runs from a to b."""
    d = b - a
    T = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], d / np.linalg.norm(d))
    T[:3, 3] = (a + b) / 2
    mesh.apply_transform(T)
    return mesh


def _capsule(a, b, radius, scale=(1.0, 1.0), count=(14, 8)) -> trimesh.Trimesh:
    length = max(float(np.linalg.norm(b - a)) - 2 * radius, 1e-3)
    m = trimesh.creation.capsule(height=length, radius=radius, count=list(count))
    m.apply_scale([scale[0], scale[1], 1.0]) if scale != (1.0, 1.0) else None
    return _align(m, a, b)


def _ellipsoid(center, radii, subdivisions=2) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    m.apply_scale(radii)
    m.apply_translation(center)
    return m


def build_body(bone_lengths: np.ndarray = sk.BONE_LENGTHS) -> Body:
    """Build the rest-pose body mesh around `rest_joints(bone_lengths)`.

    Returns a Body with V ~ 2,600 vertices and ~5,100 triangles; `part` says which body part (and so which
    candidate bones, see skinning.py) each vertex belongs to.
    """
    r = rest_joints(bone_lengths)
    seg = bone_segments(r)
    up, fwd = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    pieces: list[tuple[Part, trimesh.Trimesh]] = []

    def add(name, bones, side, limb, mesh):
        pieces.append((Part(name, tuple(bones), side, limb), mesh))

    # torso: a flattened capsule from just below the pelvis to the neck base; pelvis: an ellipsoid over the hips
    add("torso", (0, 3, 6, 9, 13, 14), "center", "",
        _capsule(r[0] - 0.02 * up, r[12] + 0.01 * up, 0.13, scale=(1.25, 0.8), count=(20, 10)))
    add("pelvis", (0, 1, 2, 3), "center", "", _ellipsoid(r[0] - 0.03 * up, (0.16, 0.11, 0.11)))
    add("neck", (9, 12), "center", "", _capsule(r[12] - 0.04 * up, r[15], 0.05, count=(10, 4)))
    head_c = r[15] + HEAD_CENTER
    add("head", (12, 15), "center", "", _ellipsoid(head_c, (0.085, 0.105, 0.09), subdivisions=3))
    nose = trimesh.creation.cone(radius=0.025, height=0.05, sections=8)
    add("nose", (12, 15), "center", "", _align(nose, head_c + 0.06 * fwd, r[15] + NOSE_TIP))
    for side, s in (("left", 0), ("right", 1)):
        collar, shoulder, elbow, wrist = (13, 16, 18, 20) if s == 0 else (14, 17, 19, 21)
        hip, knee, ankle, foot = (1, 4, 7, 10) if s == 0 else (2, 5, 8, 11)
        add(f"{side}_shoulder", (9, collar, shoulder), side, "arm", _capsule(r[collar], r[shoulder], 0.055))
        add(f"{side}_upper_arm", (collar, shoulder, elbow), side, "arm", _capsule(r[shoulder], r[elbow], 0.048))
        add(f"{side}_forearm", (shoulder, elbow, wrist), side, "arm", _capsule(r[elbow], r[wrist], 0.04))
        add(f"{side}_hand", (elbow, wrist), side, "arm", _capsule(r[wrist], seg[wrist, 1], 0.035, scale=(1.0, 0.55)))
        add(f"{side}_thigh", (0, hip, knee), side, "leg", _capsule(r[hip], r[knee], 0.075, count=(16, 8)))
        add(f"{side}_shin", (hip, knee, ankle), side, "leg", _capsule(r[knee], r[ankle], 0.055))
        heel = r[ankle] - 0.05 * fwd - 0.03 * up
        add(f"{side}_foot", (knee, ankle, foot), side, "leg",
            _capsule(heel, seg[foot, 1] - 0.02 * up, 0.04, scale=(1.1, 0.7), count=(10, 6)))

    parts = [p for p, _ in pieces]
    meshes = [m for _, m in pieces]
    vertices = snap(np.concatenate([m.vertices for m in meshes]), BODY_GRID)
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes])
    faces = np.concatenate([m.faces + o for m, o in zip(meshes, offsets[:-1])]).astype(np.int64)
    part = np.concatenate([np.full(len(m.vertices), i) for i, m in enumerate(meshes)])
    colors = _colors(vertices, part, parts, head_c, r)
    normals = snap(trimesh.Trimesh(vertices, faces, process=False).vertex_normals, BODY_GRID)
    return Body(vertices, faces, colors, part, parts, r, normals)


def _colors(vertices, part, parts, head_c, rest) -> np.ndarray:
    """Per-vertex colours: sides for limbs, chest/back for the torso, face/hair for the head."""
    colors = np.zeros((len(vertices), 3), np.uint8)
    for i, p in enumerate(parts):
        m = part == i
        v = vertices[m]
        if p.side == "left":
            c = np.broadcast_to(LEFT, v.shape).copy()
        elif p.side == "right":
            c = np.broadcast_to(RIGHT, v.shape).copy()
        elif p.name in ("head", "nose", "neck"):
            d = v - head_c
            face = (d[:, 2] > 0.02) & (d[:, 1] < 0.07)      # front of the head below the hairline
            c = np.where(face[:, None], SKIN, HAIR) if p.name == "head" else np.broadcast_to(SKIN, v.shape).copy()
        elif p.name == "pelvis":
            c = np.broadcast_to(PELVIS, v.shape).copy()
        else:   # torso: light chest, dark back, so front and back views differ at a glance
            front = v[:, 2] > rest[0, 2] + 0.0
            c = np.where(front[:, None], CHEST, BACK)
        if p.limb:   # darker hands and feet mark the extremities
            if p.name.endswith(("hand", "foot")):
                c = (c * 0.6).astype(np.uint8)
        colors[m] = c
    return colors
