"""Labelled anomalies of the paper's three kinds (App. "Anomaly Data Analysis"), for scoring the cleaning.

    skinning_error   wrong or inverted skin deformation. Only the tag is stored here ({"kind": swap | invert |
                     collapse, "limb": arm | leg, "side": left | right}); render/ applies it when skinning, so
                     the motion itself stays clean.
    data_quality     the motion looks normal overall but one body part moves disproportionately over a window:
                     an arm's excursion exaggerated, or a limb / the head jittering.
    mild_deviation   subtle unnatural poses over a window: a twisted foot, a knee twisted sideways or
                     backwards, an elbow bent the wrong way, a head tilted too far.

data_quality and mild_deviation edit the PoseTrack (so bones keep their lengths and the feet their footprints)
inside a window with smooth edges; params record the joints, the window (frames of the stored motion and
seconds) and the magnitude. Several of these kinds move no landmark that the paper's rules read (arm skinning
errors, exaggerated / jittering arms, a bent-back elbow): no magnitude makes the rules catch them, and the
cleaning study (studies/clean_rules.py, its VISIBILITY table) scores them as "not visible by construction".

Targeted anomalies (`targeted`), for the cleaning study only (the generated dataset never draws them, so its
bytes do not change), are aimed at one rule each, with a magnitude given by the caller, over the whole clip
("clip") or over a window drawn like the ones above ("window"):

    head_turn    the head turned about the neck (vertical axis of the chest), 30-90 deg     -> back-face
    head_pitch   the head nodded down (or up) about the neck                                  -> head pose
    toe_raise    the toe raised about the ankle; 90 deg points the foot up the shin           -> foot-knee
    knee_flip    the knee bent backwards by the magnitude (PoseTrack.knee_flip), the foot
                 following the shin (it keeps its angle to the shin)                          -> foot-knee
    lr_swap      left and right landmark labels exchanged (torso, legs or all), as a pose
                 estimator does on a back view; a tag only, applied to the landmarks          -> back-face
    back_view    a clean motion seen from another camera (a tag only: the view to render)    -> camera-facing

Walkthrough: notebooks/01_motion_data.ipynb, notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .. import skeleton as sk
from ..quaternion import swing_matrix
from ..render.cameras import VIEW_DIRECTIONS
from . import compose as C
from . import poses as P

TYPES = ("skinning_error", "data_quality", "mild_deviation")
SWAP_JOINT = {a: b for a, b in zip(sk.LEFT_JOINTS + sk.RIGHT_JOINTS, sk.RIGHT_JOINTS + sk.LEFT_JOINTS)}
ARM_JOINTS = {"left": [16, 18, 20], "right": [17, 19, 21]}
LEG_JOINTS = {"left": [4, 7, 10], "right": [5, 8, 11]}


def assign_types(n_base: int, rate: float, mix, seed: int) -> list[str | None]:
    """Which base clips carry which anomaly: exactly round(rate * n_base) clips, split by `mix` (largest
    remainder), on a seeded random subset. Returns a list of length n_base (None = clean)."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"anomaly_rate: expected a fraction in [0, 1], got {rate}")
    mix = np.asarray(mix, dtype=np.float64)
    if mix.shape != (3,) or (mix < 0).any() or mix.sum() <= 0:
        raise ValueError(f"anomaly_mix: expected 3 non-negative weights (skinning, data quality, mild), got {mix.tolist()}")
    total = int(round(rate * n_base))
    share = mix / mix.sum() * total
    counts = np.floor(share).astype(int)
    for i in np.argsort(-(share - counts), kind="stable")[: total - counts.sum()]:
        counts[i] += 1
    rng = np.random.default_rng([seed, 7919])
    chosen = rng.permutation(n_base)[:total]
    out: list[str | None] = [None] * n_base
    labels = [t for t, c in zip(TYPES, counts) for _ in range(c)]
    for idx, lab in zip(chosen, labels):
        out[int(idx)] = lab
    return out


def _window(rng, n: int, fps: int) -> tuple[int, int, np.ndarray]:
    length = int(rng.uniform(0.3, 0.7) * n)
    length = max(min(length, n - 2), 8)
    a = int(rng.integers(0, max(n - length, 1)))
    b = min(a + length, n - 1)
    env = C.envelope(n, min(0.3 * fps, length / 3), None, a, b)
    return a, b, env


def _rotate(d: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    return (P.rodrigues(axis, angle) @ d[..., None])[..., 0]


def apply(track: P.PoseTrack, kind: str, rng: np.random.Generator, fps: int = 20) -> tuple[P.PoseTrack, dict]:
    """Give `track` an anomaly of type `kind`; returns the (new) track and its params for metadata.json."""
    n = track.n
    if kind == "skinning_error":
        return track, {"kind": str(rng.choice(["swap", "invert", "collapse"])), "limb": str(rng.choice(["arm", "leg"])),
                       "side": str(rng.choice(P.SIDES))}
    t = track.copy()
    a, b, env = _window(rng, n, fps)
    side = str(rng.choice(P.SIDES))
    k = P.SIDES.index(side)
    params: dict = {"side": side, "window": [a, b - 1], "seconds": [round(a / fps, 2), round((b - 1) / fps, 2)]}
    if kind == "data_quality":
        sub = str(rng.choice(["exaggerate_arm", "jitter_arm", "jitter_leg", "jitter_head"]))
        if sub == "exaggerate_arm":
            m = float(rng.uniform(1.8, 3.0))
            rest_u, rest_f = P.REST_UPPER[side], P.REST_FORE[side]
            for name, rest in (("upper", rest_u), ("fore", rest_f)):
                d = getattr(t, name)[k]
                th = np.radians(P.angle_between(d, np.broadcast_to(rest, d.shape)))
                w = 1 + (m - 1) * env
                w = np.minimum(w, np.where(th > 1e-3, 2.8 / np.maximum(th, 1e-3), w))   # stay short of pi
                getattr(t, name)[k] = P.slerp_dir(np.broadcast_to(rest, d.shape), d, w)
                # a still arm has nothing to exaggerate: add a swinging excursion that grows with m
            swing = np.radians(25.0) * (m - 1) * env * np.sin(2 * np.pi * 1.5 * np.arange(n) / fps)
            t.upper[k] = _rotate(t.upper[k], np.tile([1.0, 0, 0], (n, 1)), swing)
            params.update(kind=sub, limb="arm", joints=ARM_JOINTS[side], magnitude=round(m, 3))
        else:
            amp = float(rng.uniform(8.0, 25.0))                                      # degrees
            noise = gaussian_filter1d(rng.standard_normal((n, 3)), 0.8, axis=0)
            noise = np.radians(amp) * noise / (np.abs(noise).max() + 1e-9) * env[:, None]
            if sub == "jitter_arm":
                for name in ("upper", "fore"):
                    d = getattr(t, name)[k]
                    d = _rotate(d, np.tile([1.0, 0, 0], (n, 1)), noise[:, 0])
                    getattr(t, name)[k] = _rotate(d, np.tile([0, 0, 1.0], (n, 1)), noise[:, 1])
                params.update(limb="arm", joints=ARM_JOINTS[side])
            elif sub == "jitter_leg":
                t.knee_out[k] += noise[:, 0] * 3.0
                params.update(limb="leg", joints=LEG_JOINTS[side][:1])
            else:
                t.neck += noise * 1.5
                params.update(limb="head", side="none", joints=[12, 15])
            params.update(kind=sub, magnitude=round(amp, 2))
        return t, params
    if kind != "mild_deviation":
        raise ValueError(f"anomaly kind: expected one of {TYPES}, got {kind!r}")
    sub = str(rng.choice(["twisted_foot", "twisted_knee", "elbow_hyperextension", "head_tilt"]))
    if sub == "twisted_foot":
        twist = float(rng.uniform(40, 110)) * float(rng.choice([-1, 1]))             # degrees, + = outwards
        raise_ = float(rng.uniform(0, 75))                                           # toe raised (degrees)
        fy, fp = t.foot_yaw[k], t.foot_pitch[k]
        bone = P.heading(fy) * np.cos(fp)[:, None] - np.array([0, 1.0, 0]) * np.sin(fp)[:, None]
        ankle = t.toe[k] - bone * P.FOOT_LENGTH[k]
        t.foot_yaw[k] = fy + P.SIDE_SIGN[side] * np.radians(twist) * env
        t.foot_pitch[k] = fp - np.radians(raise_) * env
        bone = P.heading(t.foot_yaw[k]) * np.cos(t.foot_pitch[k])[:, None] - np.array([0, 1.0, 0]) * np.sin(t.foot_pitch[k])[:, None]
        t.toe[k] = ankle + bone * P.FOOT_LENGTH[k]                                   # turn about the ankle
        params.update(kind=sub, joints=LEG_JOINTS[side][1:], magnitude=round(twist, 2), toe_raise_deg=round(raise_, 2))
    elif sub == "twisted_knee":
        ang = float(rng.uniform(60, 175))
        t.knee_out[k] += np.radians(ang) * env
        params.update(kind=sub, joints=LEG_JOINTS[side][:1], magnitude=round(ang, 2))
    elif sub == "elbow_hyperextension":
        over = float(rng.uniform(25, 70))
        up, fo = t.upper[k], t.fore[k]
        axis = np.cross(up, fo)
        weak = np.linalg.norm(axis, axis=-1) < 1e-3
        axis[weak] = np.array([1.0, 0, 0])
        theta = np.radians(P.angle_between(up, fo))
        t.fore[k] = _rotate(fo, axis, -(theta + np.radians(over)) * env)              # bend through straight
        params.update(kind=sub, joints=[ARM_JOINTS[side][1]], magnitude=round(over, 2))
    else:
        tilt = float(rng.uniform(20, 70))
        mode = str(rng.choice(["side", "forward", "back"]))
        rad = np.radians(tilt) * env
        if mode == "side":
            t.neck[:, 1] += rad * P.SIDE_SIGN[side]
        else:
            t.neck[:, 0] += rad if mode == "forward" else -rad
            params["side"] = "none"
        params.update(kind=sub, direction=mode, joints=[15], magnitude=round(tilt, 2))
    return t, params


def mirror_anomaly(anomaly: dict | None) -> dict | None:
    """The tag of a mirrored clip: sides and joint ids swapped."""
    if anomaly is None:
        return None
    params = dict(anomaly["params"])
    if params.get("side") in ("left", "right"):
        params["side"] = "right" if params["side"] == "left" else "left"
    if "joints" in params:
        params["joints"] = [SWAP_JOINT.get(j, j) for j in params["joints"]]
    return {"type": anomaly["type"], "params": params}


# --------------------------------------------------------------------------------------- targeted anomalies
TARGETED = ("head_turn", "head_pitch", "toe_raise", "knee_flip", "lr_swap", "back_view")
# the grades the cleaning study measures (degrees; for lr_swap which landmarks, for back_view which camera)
GRADES = {"head_turn": (30, 45, 60, 75, 90), "head_pitch": (15, 30, 45, 60), "toe_raise": (15, 30, 60, 90),
          "knee_flip": (10, 20, 40, 60), "lr_swap": ("torso", "legs", "all"), "back_view": ("east", "north", "west")}
SCOPES = ("clip", "window")
LR_GROUPS = {"torso": ("shoulder", "hip"), "legs": ("knee", "ankle", "foot"),
             "all": ("shoulder", "hip", "knee", "ankle", "foot", "ear")}


def window(rng: np.random.Generator, n: int, fps: int = 20) -> tuple[int, int, np.ndarray]:
    """An anomaly window as the generator draws it: 30-70 % of the n frames, smooth edges. -> (a, b, envelope (n,)),
    frames a..b-1 inside."""
    return _window(rng, n, fps)


def _foot_bone(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    return P.heading(yaw) * np.cos(pitch)[:, None] - np.array([0, 1.0, 0]) * np.sin(pitch)[:, None]


def _set_foot(t: P.PoseTrack, k: int, ankle: np.ndarray, bone: np.ndarray) -> None:
    """Point foot k along `bone` (n, 3) from `ankle`, keeping its heading (the pitch may pass the vertical)."""
    h = (bone * P.heading(t.foot_yaw[k])).sum(-1)
    t.foot_pitch[k] = np.arctan2(-bone[:, 1], h)
    t.toe[k] = ankle + _foot_bone(t.foot_yaw[k], t.foot_pitch[k]) * P.FOOT_LENGTH[k]


def knee_flip(t: P.PoseTrack, k: int, bend: np.ndarray) -> None:
    """Bend leg k's knee backwards by `bend` (n,) radians (0 = as generated), in place, the foot following the shin.

    The hip stays; the ankle comes towards it until thigh and shin make 180 deg + bend, the knee pole is
    reversed (PoseTrack.knee_flip = 1 where bend > 0), and the foot turns with the shin (the minimal rotation
    taking the generated shin onto the bent one), about the new ankle."""
    on = np.asarray(bend) > 1e-4
    if not on.any():
        return
    J0 = P.build_joints(t)
    l1, l2 = P.L[P.KNEE[k]], P.L[P.ANKLE[k]]
    hip = J0[:, P.HIP[k]]
    u = J0[:, P.ANKLE[k]] - hip
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    d = np.sqrt(l1 ** 2 + l2 ** 2 + 2 * l1 * l2 * np.cos(bend))          # law of cosines, interior pi - bend
    ankle = np.where(on[:, None], hip + u * np.minimum(d, 0.999 * (l1 + l2))[:, None], J0[:, P.ANKLE[k]])
    pole = -P.heading(t.foot_yaw[k] + P.SIDE_SIGN[P.SIDES[k]] * t.knee_out[k])
    knee, ankle, _ = P._two_bone(hip, ankle, l1, l2, pole)
    R = swing_matrix(J0[:, P.ANKLE[k]] - J0[:, P.KNEE[k]], ankle - knee)
    bone = (R @ _foot_bone(t.foot_yaw[k], t.foot_pitch[k])[..., None])[..., 0]
    old = t.copy()
    _set_foot(t, k, ankle, bone)
    for name in ("toe", "foot_pitch"):
        getattr(t, name)[k] = np.where(on[:, None] if name == "toe" else on, getattr(t, name)[k], getattr(old, name)[k])
    t.knee_flip[k] = on.astype(np.float64)


def targeted(track: P.PoseTrack, kind: str, magnitude, scope: str = "clip", side: str = "left",
             rng: np.random.Generator | None = None, fps: int = 20) -> tuple[P.PoseTrack, dict]:
    """A rule-aimed anomaly (TARGETED) of a given magnitude over the whole clip or a drawn window.

    magnitude: degrees for head_turn / head_pitch (negative = up) / toe_raise / knee_flip, a LR_GROUPS key
    for lr_swap, a camera name for back_view. Returns (new track, params) with params["window"] = [a, b - 1]
    (frames of the track) and "scope"; lr_swap and back_view return the track unchanged (they act on landmarks
    and on the camera)."""
    if kind not in TARGETED:
        raise ValueError(f"targeted anomaly: expected one of {TARGETED}, got {kind!r}")
    if scope not in SCOPES:
        raise ValueError(f"targeted anomaly scope: expected one of {SCOPES}, got {scope!r}")
    if side not in P.SIDES:
        raise ValueError(f"targeted anomaly side: expected one of {P.SIDES}, got {side!r}")
    n = track.n
    if scope == "clip":
        a, b, env = 0, n, np.ones(n)
    else:
        a, b, env = _window(rng if rng is not None else np.random.default_rng(0), n, fps)
    params = {"kind": kind, "scope": scope, "side": side, "window": [int(a), int(b - 1)], "magnitude": magnitude}
    t = track.copy()
    k = P.SIDES.index(side)
    if kind in ("head_turn", "head_pitch", "toe_raise", "knee_flip"):
        rad = np.radians(float(magnitude)) * env
    if kind == "head_turn":
        t.neck[:, 2] += P.SIDE_SIGN[side] * rad                                     # + turns to the left
        params["joints"] = [15]
    elif kind == "head_pitch":
        t.neck[:, 0] += rad                                                          # + nods down
        params.update(side="none", joints=[15])
    elif kind == "toe_raise":
        bone = _foot_bone(t.foot_yaw[k], t.foot_pitch[k])
        ankle = t.toe[k] - bone * P.FOOT_LENGTH[k]
        t.foot_pitch[k] = t.foot_pitch[k] - rad
        t.toe[k] = ankle + _foot_bone(t.foot_yaw[k], t.foot_pitch[k]) * P.FOOT_LENGTH[k]   # about the ankle
        params["joints"] = [LEG_JOINTS[side][2]]
    elif kind == "knee_flip":
        knee_flip(t, k, rad)
        params["joints"] = LEG_JOINTS[side]
    elif kind == "lr_swap":
        if magnitude not in LR_GROUPS:
            raise ValueError(f"lr_swap magnitude: expected one of {tuple(LR_GROUPS)}, got {magnitude!r}")
        params["side"] = "none"
    else:
        if magnitude not in VIEW_DIRECTIONS:
            raise ValueError(f"back_view magnitude: expected a camera of {tuple(VIEW_DIRECTIONS)}, got {magnitude!r}")
        params.update(side="none", window=[0, n - 1])
    return t, params
