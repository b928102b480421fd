"""Pose channels and the builder that turns them into joint positions on the uniform HumanML3D skeleton.

An action writes a `PoseTrack`: per-frame channels a person would describe (pelvis path and heading, spine
bend, head tilt, where each arm points, where each foot stands). `build_joints` turns it into (T, 22, 3)
positions with every bone at its uniform length (skeleton.BONE_LENGTHS):

    torso   parent-child FK (like skeleton.fk_hierarchical) from natural bone directions of a standing adult
    arms    upper arm and forearm directions in the chest frame
    legs    analytic two-bone IK from the hip to the ankle, knee towards a pole; the foot bone from its toe

Feet are given by their toe point on the ground, so a planted foot is exactly still and never below the floor
(no skating, no penetration by construction; checks.py measures it). Angles are radians; +Y up, the body
faces +Z at yaw 0, the subject's left is +X, a positive yaw turns the body left (counter-clockwise from
above). Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .. import skeleton as sk
from ..rotations import rodrigues, rot_x, rot_y, rot_z  # noqa: F401  (P.rot_y, P.rodrigues: synth modules use them)
from ..rotations import unit as _unit

L = sk.BONE_LENGTHS
SIDES = ("left", "right")
SIDE_SIGN = {"left": 1.0, "right": -1.0}          # +X is the subject's left
HIP = (1, 2)
KNEE = (4, 5)
ANKLE = (7, 8)
TOE = (10, 11)
COLLAR = (13, 14)
SHOULDER = (16, 17)
ELBOW = (18, 19)
WRIST = (20, 21)


# Natural directions of the torso bones of an upright adult facing +Z (rounded from SMPL's template, the body
# HumanML3D's uniform skeleton comes from): the hips sit below the pelvis, the spine curves, the head is above
# and a little in front of the neck. Raw HumanML3D offsets point the head and shoulders elsewhere (RAW_OFFSETS).
TORSO_DIRS = {
    1: _unit([0.56, -0.82, -0.05]), 2: _unit([-0.56, -0.82, -0.05]),     # pelvis -> hips
    3: _unit([0.0, 0.985, -0.17]), 6: _unit([0.0, 0.995, 0.10]), 9: _unit([0.0, 0.97, 0.24]),
    12: _unit([0.0, 0.97, 0.22]), 15: _unit([0.0, 0.95, 0.30]),         # neck, head
    13: _unit([0.50, 0.85, 0.10]), 14: _unit([-0.50, 0.85, 0.10]),      # spine3 -> collars
    16: _unit([0.98, -0.08, 0.10]), 17: _unit([-0.98, -0.08, 0.10]),    # collars -> shoulders
}
LEG_LENGTH = np.array([L[4] + L[7], L[5] + L[8]])            # hip -> ankle when straight, left / right
FOOT_LENGTH = np.array([L[10], L[11]])
HIP_DROP = float(-TORSO_DIRS[1][1] * L[1])                   # pelvis above the hips
STANCE_PITCH = np.radians(20.0)                              # foot bone below horizontal when flat (real clip)
ANKLE_HEIGHT = FOOT_LENGTH * np.sin(STANCE_PITCH)            # ankle above the floor, foot flat
STAND_HEIGHT = float(HIP_DROP + ANKLE_HEIGHT.mean() + 0.985 * LEG_LENGTH.min())   # pelvis, knees nearly straight


# ---------------------------------------------------------------------------------------------- rotations
def body_rot(flex, lateral, twist) -> np.ndarray:
    """Rotation of a trunk segment: twist left about Y, bend forward (flex) and bend to the left (lateral). (n, 3, 3)."""
    return rot_y(twist) @ rot_x(flex) @ rot_z(-np.asarray(lateral))


def heading(yaw) -> np.ndarray:
    """Unit horizontal forward vector for a yaw (n,) -> (n, 3)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    return np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], -1)


def arm_dir(elev, azim, side: str) -> np.ndarray:
    """A limb direction in the chest frame: elev = angle up from hanging straight down (0 down, pi/2 level,
    pi overhead), azim = 0 straight ahead, pi/2 out to that arm's side, pi behind. Broadcasts -> (..., 3)."""
    elev, azim = np.broadcast_arrays(np.asarray(elev, float), np.asarray(azim, float))
    s = SIDE_SIGN[side]
    return np.stack([np.sin(elev) * np.sin(azim) * s, -np.cos(elev), np.sin(elev) * np.cos(azim)], -1)


def slerp_dir(a: np.ndarray, b: np.ndarray, w) -> np.ndarray:
    """Blend unit directions a -> b with weights w (n,) along the great circle. (n, 3)."""
    a, b = _unit(np.broadcast_to(a, np.broadcast_shapes(np.shape(a), np.shape(b)))), _unit(b)
    w = np.asarray(w, float)[..., None]
    dot = np.clip((a * b).sum(-1, keepdims=True), -1.0, 1.0)
    th = np.arccos(dot)
    small = th < 1e-6
    sin = np.where(small, 1.0, np.sin(th))
    out = np.where(small, a + w * (b - a), (np.sin((1 - w) * th) * a + np.sin(w * th) * b) / sin)
    return _unit(out)


def angle_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angle in degrees between vectors (..., 3)."""
    c = (u * v).sum(-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1) + 1e-12)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


# ---------------------------------------------------------------------------------------------- the track
REST_UPPER = {s: arm_dir(0.12, np.pi / 2, s) for s in SIDES}                 # arms hang, a little out
REST_FORE = {s: _unit(arm_dir(0.12, np.pi / 2, s) + np.array([0, 0, 0.28])) for s in SIDES}   # elbow soft


@dataclass
class PoseTrack:
    """Everything `build_joints` needs, one row per frame (n frames). Index 0 of a side axis = left, 1 = right."""
    root: np.ndarray            # (n, 3) pelvis position, world
    yaw: np.ndarray             # (n,) body heading
    pelvis: np.ndarray          # (n, 3) pelvis flex (forward tilt), lateral, twist relative to yaw
    spine: np.ndarray           # (n, 3) total spine flex, lateral bend (to the left +), twist (chest left +)
    neck: np.ndarray            # (n, 3) head flex (nod down +), lateral tilt, turn
    upper: np.ndarray           # (2, n, 3) upper-arm directions, chest frame
    fore: np.ndarray            # (2, n, 3) forearm directions, chest frame
    toe: np.ndarray             # (2, n, 3) toe points, world
    foot_yaw: np.ndarray        # (2, n) foot headings
    foot_pitch: np.ndarray      # (2, n) foot bone below horizontal (STANCE_PITCH when flat)
    knee_out: np.ndarray = field(default=None)   # (2, n) knee pole turned outwards from the foot heading
    knee_flip: np.ndarray = field(default=None)  # (2, n) 1 = knee bends backwards (anomalies only)

    def __post_init__(self):
        n = len(self.yaw)
        if self.knee_out is None:
            self.knee_out = np.zeros((2, n))
        if self.knee_flip is None:
            self.knee_flip = np.zeros((2, n))

    @property
    def n(self) -> int:
        return len(self.yaw)

    def copy(self) -> "PoseTrack":
        return PoseTrack(**{k: np.array(v, copy=True) for k, v in self.__dict__.items()})

    def frames(self, idx) -> "PoseTrack":
        """The sub-track at frame indices idx."""
        ax1 = ("upper", "fore", "toe", "foot_yaw", "foot_pitch", "knee_out", "knee_flip")
        return PoseTrack(**{k: (v[:, idx] if k in ax1 else v[idx]) for k, v in self.__dict__.items()})

    @staticmethod
    def concat(tracks: list["PoseTrack"]) -> "PoseTrack":
        ax = {"upper": 1, "fore": 1, "toe": 1, "foot_yaw": 1, "foot_pitch": 1, "knee_out": 1, "knee_flip": 1}
        return PoseTrack(**{k: np.concatenate([getattr(t, k) for t in tracks], axis=ax.get(k, 0))
                            for k in tracks[0].__dict__})


def standing(n: int, pos=(0.0, 0.0), yaw: float = 0.0, width: float = 0.11, height: float | None = None) -> PoseTrack:
    """A person standing still for n frames at XZ `pos` facing `yaw`, feet `width` from the midline."""
    yaw_a = np.full(n, float(yaw))
    root = np.zeros((n, 3))
    root[:, 0], root[:, 2] = pos
    root[:, 1] = STAND_HEIGHT if height is None else height
    toe = np.stack([stance_toe(root[:, [0, 2]], yaw_a, width, s) for s in SIDES])
    zeros3 = np.zeros((n, 3))
    return PoseTrack(root=root, yaw=yaw_a, pelvis=zeros3.copy(), spine=zeros3.copy(), neck=zeros3.copy(),
                     upper=np.stack([np.tile(REST_UPPER[s], (n, 1)) for s in SIDES]),
                     fore=np.stack([np.tile(REST_FORE[s], (n, 1)) for s in SIDES]),
                     toe=toe, foot_yaw=np.tile(yaw_a, (2, 1)) + np.array([[0.12], [-0.12]]),
                     foot_pitch=np.full((2, n), STANCE_PITCH))


def stance_toe(xz: np.ndarray, yaw: np.ndarray, width: float, side: str, forward: float = 0.0) -> np.ndarray:
    """Toe point on the floor for a foot standing `width` to the side of the body point xz (n, 2). -> (n, 3)."""
    i = SIDES.index(side)
    f = heading(yaw)
    lat = np.stack([f[:, 2], np.zeros_like(yaw), -f[:, 0]], -1) * SIDE_SIGN[side]   # left of forward = +X at yaw 0
    out = np.zeros((len(yaw), 3))
    out[:, 0], out[:, 2] = xz[:, 0], xz[:, 1]
    width = np.asarray(width, dtype=np.float64).reshape(-1, 1) if np.ndim(width) else width
    # the toe is a foot length ahead of the ankle, which sits under the hip (a touch behind the pelvis)
    return out + lat * width + f * (FOOT_LENGTH[i] * np.cos(STANCE_PITCH) - 0.03 + forward)


# ---------------------------------------------------------------------------------------------- the builder
def _two_bone(hip: np.ndarray, ankle: np.ndarray, l1: float, l2: float, pole: np.ndarray):
    """Knee position for a leg hip -> ankle with thigh l1, shin l2, bending towards `pole`. Reach is clamped."""
    d_vec = ankle - hip
    d = np.linalg.norm(d_vec, axis=-1, keepdims=True)
    dc = np.clip(d, abs(l1 - l2) + 1e-3, (l1 + l2) * 0.9995)
    u = d_vec / np.maximum(d, 1e-9)
    ankle = hip + u * dc                                                  # unreachable targets come closer
    a = (l1 ** 2 - l2 ** 2 + dc ** 2) / (2 * dc)
    h = np.sqrt(np.maximum(l1 ** 2 - a ** 2, 0.0))
    perp = pole - (pole * u).sum(-1, keepdims=True) * u
    perp = perp / np.maximum(np.linalg.norm(perp, axis=-1, keepdims=True), 1e-9)
    return hip + a * u + h * perp, ankle, (d[..., 0] - dc[..., 0])


def build_joints(t: PoseTrack, return_overreach: bool = False):
    """PoseTrack (n frames) -> joint positions (n, 22, 3) on the uniform skeleton.

    The torso follows parent-child FK (skeleton.fk_hierarchical's convention, world = parent world @ local)
    with TORSO_DIRS * bone length as offsets; arms and legs are placed from their directions / targets.
    With return_overreach, also the (2, n) distance each ankle target lay beyond the leg's reach (0 = reached).
    """
    n = t.n
    J = np.zeros((n, sk.N_JOINTS, 3))
    R0 = rot_y(t.yaw) @ body_rot(t.pelvis[:, 0], t.pelvis[:, 1], t.pelvis[:, 2])      # (n, 3, 3) pelvis
    J[:, 0] = t.root
    for i in HIP + (3,):
        J[:, i] = t.root + R0 @ (TORSO_DIRS[i] * L[i])
    # the spine bend is shared by spine1/2/3 (30/35/35 %)
    R = R0
    for i, child, w in ((3, 6, 0.30), (6, 9, 0.35), (9, None, 0.35)):
        R = R @ body_rot(w * t.spine[:, 0], w * t.spine[:, 1], w * t.spine[:, 2])
        if child is not None:
            J[:, child] = J[:, i] + R @ (TORSO_DIRS[child] * L[child])
    chest = R
    J[:, 12] = J[:, 9] + chest @ (TORSO_DIRS[12] * L[12])
    Rh = chest @ body_rot(t.neck[:, 0], t.neck[:, 1], t.neck[:, 2])
    J[:, 15] = J[:, 12] + Rh @ (TORSO_DIRS[15] * L[15])
    for k, s in enumerate(SIDES):
        J[:, COLLAR[k]] = J[:, 9] + chest @ (TORSO_DIRS[COLLAR[k]] * L[COLLAR[k]])
        J[:, SHOULDER[k]] = J[:, COLLAR[k]] + chest @ (TORSO_DIRS[SHOULDER[k]] * L[SHOULDER[k]])
        J[:, ELBOW[k]] = J[:, SHOULDER[k]] + (chest @ _unit(t.upper[k])[..., None])[..., 0] * L[ELBOW[k]]
        J[:, WRIST[k]] = J[:, ELBOW[k]] + (chest @ _unit(t.fore[k])[..., None])[..., 0] * L[WRIST[k]]
    over = np.zeros((2, n))
    for k in range(2):
        fdir = heading(t.foot_yaw[k])
        cp, sp = np.cos(t.foot_pitch[k])[:, None], np.sin(t.foot_pitch[k])[:, None]
        bone = fdir * cp - np.array([0.0, 1.0, 0.0]) * sp                # ankle -> toe
        ankle = t.toe[k] - bone * FOOT_LENGTH[k]
        pole = heading(t.foot_yaw[k] + SIDE_SIGN[SIDES[k]] * t.knee_out[k])
        pole = pole * (1 - 2 * t.knee_flip[k])[:, None]
        knee, ankle_r, over[k] = _two_bone(J[:, HIP[k]], ankle, L[KNEE[k]], L[ANKLE[k]], pole)
        J[:, KNEE[k]], J[:, ANKLE[k]] = knee, ankle_r
        J[:, TOE[k]] = ankle_r + bone * FOOT_LENGTH[k]
    return (J, over) if return_overreach else J


def limit_pelvis_height(t: PoseTrack, margin: float = 0.995, smooth: float = 1.5) -> PoseTrack:
    """Lower the pelvis where a leg could not reach its ankle target, smoothly, so planted feet stay planted."""
    out = t.copy()
    for _ in range(3):
        R0 = rot_y(out.yaw) @ body_rot(out.pelvis[:, 0], out.pelvis[:, 1], out.pelvis[:, 2])
        lim = np.full(t.n, np.inf)
        for k in range(2):
            hip_off = (R0 @ (TORSO_DIRS[HIP[k]] * L[HIP[k]]))
            fdir = heading(out.foot_yaw[k])
            bone = fdir * np.cos(out.foot_pitch[k])[:, None] - np.array([0, 1.0, 0]) * np.sin(out.foot_pitch[k])[:, None]
            ankle = out.toe[k] - bone * FOOT_LENGTH[k]
            hxz = out.root + hip_off
            dxz2 = (hxz[:, 0] - ankle[:, 0]) ** 2 + (hxz[:, 2] - ankle[:, 2]) ** 2
            r = LEG_LENGTH[k] * margin
            lim = np.minimum(lim, ankle[:, 1] - hip_off[:, 1] + np.sqrt(np.maximum(r ** 2 - dxz2, 0.0)))
        y = np.minimum(out.root[:, 1], lim)
        if np.all(y >= out.root[:, 1] - 1e-9):
            break
        y = np.minimum(gaussian_filter1d(y, smooth, mode="nearest") - 0.002, y)
        out.root[:, 1] = np.minimum(y, lim)
    return out


# ---------------------------------------------------------------------------------------------- arm IK
SHOULDER_C = {s: TORSO_DIRS[COLLAR[k]] * L[COLLAR[k]] + TORSO_DIRS[SHOULDER[k]] * L[SHOULDER[k]]
              for k, s in enumerate(SIDES)}          # shoulder relative to spine3, chest frame


def reach(side: str, target: np.ndarray, pole) -> tuple[np.ndarray, np.ndarray]:
    """Arm IK in the chest frame: upper-arm and forearm directions putting the wrist at `target` (n, 3),
    relative to spine3; the elbow bends towards `pole` (3,) or (n, 3)."""
    k = SIDES.index(side)
    l1, l2 = L[ELBOW[k]], L[WRIST[k]]
    sh = SHOULDER_C[side]
    target = np.atleast_2d(target)
    pole = np.broadcast_to(np.asarray(pole, float), target.shape)
    elbow, wrist, _ = _two_bone(np.broadcast_to(sh, target.shape), target, l1, l2, pole)
    return _unit(elbow - sh), _unit(wrist - elbow)
