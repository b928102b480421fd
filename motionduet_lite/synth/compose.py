"""Timing curves, the gait planner (footsteps along a root path) and sequencing of actions.

Every action starts and ends in the same neutral stance (feet `ctx.width` apart, arms down), with envelopes
that rise and fall with zero slope, so chaining actions is continuous in position and velocity. Locomotion
plans footsteps: a foot in stance stays exactly where it landed (the stance centre is where the body will
be at mid-stance), a swinging foot travels to its next footprint on a minimum-jerk path lifted in an arc,
and the pelvis is lowered wherever a leg could not reach (poses.limit_pelvis_height). A step whose footprint
does not move is not lifted at all, which is how a walk starts from and stops in a standing pose.
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d

from . import poses as P


# ---------------------------------------------------------------------------------------------- curves
def ease(x) -> np.ndarray:
    """Minimum-jerk step 0 -> 1 on [0, 1] (zero velocity and acceleration at both ends)."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


def envelope(n: int, rise: float, fall: float | None = None, start: float = 0.0, end: float | None = None) -> np.ndarray:
    """0 -> 1 -> 0 over n frames: rises over `rise` frames from `start`, falls over `fall` frames to `end`."""
    t = np.arange(n, dtype=np.float64)
    end = n - 1 if end is None else end
    fall = rise if fall is None else fall
    return ease((t - start) / max(rise, 1e-6)) * ease((end - t) / max(fall, 1e-6))


def bump(n: int, center: float, width: float) -> np.ndarray:
    """A smooth 0 -> 1 -> 0 bump of total `width` frames centred at `center`."""
    t = np.arange(n, dtype=np.float64)
    x = np.clip((t - center) / max(width, 1e-6) + 0.5, 0.0, 1.0)
    return np.sin(np.pi * x) ** 2


def smooth_noise(rng: np.random.Generator, n: int, dims: int, sigma_frames: float, amp: float) -> np.ndarray:
    """Low-frequency noise (n, dims) with roughly unit peak scaled by amp: idle sway, per-sample variation."""
    x = gaussian_filter1d(rng.standard_normal((n + 40, dims)), sigma_frames, axis=0, mode="wrap")[20:20 + n]
    return amp * x / (np.abs(x).max() + 1e-9)


# ---------------------------------------------------------------------------------------------- context
@dataclass
class Context:
    """Where the person is now and the per-sample constants every action of one clip shares."""
    rng: np.random.Generator
    fps: int = 20
    xz: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw: float = 0.0
    width: float = 0.11             # neutral half stance width
    seated: bool = False

    def stand(self, n: int) -> P.PoseTrack:
        return P.standing(n, self.xz, self.yaw, self.width)

    def advance(self, track: P.PoseTrack) -> None:
        self.xz = track.root[-1, [0, 2]].copy()
        self.yaw = float(track.yaw[-1])


# ---------------------------------------------------------------------------------------------- gait
@dataclass
class Gait:
    """One way of moving the feet. Speeds in m/s, cadence in steps per second (both feet together)."""
    speed: float | np.ndarray = 1.2   # or an (n,) profile (signed: dance steps go back and forth)
    cadence: float = 1.9
    duty: float = 0.62          # share of a stride a foot is on the ground (> 0.5: walking, < 0.5: flight)
    lift: float = 0.10          # swing toe height
    width: float = 0.11
    bob: float = 0.02           # pelvis up-down amplitude
    crouch: float = 0.0         # pelvis lowered
    lean: float = 0.05          # trunk forward lean (rad)
    arm_swing: float = 0.35     # shoulder swing amplitude (rad)
    elbow: float = 0.25         # elbow flex (rad)
    hop: str = ""               # "" | "both" (feet together) | "left"/"right" (hop on that foot)
    direction: float = 0.0      # path direction relative to the body: 0 forward, pi backward, +-pi/2 sideways
    accel: float = 0.8          # seconds to reach speed (and to stop)
    march: bool = False         # lift the feet even when they do not travel (marching on the spot)


def _phase_times(phi: np.ndarray, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Times at which the monotone phase phi(t) reaches values u (extrapolated linearly outside)."""
    return np.interp(u, phi, t, left=-np.inf, right=np.inf)


def locomote(ctx: Context, n: int, gait: Gait, turn: np.ndarray | None = None, ramp_in: bool = True,
             ramp_out: bool = True) -> P.PoseTrack:
    """Footstep-planned locomotion for n frames from ctx's stance. turn: (n,) yaw rate in rad/s (None = straight).

    Returns the PoseTrack; call ctx.advance(track) after it.
    """
    fps, dt = ctx.fps, 1.0 / ctx.fps
    t = np.arange(n) * dt
    acc = max(gait.accel, 2 * dt)
    r_in = ease(t / acc) if ramp_in else np.ones(n)
    # stop moving one stride cycle before the end, so that every foot has stepped onto its final footprint
    hold = min(2.0 / gait.cadence + 0.1, 0.4 * t[-1]) if ramp_out else -1.0
    t_stop = t[-1] - hold
    r_out = ease((t_stop - t) / acc) if ramp_out else np.ones(n)
    ramp = r_in * r_out                                            # (n,) 0 standing .. 1 full gait
    yaw_rate = np.zeros(n) if turn is None else np.asarray(turn, float)
    if ramp_out and turn is not None:                              # squeeze the turn into [0, t_stop]
        n_act = max(int(t_stop * fps), 2)
        squeezed = np.interp(np.linspace(0, n - 1, n_act), np.arange(n), yaw_rate) * (n / n_act)
        yaw_rate = np.concatenate([squeezed, np.zeros(n - n_act)])
    if turn is not None and np.abs(yaw_rate[:-1]).sum() > 0:       # the turned angle is exactly sum(turn) * dt
        yaw_rate = yaw_rate * (np.sum(turn) / np.sum(yaw_rate[:-1]))
    yaw = ctx.yaw + np.concatenate([[0.0], np.cumsum(yaw_rate[:-1]) * dt])
    vel = (np.asarray(gait.speed, dtype=np.float64) * ramp)[:, None] * P.heading(yaw + gait.direction)[:, [0, 2]]
    xz = ctx.xz + np.concatenate([[np.zeros(2)], np.cumsum(vel[:-1], 0) * dt])
    width = ctx.width + (gait.width - ctx.width) * ramp
    phi = np.cumsum(np.full(n, gait.cadence / 2 * dt)) - gait.cadence / 2 * dt   # stride cycles, phi(0) = 0

    def body_at(tq):                                               # body xz, yaw, width at times tq (clamped)
        tq = np.clip(tq, 0, t[-1])
        return (np.stack([np.interp(tq, t, xz[:, 0]), np.interp(tq, t, xz[:, 1])], -1),
                np.interp(tq, t, yaw), np.interp(tq, t, width))

    track = ctx.stand(n)
    for k, side in enumerate(P.SIDES):
        offset = 0.0 if (gait.hop == "both" or k == 0) else 0.5
        u = phi + offset
        c = np.floor(u)
        f = u - c
        cycles = np.arange(c.min() - 1, c.max() + 2)
        t_mid = np.clip(_phase_times(phi + offset, t, cycles + gait.duty / 2), -1e9, 1e9)
        bxz, byaw, bw = body_at(t_mid)
        plants = P.stance_toe(bxz, byaw, bw, side)                      # (C, 3) footprints
        pyaw = byaw + P.SIDE_SIGN[side] * 0.12                         # toes turned out a little
        idx = (c - cycles[0]).astype(int)
        a_pos, b_pos = plants[idx], plants[np.minimum(idx + 1, len(cycles) - 1)]
        a_yaw, b_yaw = pyaw[idx], pyaw[np.minimum(idx + 1, len(cycles) - 1)]
        stance = f < gait.duty
        s = np.where(stance, 0.0, (f - gait.duty) / (1 - gait.duty))
        w = ease((s - 0.08) / 0.77)                                    # lift first, travel, then set down
        step = np.linalg.norm((b_pos - a_pos)[:, [0, 2]], axis=-1) + 0.25 * np.abs(b_yaw - a_yaw)
        lift_scale = np.clip(step / 0.18, 0.0, 1.0) if not gait.hop else np.clip(step / 0.05, 0.0, 1.0) * ramp
        if gait.march:
            lift_scale = np.maximum(lift_scale, ramp)
        # swing path: a world-space blend near the ground, the body-relative blend in mid-air (so a fast
        # runner's swing foot keeps up with the body instead of trailing out of reach)
        t_off = np.interp(c + gait.duty, phi + offset, t)
        t_on = np.interp(c + 1.0, phi + offset, t, right=t[-1] + (1 - gait.duty) / (gait.cadence / 2))
        b_off, _, _ = body_at(t_off)
        b_on, _, _ = body_at(t_on)
        b_now = xz
        rel = (a_pos[:, [0, 2]] - b_off) * (1 - w[:, None]) + (b_pos[:, [0, 2]] - b_on) * w[:, None] + b_now
        toe = a_pos + w[:, None] * (b_pos - a_pos)
        beta = (np.sin(np.pi * s) ** 2)[:, None]
        toe[:, [0, 2]] = toe[:, [0, 2]] * (1 - beta) + rel * beta
        lift = gait.lift * lift_scale * np.sin(np.pi * s ** 0.8)
        toe[:, 1] = lift
        fyaw = a_yaw + w * (b_yaw - a_yaw)
        pitch = P.STANCE_PITCH + lift_scale * 0.35 * np.sin(2 * np.pi * s) * np.sin(np.pi * s) ** 0.5
        if ramp_in:                                                    # the first frames start from the stance
            e = ease(t / 0.35)[:, None]
            toe = track.toe[k] + (toe - track.toe[k]) * e
            fyaw = track.foot_yaw[k] + (fyaw - track.foot_yaw[k]) * e[:, 0]
            pitch = track.foot_pitch[k] + (pitch - track.foot_pitch[k]) * e[:, 0]
        track.toe[k], track.foot_yaw[k], track.foot_pitch[k] = toe, fyaw, pitch
    if gait.hop in P.SIDES:                                            # the free foot is held up behind
        k = 1 - P.SIDES.index(gait.hop)
        side = P.SIDES[k]
        hold = ease(t / 0.5) * ease((t[-1] - t) / 0.5)
        back = P.stance_toe(xz, yaw, ctx.width, side, forward=-0.28)
        back[:, 1] = 0.30
        track.toe[k] = track.toe[k] + hold[:, None] * (back - track.toe[k])
        track.foot_pitch[k] = track.foot_pitch[k] + hold * 0.5
        track.foot_yaw[k] = yaw + P.SIDE_SIGN[side] * 0.12
    # pelvis: path + vertical bob (walk: high in single support; flight gaits: low at mid-stance) + sway
    root = np.zeros((n, 3))
    root[:, [0, 2]] = xz
    phase2 = 2 * np.pi * 2 * (phi - gait.duty / 2) if gait.hop != "both" else 2 * np.pi * (phi - gait.duty / 2)
    if gait.hop in P.SIDES:
        phase2 = 2 * np.pi * (phi + (0.0 if gait.hop == "left" else 0.5) - gait.duty / 2)
    sign = 1.0 if gait.duty > 0.5 else -1.0
    root[:, 1] = P.STAND_HEIGHT - gait.crouch * ramp + sign * gait.bob * ramp * np.cos(phase2) - (0.0 if sign > 0 else gait.bob * ramp)
    side_vec = np.stack([np.cos(yaw), -np.sin(yaw)], -1)                  # left of the body on XZ
    sway = 0.025 * ramp * np.cos(2 * np.pi * (phi - gait.duty / 2)) * (gait.duty > 0.5) * (gait.hop == "")
    root[:, [0, 2]] += side_vec * sway[:, None]
    track.root, track.yaw = root, yaw
    # trunk: lean, counter-rotation; arms swing against the legs
    track.pelvis[:, 2] = 0.08 * ramp * np.sin(2 * np.pi * phi) * (gait.hop == "")
    track.pelvis[:, 0] = 0.5 * gait.lean * ramp
    track.spine[:, 0] = 0.5 * gait.lean * ramp
    track.spine[:, 2] = -0.12 * ramp * np.sin(2 * np.pi * phi) * (gait.hop == "")
    for k, side in enumerate(P.SIDES):
        swing = gait.arm_swing * ramp * (-np.cos(2 * np.pi * (phi + 0.5 * k)))
        if gait.hop == "both":
            swing = gait.arm_swing * ramp * np.cos(2 * np.pi * (phi - gait.duty / 2))
        out = np.array([P.SIDE_SIGN[side] * 0.12, 0.0, 0.0])
        bend = swing + gait.elbow * ramp + 0.1
        up = P._unit(P.arm_dir(swing, 0.0, side) + out)                # signed elevation: + forward
        fore = P._unit(P.arm_dir(bend, 0.0, side) + out)
        track.upper[k] = P.slerp_dir(P.REST_UPPER[side], up, ramp)
        track.fore[k] = P.slerp_dir(P.REST_FORE[side], fore, ramp)
    track = P.limit_pelvis_height(track)
    return track


# ---------------------------------------------------------------------------------------------- in place
def blend_arms(track: P.PoseTrack, side: str, upper: np.ndarray, fore: np.ndarray, w: np.ndarray) -> None:
    """Move one arm from its current direction towards (upper, fore) (n, 3) with weight w (n,), in place."""
    k = P.SIDES.index(side)
    track.upper[k] = P.slerp_dir(track.upper[k], upper, w)
    track.fore[k] = P.slerp_dir(track.fore[k], fore, w)


def idle(ctx: Context, track: P.PoseTrack, amp: float = 0.03) -> P.PoseTrack:
    """Add a slow, small sway to trunk, head and arms (a standing person is never perfectly still)."""
    n = track.n
    # fades in and out so the first and last frames stay exactly neutral (actions join without a jump)
    noise = smooth_noise(ctx.rng, n, 9, 0.8 * ctx.fps, amp) * envelope(n, min(0.4 * ctx.fps, n / 3))[:, None]
    track.spine += noise[:, 0:3] * np.array([1.0, 0.6, 1.0])
    track.neck += noise[:, 3:6] * np.array([1.5, 0.8, 2.0])
    for k in range(2):
        axis = np.array([1.0, 0.0, 0.0])[None].repeat(n, 0)
        R = P.rodrigues(axis, noise[:, 6 + k] * 2.0)
        track.upper[k] = (R @ track.upper[k][..., None])[..., 0]
        track.fore[k] = (R @ track.fore[k][..., None])[..., 0]
    return track


def pose_arm(track, side, upper, fore, w):
    blend_arms(track, side, np.broadcast_to(upper, (track.n, 3)), np.broadcast_to(fore, (track.n, 3)), w)


def sides_of(side: str) -> tuple[str, ...]:
    return P.SIDES if side == "both" else (side,)


def cycles(n: int, count: int, lead: float, tail: float) -> tuple[np.ndarray, np.ndarray]:
    """Phase running 0 -> count over the active part of n frames (after `lead`, before `tail` frames), and
    the envelope of that active part."""
    t = np.arange(n, dtype=np.float64)
    act = max(n - lead - tail, 1.0)
    return np.clip((t - lead) / act, 0, 1) * count, envelope(n, lead, tail)


def sequence(tracks: list[P.PoseTrack]) -> P.PoseTrack:
    """Chain tracks that each begin and end in the neutral stance; joins are checked for continuity."""
    for a, b in zip(tracks[:-1], tracks[1:]):
        ends = P.build_joints(P.PoseTrack.concat([a.frames([-1]), b.frames([0])]))
        gap = np.abs(ends[1] - ends[0]).max()
        if gap > 0.02:
            raise RuntimeError(f"sequence: actions do not join (gap {gap:.3f} m); an action did not end in its stance")
    return P.PoseTrack.concat(tracks)
