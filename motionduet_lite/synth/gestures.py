"""Arm and sport actions: wave, clap, punch, raise arms, arm circles, push; golf swing, bat swing, throw.

The feet stay planted in the neutral stance; arms are placed by directions or by arm IK (poses.reach) in the
chest frame. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np

from . import compose as C
from . import poses as P

PI = np.pi


def wave(ctx, p, n):
    """Waving one or both hands above shoulder height, params['count'] times."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.6 * f, 0.6 * f)
    for s in C.sides_of(p["side"]):
        elev = p["height"]
        swing = p["amplitude"] * np.sin(2 * PI * ph)
        up = P.arm_dir(elev, 1.25, s)
        fore = P.arm_dir(np.clip(elev + 0.7, 0, 3.0), 1.25 + swing * 1.8, s)
        C.pose_arm(tr, s, np.tile(up, (n, 1)), fore, w)
    tr.neck[:, 2] += 0.15 * w * (1 if p["side"] == "left" else -1 if p["side"] == "right" else 0)
    return C.idle(ctx, tr)


def clap(ctx, p, n):
    """Clapping params['count'] times in front of the chest (the wrists meet)."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.6 * f, 0.5 * f)
    gap = 0.5 - 0.5 * np.cos(2 * PI * ph)                    # 0 = hands together
    for k, s in enumerate(P.SIDES):
        sg = P.SIDE_SIGN[s]
        target = np.stack([sg * (0.035 + 0.16 * gap), np.full(n, p["height"]), np.full(n, 0.36)], -1)
        up, fore = P.reach(s, target, [sg * 1.0, -1.0, -0.3])
        C.pose_arm(tr, s, up, fore, w)
    return C.idle(ctx, tr)


def punch(ctx, p, n):
    """Punches from a guard, alternating fists when side is 'both'; the shoulder drives each one."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.6 * f, 0.5 * f)
    order = ("right", "left") if p["side"] == "both" else (p["side"],)
    hit = np.zeros((2, n))
    for i in range(p["count"]):                           # punch i by fist order[i % len]
        s = order[i % len(order)]
        hit[P.SIDES.index(s)] += np.exp(-((ph - i - 0.5) / 0.18) ** 2)
    for k, s in enumerate(P.SIDES):
        sg = P.SIDE_SIGN[s]
        guard = np.array([sg * 0.12, 0.12, 0.22])
        strike = np.array([sg * 0.05, 0.14, 0.58])
        target = guard + hit[k][:, None] * (strike - guard)
        up, fore = P.reach(s, target, [sg * 1.0, -1.0, -0.2])
        C.pose_arm(tr, s, up, fore, w)
        tr.spine[:, 2] -= sg * 0.35 * hit[k]               # the shoulder drives the punch
    tr.spine[:, 0] += 0.1 * w
    return C.idle(ctx, tr)


def raise_arms(ctx, p, n):
    """Raising one or both arms overhead, holding, lowering."""
    tr = ctx.stand(n)
    f = ctx.fps
    w = C.envelope(n, p["rise_s"] * f, p["rise_s"] * f)
    for s in C.sides_of(p["side"]):
        C.pose_arm(tr, s, P.arm_dir(p["elev"], 0.35, s), P.arm_dir(p["elev"] + 0.1, 0.35, s), w)
    tr.spine[:, 0] -= 0.05 * w
    return C.idle(ctx, tr)


def arm_circles(ctx, p, n):
    """Both arms out to the sides, circling forward or backward params['count'] times."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.7 * f, 0.6 * f)
    d = 1.0 if p["direction"] == "forward" else -1.0
    for s in P.SIDES:
        elev = PI / 2 + p["radius"] * np.cos(2 * PI * ph)
        azim = PI / 2 - d * p["radius"] * np.sin(2 * PI * ph)
        up = P.arm_dir(elev, azim, s)
        C.pose_arm(tr, s, up, up, w)
    return C.idle(ctx, tr)


def push(ctx, p, n):
    """Pushing forward with both hands params['count'] times."""
    tr = ctx.stand(n)
    f = ctx.fps
    ph, w = C.cycles(n, p["count"], 0.6 * f, 0.6 * f)
    ext = np.sin(PI * np.mod(ph, 1.0)) ** 2 * (ph < p["count"])
    for s in P.SIDES:
        sg = P.SIDE_SIGN[s]
        target = np.stack([np.full(n, sg * 0.16), np.full(n, 0.05), 0.22 + 0.34 * ext], -1)
        up, fore = P.reach(s, target, [sg * 1.0, -1.0, 0.0])
        C.pose_arm(tr, s, up, fore, w)
    tr.spine[:, 0] += 0.2 * ext * w
    return C.idle(ctx, tr)



def swing(ctx, p, n, kind: str):
    """Golf / bat swing / throw: a trunk twist timeline with the hands carried along (right-handed at
    side='right'; the mirror gives the left-handed swing)."""
    tr = ctx.stand(n)
    f = ctx.fps
    sg = -P.SIDE_SIGN[p["side"]]                                        # +1 for a right-hander
    t = np.arange(n, dtype=np.float64)
    lead, tail = 0.5 * f, 0.6 * f
    act = n - lead - tail
    tau = np.clip((t - lead) / act, 0, 1)
    back = C.ease(tau / 0.45)                                           # wind up
    through = C.ease((tau - 0.45) / 0.32)                               # strike
    w = C.envelope(n, lead, tail)
    settle = C.ease((t - (n - 1 - tail)) / tail)
    twist = (-p["backswing"] * back + (p["backswing"] + p["follow"]) * through) * (1 - settle)
    if kind == "golf":
        tr.pelvis[:, 0] += 0.35 * w
        tr.spine[:, 0] += 0.2 * w
        tr.root[:, 1] -= 0.04 * w
        tr.root += P.heading(tr.yaw) * (-0.05 * w)[:, None]
        tr.neck[:, 0] += 0.35 * w
        tr.spine[:, 2] += sg * twist * 0.8
        tr.neck[:, 2] -= sg * twist * 0.6
        lift = np.abs(twist) / max(p["backswing"], p["follow"])
        hands = np.stack([sg * 0.9 * np.sin(-twist * 0.9) * 0.35, -0.55 + 0.55 * lift, 0.32 - 0.1 * lift], -1)
    elif kind == "bat":
        tr.spine[:, 2] += sg * twist * 0.7
        tr.spine[:, 0] += 0.15 * w
        tr.root[:, 1] -= 0.05 * w
        ang = -0.9 - twist * 0.9                                        # hands sweep around the body
        hands = np.stack([sg * 0.35 * np.sin(ang), 0.08 + 0.04 * np.cos(ang), 0.3 * np.cos(ang) + 0.05], -1)
    else:                                                               # throw: one arm
        tr.spine[:, 2] += sg * twist * 0.6
        tr.spine[:, 0] += 0.35 * through * (1 - settle) - 0.15 * back * (1 - through)
        s = p["side"]
        arm_elev = 2.3 * back * (1 - through) + 1.2 * through * (1 - settle)
        azim = PI * 0.85 * back * (1 - through) + 0.2 * through
        C.pose_arm(tr, s, P.arm_dir(arm_elev * 0.8, azim, s), P.arm_dir(arm_elev + 0.5 * back * (1 - through), azim, s), w)
        other = "left" if s == "right" else "right"
        C.pose_arm(tr, other, P.arm_dir(1.3, 0.3, other), P.arm_dir(1.5, 0.2, other), back * (1 - settle))
        return C.idle(ctx, tr, 0.01)
    hands = hands * w[:, None] + np.array([0.0, -0.45, 0.25]) * (1 - w[:, None])
    for s in P.SIDES:
        off = np.array([P.SIDE_SIGN[s] * 0.03, 0.0, 0.0])
        up, fore = P.reach(s, hands + off, [P.SIDE_SIGN[s] * 1.0, -1.0, -0.3])
        C.pose_arm(tr, s, up, fore, w)
    return C.idle(ctx, tr, 0.01)


