"""Whole-body actions: jumps, jumping jacks, squat, bow, sit down / stand up, kick, lunge, balance, stretch,
pick up, dance. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np

from . import compose as C
from . import poses as P

PI = np.pi


def jump(ctx, p, n):
    """Vertical (or forward) jumps: crouch, take off, ballistic flight, land and absorb."""
    tr = ctx.stand(n)
    f = ctx.fps
    k = p["count"]
    lead, tail = 0.3 * f, 0.4 * f
    seg = (n - lead - tail) / k
    dist = p.get("distance", 0.0)
    fwd = P.heading(np.array([ctx.yaw]))[0, [0, 2]]
    t = np.arange(n, dtype=np.float64)
    y = np.full(n, P.STAND_HEIGHT)
    lift = np.zeros(n)
    move = np.zeros(n)
    arms = np.zeros(n)
    for i in range(k):
        t0 = lead + i * seg
        t_off, t_land = t0 + 0.45 * seg, t0 + 0.45 * seg + p["flight_s"] * f
        tau = np.clip((t - t_off) / (t_land - t_off), 0, 1)
        fly = 4 * tau * (1 - tau)                                      # (n,) flight parabola, 0..1
        lift += p["height"] * fly
        y -= p["crouch"] * C.bump(n, t0 + 0.25 * seg, 0.4 * seg) + 0.6 * p["crouch"] * C.bump(n, t_land + 0.12 * seg, 0.35 * seg)
        y += (p["height"] + 0.03) * fly
        move += C.ease(tau) * dist
        arms += C.bump(n, t0 + 0.25 * seg, 0.35 * seg) * -1.0 + C.bump(n, t_off, 0.5 * seg) * 2.0
    root_xz = ctx.xz + move[:, None] * fwd
    tr.root[:, [0, 2]] = root_xz
    tr.root[:, 1] = y
    for kk, s in enumerate(P.SIDES):
        tr.toe[kk] = P.stance_toe(root_xz, tr.yaw, ctx.width, s)
        tr.toe[kk][:, 1] = lift * 0.75
        tr.foot_pitch[kk] = P.STANCE_PITCH + 0.5 * np.clip(lift / max(p["height"], 1e-3), 0, 1)
        sw = np.clip(arms, -0.9, 2.6) * p["arm_swing"]
        up = P._unit(P.arm_dir(sw, 0.0, s) + np.array([P.SIDE_SIGN[s] * 0.15, 0, 0]))
        C.pose_arm(tr, s, up, P._unit(up + np.array([0, 0, 0.25])), C.envelope(n, 0.25 * f))
    tr.pelvis[:, 0] = 0.6 * (P.STAND_HEIGHT - np.minimum(y, P.STAND_HEIGHT)) / max(p["crouch"], 0.05) * 0.45
    tr = P.limit_pelvis_height(tr)
    ctx.advance(tr)
    return tr


def jumping_jacks(ctx, p, n):
    """Jumping jacks: two hops per jack (feet out, feet in), arms swinging overhead."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.3 * f, 0.3 * f)
    # two hops per jack (out, in); the feet travel only while in the air (middle 60% of each half cycle)
    half = np.mod(2 * ph, 1.0)
    air = np.clip((half - 0.2) / 0.6, 0, 1) * (ph < p["count"])
    going_out = np.mod(np.floor(2 * ph), 2) == 0
    travel = C.ease((air - 0.15) / 0.7)
    open_ = np.where(going_out, travel, 1 - travel) * (ph < p["count"])
    hop = np.sin(PI * air) ** 2
    width = ctx.width + (p["width"] - ctx.width) * open_
    for k, s in enumerate(P.SIDES):
        tr.toe[k] = P.stance_toe(tr.root[:, [0, 2]], tr.yaw, width, s)
        tr.toe[k][:, 1] = p["hop"] * hop
        tr.foot_yaw[k] += P.SIDE_SIGN[s] * 0.15 * open_
        arms = (0.5 - 0.5 * np.cos(2 * PI * ph)) * (ph < p["count"])   # arms move smoothly, feet in jumps
        up = P.arm_dir(0.2 + 2.55 * arms, PI / 2 - 0.25 * arms, s)
        C.pose_arm(tr, s, up, P.arm_dir(0.25 + 2.65 * arms, PI / 2 - 0.3 * arms, s), C.envelope(n, 0.25 * f))
    tr.root[:, 1] += (p["hop"] + 0.02) * hop - 0.04 * np.sin(PI * np.clip(half / 0.2, 0, 1)) ** 2 * w
    tr = P.limit_pelvis_height(tr)
    return C.idle(ctx, tr, 0.01)


def squat(ctx, p, n):
    """Squats: hips back and down, knees forward and a little out, optional arms forward."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.5 * f, 0.5 * f)
    down = (np.sin(PI * np.mod(ph, 1.0)) ** 2) * (ph < p["count"])
    tr.root[:, 1] -= p["depth"] * down
    back = P.heading(tr.yaw) * (-0.12 * down)[:, None]
    tr.root += back
    tr.pelvis[:, 0] += 0.45 * down
    tr.spine[:, 0] += 0.2 * down
    tr.neck[:, 0] -= 0.3 * down
    tr.knee_out += 0.25 * down
    for s in P.SIDES:
        arm = P.arm_dir(1.45, 0.25, s)
        C.pose_arm(tr, s, arm, arm, w * p["arms_forward"])
    return C.idle(ctx, tr, 0.015)


def bow(ctx, p, n):
    """A bow, mostly from the hips, hands kept at the sides."""
    tr = ctx.stand(n)
    f = ctx.fps
    w = C.envelope(n, p["down_s"] * f, p["down_s"] * f, 0.3 * f, n - 1 - 0.3 * f)
    tr.pelvis[:, 0] += 0.6 * p["depth"] * w                          # most of a bow is at the hips
    tr.spine[:, 0] += 0.4 * p["depth"] * w
    tr.neck[:, 0] += 0.3 * w
    tr.root += P.heading(tr.yaw) * (-0.06 * w * p["depth"])[:, None]
    for s in P.SIDES:                                                 # hands stay at the sides
        C.pose_arm(tr, s, P.arm_dir(0.05, PI / 2, s), P.arm_dir(0.08, PI / 2, s), w)
    return C.idle(ctx, tr, 0.01)


SEAT = {"height": 0.5, "back": 0.28}


def _seat_curve(n, f, sit_down: bool, s_fall: float):
    t = np.arange(n, dtype=np.float64)
    a = C.ease((t - 0.3 * f) / (s_fall * f))                         # 0 standing -> 1 seated
    return a if sit_down else 1 - a


def sit(ctx, p, n, sit_down: bool):
    """Sitting down onto an (invisible) chair, or standing up from it (sit_down=False)."""
    tr = ctx.stand(n)
    f = ctx.fps
    a = _seat_curve(n, f, sit_down, p["move_s"])
    mid = np.sin(PI * a) ** 2                                         # lean forward most halfway
    tr.root[:, 1] = P.STAND_HEIGHT + (p["seat"] - P.STAND_HEIGHT) * a
    tr.root += P.heading(tr.yaw) * (-SEAT["back"] * a)[:, None]
    tr.pelvis[:, 0] += 0.55 * mid + 0.1 * a
    tr.spine[:, 0] += 0.25 * mid
    tr.neck[:, 0] -= 0.3 * mid
    tr.knee_out += 0.12 * a
    for s in P.SIDES:                                                 # hands onto the thighs
        C.pose_arm(tr, s, P.arm_dir(0.45, 0.25, s), P.arm_dir(1.45, 0.1, s), a * p["hands_on_knees"])
    ctx.seated = sit_down
    return C.idle(ctx, P.limit_pelvis_height(tr), 0.01)


def kick(ctx, p, n):
    """Front kicks with one leg after shifting the weight onto the other foot."""
    tr = ctx.stand(n)
    f = ctx.fps
    k = P.SIDES.index(p["side"])
    o = 1 - k
    ph, w = C.cycles(n, p["count"], 0.5 * f, 0.5 * f)
    kick = np.sin(PI * np.mod(ph, 1.0)) ** 2 * (ph < p["count"])
    shift = C.envelope(n, 0.4 * f, 0.4 * f, 0.1 * f, n - 1 - 0.1 * f)
    lat = tr.toe[o] - tr.toe[k]
    lat[:, 1] = 0
    tr.root += lat * (0.42 * shift)[:, None]                           # weight over the standing foot
    base = tr.toe[k].copy()
    fwd = P.heading(tr.yaw)
    tr.toe[k] = base + fwd * (p["reach"] * kick)[:, None] + np.array([0, 1.0, 0]) * (p["height"] * kick)[:, None]
    tr.toe[k][:, 1] += 0.06 * np.sin(2 * PI * np.mod(ph, 1.0)).clip(0) * (ph < p["count"])
    tr.foot_pitch[k] = P.STANCE_PITCH - 0.1 * kick
    tr.spine[:, 0] -= 0.25 * kick
    for s in P.SIDES:
        C.pose_arm(tr, s, P.arm_dir(0.7, 1.4, s), P.arm_dir(1.2, 0.9, s), shift)
    tr = P.limit_pelvis_height(tr)
    return C.idle(ctx, tr, 0.01)


def lunge(ctx, p, n):
    """A forward lunge: step out, sink, step back."""
    tr = ctx.stand(n)
    f = ctx.fps
    k = P.SIDES.index(p["side"])
    t = np.arange(n, dtype=np.float64)
    lead = 0.3 * f
    out = C.ease((t - lead) / (0.5 * f)) * C.ease((n - 1 - 0.3 * f - t) / (0.5 * f))
    fwd = P.heading(tr.yaw)
    step = p["length"] * out
    lift = 0.08 * np.sin(PI * np.clip((t - lead) / (0.5 * f), 0, 1)) + 0.08 * np.sin(PI * np.clip((t - (n - 1 - 0.8 * f)) / (0.5 * f), 0, 1))
    tr.toe[k] = tr.toe[k] + fwd * step[:, None]
    tr.toe[k][:, 1] = lift
    sink = C.envelope(n, 0.5 * f, 0.5 * f, lead + 0.4 * f, n - 1 - 0.7 * f)
    tr.root += fwd * (0.45 * step)[:, None]
    tr.root[:, 1] -= p["depth"] * sink
    o = 1 - k
    tr.foot_pitch[o] = P.STANCE_PITCH + 0.6 * sink                     # back heel comes up
    for s in P.SIDES:
        C.pose_arm(tr, s, P.arm_dir(0.25, 1.2, s), P.arm_dir(1.6, 0.4, s), sink * p["hands_on_hips"])
    tr = P.limit_pelvis_height(tr)
    return C.idle(ctx, tr, 0.01)


def balance(ctx, p, n):
    """Standing on one leg (params['side'] = the standing leg), arms out for balance."""
    tr = ctx.stand(n)
    f = ctx.fps
    k = P.SIDES.index(p["side"])                                        # the foot that stays down
    o = 1 - k
    shift = C.envelope(n, 0.6 * f, 0.6 * f, 0.1 * f, n - 1 - 0.1 * f)
    up = C.envelope(n, 0.5 * f, 0.5 * f, 0.6 * f, n - 1 - 0.6 * f)
    lat = tr.toe[k] - tr.toe[o]
    lat[:, 1] = 0
    tr.root += lat * (0.45 * shift)[:, None]
    fwd = P.heading(tr.yaw)
    tr.toe[o] = tr.toe[o] + fwd * (p["forward"] * up)[:, None] + lat * (0.3 * up)[:, None]
    tr.toe[o][:, 1] = p["lift"] * up
    tr.foot_pitch[o] = P.STANCE_PITCH + 0.4 * up
    for s in P.SIDES:
        C.pose_arm(tr, s, P.arm_dir(1.45, 1.5, s), P.arm_dir(1.5, 1.45, s), shift * p["arms_out"])
    tr.spine[:, 1] += P.SIDE_SIGN[P.SIDES[k]] * 0.06 * up
    return C.idle(ctx, P.limit_pelvis_height(tr), 0.02)


def stretch(ctx, p, n):
    """Stretching: arms overhead, a side bend, or a forward fold towards the toes."""
    tr = ctx.stand(n)
    f = ctx.fps
    w = C.envelope(n, 0.8 * f, 0.8 * f, 0.2 * f, n - 1 - 0.2 * f)
    kind = p["kind"]
    if kind == "toes":
        tr.pelvis[:, 0] += 1.3 * w
        tr.spine[:, 0] += 0.6 * w
        tr.neck[:, 0] += 0.2 * w
        tr.root += P.heading(tr.yaw) * (-0.16 * w)[:, None]
        tr.root[:, 1] -= 0.04 * w
        for s in P.SIDES:
            C.pose_arm(tr, s, P.arm_dir(1.35, 0.2, s), P.arm_dir(1.4, 0.15, s), w)   # hands hang to the toes
    else:
        for s in P.SIDES:
            C.pose_arm(tr, s, P.arm_dir(2.9, 0.8, s), P.arm_dir(3.0, 0.6, s), w)
        if kind == "side":
            bend = C.envelope(n, 0.6 * f, 0.6 * f, 0.9 * f, n - 1 - 0.9 * f)
            tr.spine[:, 1] += P.SIDE_SIGN[p["side"]] * 0.45 * bend
            tr.root[:, 0] -= P.SIDE_SIGN[p["side"]] * 0.03 * bend * np.cos(ctx.yaw)
        else:
            tr.spine[:, 0] -= 0.15 * w
            tr.neck[:, 0] -= 0.25 * w
    return C.idle(ctx, P.limit_pelvis_height(tr), 0.01)


def pick_up(ctx, p, n):
    """Bending down to pick something up from the floor with one hand."""
    tr = ctx.stand(n)
    f = ctx.fps
    w = C.envelope(n, 0.8 * f, 0.8 * f, 0.2 * f, n - 1 - 0.4 * f)
    tr.pelvis[:, 0] += 0.9 * w
    tr.spine[:, 0] += 0.5 * w
    tr.root[:, 1] -= p["knee_bend"] * w
    tr.root += P.heading(tr.yaw) * (-0.14 * w)[:, None]
    tr.knee_out += 0.2 * w
    s = p["side"]
    C.pose_arm(tr, s, P.arm_dir(1.45, 0.25, s), P.arm_dir(1.5, 0.1, s), w)   # reach for the floor, then carry it
    return C.idle(ctx, P.limit_pelvis_height(tr), 0.01)


def dance(ctx, p, n):
    """Dance steps: stepping side to side on the beat with swaying hips and arms."""
    f = ctx.fps
    t = np.arange(n) / f
    period = 4.0 / p["tempo"]                                           # right-left step pattern
    speed = p["step"] * np.sin(2 * PI * t / period) * 2 * PI / period / 2
    g = C.Gait(speed=speed, cadence=p["tempo"], duty=0.62, lift=0.06, width=0.16, bob=0.03, lean=0.0,
               arm_swing=0.0, direction=PI / 2, accel=0.5)
    tr = C.locomote(ctx, n, g)
    w = C.envelope(n, 0.5 * f)
    beat = np.sin(2 * PI * t * p["tempo"] / 2)
    for s in P.SIDES:
        sg = P.SIDE_SIGN[s]
        if p["arms"] == "up":
            up = P.arm_dir(2.4 + 0.2 * beat * sg, 0.9, s)
            fore = P.arm_dir(2.6 + 0.3 * beat * sg, 0.7, s)
        else:
            up = P.arm_dir(0.9 + 0.35 * beat * sg, 0.6, s)
            fore = P.arm_dir(1.8 + 0.3 * beat * sg, 0.1, s)
        C.pose_arm(tr, s, up, fore, w)
    tr.pelvis[:, 1] += 0.08 * beat * w
    tr.spine[:, 1] -= 0.12 * beat * w
    tr.neck[:, 1] += 0.1 * beat * w
    ctx.advance(tr)
    return tr


