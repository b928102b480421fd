"""The paper's automated cleaning geometry (App. "Automated Video Data Cleaning"), on 3D landmarks.

A video is sampled at N = 12 uniform frames; each frame's landmarks L (K, 3) go through three rules:

  back-face   v_body = 1/2 ((R_sh - L_sh) + (R_hip - L_hip)), v_face = nose - mid_shoulder,
              theta_bf = angle(v_body, v_face), valid if theta_bf <= theta_0 = 20 deg
  head pose   v_head = nose - mid_shoulder, theta_head = angle(v_head, e_y), valid if <= theta_1 = 30 deg
  foot-knee   theta_fk = angle(hip - knee, foot - ankle) per side, valid if in [75, 180] deg on both sides
              (an angle between two vectors is at most 180 deg, so the upper bound can never be exceeded: the
              rule only checks theta_fk >= 75 deg)

a frame is valid when all three hold (the text says "four constraints" and lists three; there are three), and
the video is kept when P(v) = (1/N) sum_i 1[B_i and H_i and F_i] >= rho = 0.7.

The back-face rule as written cannot work: v_body is the shoulder/hip line, a sideways vector, while v_face
points up and forward, so on a normal upright frame the angle is close to 90 degrees and the rule rejects
almost every frame (docs/paper_notes.md#backface; measured in notebooks/03_cleaning_geometry.ipynb). The corrected reading
compares what the rule evidently means to compare, the body's facing with the face's facing:

  n_body = cross(torso_up, v_body)   (torso_up = mid_shoulder - mid_hip; forward for an upright body)
  v_face_h = v_face without its component along torso_up   (where the nose points, seen from above the torso)
  theta_bf = angle(n_body, v_face_h) <= theta_0

so a frame fails when the face looks away from the chest: landmarks whose left and right were swapped (as a
pose estimator does on a back view) give 180 deg, and a head turned about the neck. The turn is seen only in
part: the nose is placed from the head bone, and a turn about the neck moves that bone only through its ~17 deg
forward lean, so on the generator's skeleton a 30 / 45 / 60 / 90 deg turn measures about 9 / 14-17 / 20 / 29 deg
and the rule needs a turn of about 60-90 deg to fail (measured by studies/clean_rules.py, notebook 03).

A third reading, "camera": the paper's appendix introduces the rules as "body orientation consistency", which can
also mean the body faces the camera: theta_bf = angle(n_body levelled, e_z), e_z pointing from the subject to
the camera in camera space, valid if <= theta_0. It rejects side and back views of a clean motion (rotation
about the vertical is the only thing it measures), where the other two readings, being 3D and
rotation-invariant, give a back view the same angles as a front view. `backface_rule` picks "literal",
"corrected" or "camera".

The head rule is consistent but its threshold does not fit 3D landmarks: the nose sits ~10 cm in front of the
neck, so on an upright, neutral head nose - mid_shoulder is already 25-40 degrees from vertical (measured on
the skeleton, the mesh and MediaPipe in notebooks/03) and the rule rejects most normal frames. `head_rule`
"ears" measures the head's own axis instead, v_head = mid_ear - mid_shoulder (the ears sit above the neck),
which is near vertical for a neutral head and tilts with it; "literal" is the paper's nose vector.

Landmarks: (N, K, 3) in a y-up frame (camera space of a horizontal camera, or world), names in LANDMARKS.
Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import numpy as np

LANDMARKS = ("nose", "left_shoulder", "right_shoulder", "left_hip", "right_hip", "left_knee", "right_knee",
             "left_ankle", "right_ankle", "left_foot", "right_foot", "left_ear", "right_ear")
IDX = {n: i for i, n in enumerate(LANDMARKS)}
E_Y = np.array([0.0, 1.0, 0.0])
E_Z = np.array([0.0, 0.0, 1.0])        # towards the camera, in camera space
BACKFACE_RULES = ("literal", "corrected", "camera")
HEAD_RULES = ("literal", "ears")


def check_landmarks(L: np.ndarray) -> np.ndarray:
    L = np.asarray(L, dtype=np.float64)
    if L.ndim != 3 or L.shape[1:] != (len(LANDMARKS), 3):
        raise ValueError(f"landmarks: expected (N, {len(LANDMARKS)}, 3) with names {LANDMARKS}, got {L.shape}")
    return L


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees between vectors a and b (..., 3); NaN where either has zero length."""
    na, nb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = (a * b).sum(-1) / (na * nb)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _g(L, name):
    return L[:, IDX[name]]


def body_vectors(L: np.ndarray) -> dict[str, np.ndarray]:
    """The vectors the rules use, each (N, 3)."""
    L = check_landmarks(L)
    mid_sh = (_g(L, "left_shoulder") + _g(L, "right_shoulder")) / 2
    mid_hip = (_g(L, "left_hip") + _g(L, "right_hip")) / 2
    v_back = _g(L, "right_shoulder") - _g(L, "left_shoulder")
    v_hip = _g(L, "right_hip") - _g(L, "left_hip")
    v_body = (v_back + v_hip) / 2                                          # paper: "body orientation vector"
    v_face = _g(L, "nose") - mid_sh                                        # paper: face direction (= v_head)
    v_head_ears = (_g(L, "left_ear") + _g(L, "right_ear")) / 2 - mid_sh   # corrected head axis
    torso_up = mid_sh - mid_hip
    up = torso_up / np.maximum(np.linalg.norm(torso_up, axis=-1, keepdims=True), 1e-9)
    n_body = np.cross(up, v_body)                                          # corrected: the chest's normal
    v_face_h = v_face - (v_face * up).sum(-1, keepdims=True) * up         # corrected: nose direction, level
    return dict(mid_shoulder=mid_sh, mid_hip=mid_hip, v_body=v_body, v_face=v_face, torso_up=torso_up,
                n_body=n_body, v_face_h=v_face_h, v_head_ears=v_head_ears)


def frame_angles(L: np.ndarray) -> dict[str, np.ndarray]:
    """Every rule's angle per frame (degrees): backface_literal, backface_corrected, backface_camera (needs
    camera-space landmarks), head_literal, head_ears (N,), foot_knee (N, 2)."""
    v = body_vectors(L)
    fk = np.stack([angle_deg(_g(L, f"{s}_hip") - _g(L, f"{s}_knee"), _g(L, f"{s}_foot") - _g(L, f"{s}_ankle"))
                   for s in ("left", "right")], axis=-1)
    n_level = v["n_body"] * np.array([1.0, 0.0, 1.0])                  # the chest's facing, seen from above
    return dict(backface_literal=angle_deg(v["v_body"], v["v_face"]),
                backface_corrected=angle_deg(v["n_body"], v["v_face_h"]),
                backface_camera=angle_deg(n_level, E_Z),
                head_literal=angle_deg(v["v_face"], E_Y),
                head_ears=angle_deg(v["v_head_ears"], E_Y),
                foot_knee=fk)


def frame_validity(angles: dict, cfg, detected: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Boolean B, H, F and valid (N,) from frame_angles; NaN angles (or undetected frames) are invalid."""
    if cfg.backface_rule not in BACKFACE_RULES:
        raise ValueError(f"clean.backface_rule: expected one of {BACKFACE_RULES}, got {cfg.backface_rule!r}")
    if cfg.head_rule not in HEAD_RULES:
        raise ValueError(f"clean.head_rule: expected one of {HEAD_RULES}, got {cfg.head_rule!r}")
    lo, hi = cfg.foot_knee_range_deg
    with np.errstate(invalid="ignore"):
        B = angles[f"backface_{cfg.backface_rule}"] <= cfg.theta_backface_deg
        H = angles[f"head_{cfg.head_rule}"] <= cfg.theta_head_deg
        F = ((angles["foot_knee"] >= lo) & (angles["foot_knee"] <= hi)).all(-1)
    if detected is not None:
        B, H, F = B & detected, H & detected, F & detected
    return dict(B=B, H=H, F=F, valid=B & H & F)


def video_ratio(valid: np.ndarray) -> float:
    """P(v) = (1/N) sum_i 1[valid_i]."""
    valid = np.asarray(valid, dtype=bool)
    if valid.size == 0:
        raise ValueError("video_ratio: no frames")
    return float(valid.mean())


def judge(L: np.ndarray, cfg, detected: np.ndarray | None = None) -> dict:
    """Rules on one video's N landmark frames: per-rule ratios, P(v) and the keep decision (P(v) >= rho)."""
    a = frame_angles(L)
    ok = frame_validity(a, cfg, detected)
    ratios = {k: video_ratio(v) for k, v in ok.items()}
    return dict(angles=a, valid=ok, ratios=ratios, P=ratios["valid"], keep=ratios["valid"] >= cfg.rho)


def sample_indices(T: int, N: int = 12) -> np.ndarray:
    """N frames spread uniformly over T (paper: N = 12)."""
    if T < 1:
        raise ValueError(f"video has {T} frames; expected at least 1")
    return np.round(np.linspace(0, T - 1, N)).astype(np.int64)
