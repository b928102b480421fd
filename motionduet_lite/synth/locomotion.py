"""Locomotion actions: walk, jog, run, sneak, side-step, walk backwards, hop, turn, spin, march.

Each is make(ctx, params, n) -> PoseTrack on top of compose.locomote (footstep planning); params come from
actions.py. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np

from . import compose as C
from . import poses as P

PI = np.pi


def turn_profile(p: dict, n: int, fps: int) -> np.ndarray | None:
    """Yaw rate (rad/s) for a path: curve = steady over the middle, turn = concentrated, circle = all along."""
    if p.get("path", "straight") == "straight" or not p.get("angle"):
        return None
    sign = 1.0 if p["turn"] == "left" else -1.0
    total = np.radians(p["angle"]) * sign
    t = np.arange(n, dtype=np.float64)
    if p["path"] == "turn":
        shape = C.bump(n, 0.5 * n, min(1.6 * fps * max(p["angle"] / 90, 0.7), 0.8 * n))
    elif p["path"] == "curve":
        shape = C.envelope(n, 0.25 * n, 0.25 * n, 0.1 * n, 0.9 * n)
    else:
        shape = C.envelope(n, 0.15 * n, 0.15 * n, 0.05 * n, 0.92 * n)
    return total * shape / (shape.sum() / fps)


def gait_action(gait_fn):
    """An action that runs compose.locomote with the Gait gait_fn(ctx, params) builds, along the params' path."""
    def make(ctx, p, n):
        g = gait_fn(ctx, p)
        tr = C.locomote(ctx, n, g, turn_profile(p, n, ctx.fps))
        ctx.advance(tr)
        return tr
    return make


def walk_gait(ctx, p):
    """Walking: cadence and stride grow with speed; double support (duty > 0.5)."""
    v = p["speed_mps"]
    return C.Gait(speed=v, cadence=1.45 + 0.45 * v, lift=0.09 + 0.02 * v, arm_swing=0.2 + 0.2 * v,
                  bob=0.015 + 0.01 * v, lean=0.04)


def jog_gait(ctx, p):
    """Jogging: short flight phases, elbows bent."""
    v = p["speed_mps"]
    return C.Gait(speed=v, cadence=2.5 + 0.1 * v, duty=0.42, lift=0.14, bob=0.025, lean=0.12, arm_swing=0.45,
                  elbow=1.3, accel=1.0)


def run_gait(ctx, p):
    """Running: long flight phases, forward lean, strong arm swing."""
    v = p["speed_mps"]
    return C.Gait(speed=v, cadence=2.7 + 0.1 * v, duty=0.34, lift=0.22, bob=0.03, lean=0.2, arm_swing=0.65,
                  elbow=1.35, accel=1.2)


def sneak(ctx, p, n):
    """Sneaking: slow, crouched, leaning forward, hands held up in front."""
    v = p["speed_mps"]
    g = C.Gait(speed=v, cadence=1.2 + 0.4 * v, duty=0.7, lift=0.13, bob=0.01, crouch=0.15, lean=0.45,
               arm_swing=0.05, elbow=0.3, accel=1.0)
    tr = C.locomote(ctx, n, g, turn_profile(p, n, ctx.fps))
    w = C.envelope(n, 0.6 * ctx.fps)
    for s in P.SIDES:                                   # hands held up in front, elbows bent
        C.pose_arm(tr, s, P.arm_dir(0.5, 0.5, s), P._unit(P.arm_dir(1.9, 0.2, s)), w)
    tr.neck[:, 0] -= 0.25 * w                           # head up against the forward lean
    ctx.advance(tr)
    return tr


def side_step(ctx, p, n):
    """Side-stepping to params['direction'] (left = +X at yaw 0), wide stance, body facing forward."""
    v = p["speed_mps"]
    g = C.Gait(speed=v, cadence=1.9 + 0.6 * v, duty=0.66, lift=0.07, width=0.17, bob=0.012, lean=0.02,
               arm_swing=0.04, direction=PI / 2 if p["direction"] == "left" else -PI / 2, accel=0.6)
    tr = C.locomote(ctx, n, g)
    ctx.advance(tr)
    return tr


def walk_backward(ctx, p, n):
    """Walking backwards (path direction = body heading + pi)."""
    v = p["speed_mps"]
    g = C.Gait(speed=v, cadence=1.5 + 0.4 * v, duty=0.64, lift=0.08, bob=0.012, lean=-0.02, arm_swing=0.15,
               direction=PI)
    tr = C.locomote(ctx, n, g, turn_profile(p, n, ctx.fps))
    ctx.advance(tr)
    return tr


def hop(ctx, p, n):
    """Hopping forward on both feet together, or on one foot with the other held up behind."""
    v = p["speed_mps"]
    if p["side"] == "both":
        g = C.Gait(speed=v, cadence=1.7, duty=0.5, lift=0.12, bob=0.05, hop="both", lean=0.1, arm_swing=0.5,
                   accel=0.6)
    else:
        g = C.Gait(speed=v, cadence=2.0, duty=0.48, lift=0.08, bob=0.035, hop=p["side"], lean=0.08,
                   arm_swing=0.1, accel=0.6)
    tr = C.locomote(ctx, n, g)
    if p["side"] != "both":                             # arms out for balance
        w = C.envelope(n, 0.5 * ctx.fps)
        for s in P.SIDES:
            C.pose_arm(tr, s, P.arm_dir(0.9, 1.3, s), P.arm_dir(1.1, 1.0, s), w)
    ctx.advance(tr)
    return tr


def turn(ctx, p, n):
    """Turning on the spot by params['angle'] degrees (also the spin action: 360 or 720 degrees)."""
    sign = 1.0 if p["turn"] == "left" else -1.0
    rate = np.radians(p["angle"]) * sign
    shape = C.envelope(n, 0.3 * n, 0.3 * n, 0.05 * n, 0.85 * n)
    g = C.Gait(speed=0.0, cadence=p.get("cadence", 2.0), duty=0.6, lift=0.06, arm_swing=0.05, accel=0.4)
    tr = C.locomote(ctx, n, g, rate * shape / (shape.sum() / ctx.fps))
    if p.get("arms_out"):
        w = C.envelope(n, 0.3 * n)
        for s in P.SIDES:
            C.pose_arm(tr, s, P.arm_dir(1.2, 1.4, s), P.arm_dir(1.3, 1.3, s), w)
    ctx.advance(tr)
    return tr


def march(ctx, p, n):
    """Marching on the spot: the feet lift although their footprints stay put."""
    g = C.Gait(speed=0.0, cadence=p["cadence"], duty=0.55, lift=p["knee_height"], arm_swing=0.55, elbow=1.2,
               bob=0.01, lean=0.0, march=True, accel=0.5)
    tr = C.locomote(ctx, n, g)
    ctx.advance(tr)
    return tr


