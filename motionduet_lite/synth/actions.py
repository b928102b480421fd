"""The action library: 32 actions, each a parameter sampler and a generator of a PoseTrack.

An action is `Action(name, family, sample, seconds, make, position, phrases)`: `sample(rng)` draws its per-sample variation
(side, speed, amplitude, count, direction), `seconds(params)` its natural duration, and `make(ctx, params, n)`
writes n frames starting and ending in ctx's neutral stance (except sit_down, which ends seated, and
stand_up, which starts seated). Counts stated in params are exact in the motion (the cycle rate adapts to n),
so captions can say "three times": `phrases` (phrases.py) holds the words captions.py builds sentences from. Parameter values that name a side or a turning sense
("left", "right", "clockwise", ...) are swapped by `mirror_params` for the mirrored copies.
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import gestures as G
from . import locomotion as LO
from . import whole_body as W
from .phrases import PHRASES, Phrases

PI = np.pi
FLIP = {"left": "right", "right": "left", "clockwise": "counterclockwise", "counterclockwise": "clockwise"}


@dataclass(frozen=True)
class Action:
    name: str
    family: str                       # locomotion | arms | whole_body | sport | posture
    sample: Callable                  # rng -> params
    seconds: Callable                 # params -> natural duration
    make: Callable                    # (ctx, params, n) -> PoseTrack
    position: str = "any"             # any | first (starts seated) | last (ends seated)
    phrases: Phrases | None = None    # how captions name it (phrases.py): word lists + param-driven details


def mirror_params(params: dict) -> dict:
    """Left <-> right and clockwise <-> counterclockwise in every string value (mirrored copies)."""
    return {k: FLIP.get(v, v) if isinstance(v, str) else v for k, v in params.items()}


def _pick(rng, options, p=None):
    return options[int(rng.choice(len(options), p=p))]


PATHS = ("straight", "curve", "turn", "circle")

def _loco_sample(speed_rng, paths=PATHS, p=None):
    def sample(rng):
        path = _pick(rng, paths, p)
        v = float(rng.uniform(*speed_rng))
        out = {"path": path, "speed_mps": round(v, 3), "turn": _pick(rng, ("left", "right")),
               "steps_seconds": round(float(rng.uniform(3.0, 5.5)), 2)}
        out["angle"] = int(_pick(rng, (45, 90, 90, 180))) if path == "turn" else (
            int(rng.integers(6, 13)) * 10 if path == "curve" else (360 if path == "circle" else 0))
        if path == "circle":
            out["steps_seconds"] = round(float(rng.uniform(5.5, 8.0)), 2)
        return out
    return sample


# ---------------------------------------------------------------------------------------------- registry
def _u(lo, hi):
    return lambda rng: round(float(rng.uniform(lo, hi)), 3)


def _side3(rng):
    return _pick(rng, ("left", "right", "both"), [0.4, 0.4, 0.2])


def _side2(rng):
    return _pick(rng, ("left", "right"))


ACTIONS: dict[str, Action] = {}


def _register(name, family, sample, seconds, make, position="any"):
    ACTIONS[name] = Action(name, family, sample, seconds, make, position, PHRASES[name])


_register("walk", "locomotion", _loco_sample((0.7, 1.7)), lambda p: p["steps_seconds"], LO.gait_action(LO.walk_gait))
_register("jog", "locomotion", _loco_sample((1.9, 2.6), ("straight", "curve", "circle"), [0.6, 0.3, 0.1]),
          lambda p: p["steps_seconds"], LO.gait_action(LO.jog_gait))
_register("run", "locomotion", _loco_sample((2.9, 3.8), ("straight", "curve"), [0.7, 0.3]),
          lambda p: p["steps_seconds"], LO.gait_action(LO.run_gait))
_register("sneak", "locomotion", _loco_sample((0.35, 0.7), ("straight", "curve"), [0.8, 0.2]),
          lambda p: p["steps_seconds"] + 1.0, LO.sneak)
_register("side_step", "locomotion", lambda rng: {"direction": _side2(rng), "speed_mps": _u(0.3, 0.55)(rng),
                                                  "steps_seconds": _u(2.5, 4.5)(rng)},
          lambda p: p["steps_seconds"], LO.side_step)
_register("walk_backward", "locomotion", _loco_sample((0.45, 0.9), ("straight", "curve"), [0.8, 0.2]),
          lambda p: p["steps_seconds"], LO.walk_backward)
_register("hop", "locomotion", lambda rng: {"side": _pick(rng, ("both", "left", "right"), [0.5, 0.25, 0.25]),
                                            "speed_mps": _u(0.5, 1.1)(rng), "steps_seconds": _u(2.5, 4.0)(rng)},
          lambda p: p["steps_seconds"], LO.hop)
_register("turn", "locomotion", lambda rng: {"turn": _side2(rng), "angle": int(_pick(rng, (90, 90, 180, 135))),
                                             "cadence": _u(1.6, 2.2)(rng)},
          lambda p: 1.4 + p["angle"] / 90 * 0.6, LO.turn)
_register("spin", "locomotion", lambda rng: {"turn": _side2(rng), "angle": int(_pick(rng, (360, 360, 720))),
                                             "cadence": _u(2.4, 3.0)(rng), "arms_out": bool(rng.random() < 0.5)},
          lambda p: 1.2 + p["angle"] / 360 * 1.4, LO.turn)
_register("march", "locomotion", lambda rng: {"cadence": _u(1.6, 2.4)(rng), "knee_height": _u(0.18, 0.34)(rng),
                                              "steps_seconds": _u(2.5, 4.5)(rng)},
          lambda p: p["steps_seconds"], LO.march)
_register("wave", "arms", lambda rng: {"side": _side3(rng), "count": int(rng.integers(2, 6)),
                                       "height": _u(2.2, 2.7)(rng), "amplitude": _u(0.2, 0.4)(rng)},
          lambda p: 1.3 + p["count"] * 0.55, G.wave)
_register("clap", "arms", lambda rng: {"count": int(rng.integers(3, 9)), "height": _u(-0.05, 0.15)(rng)},
          lambda p: 1.2 + p["count"] * 0.45, G.clap)
_register("punch", "arms", lambda rng: {"side": _side3(rng), "count": int(rng.integers(1, 6))},
          lambda p: 1.2 + p["count"] * 0.5, G.punch)
_register("raise_arms", "arms", lambda rng: {"side": _side3(rng), "elev": _u(2.5, 3.0)(rng),
                                             "rise_s": _u(0.6, 1.1)(rng), "hold_s": _u(0.5, 1.5)(rng)},
          lambda p: 2 * p["rise_s"] + p["hold_s"] + 0.3, G.raise_arms)
_register("arm_circles", "arms", lambda rng: {"direction": _pick(rng, ("forward", "backward")),
                                              "count": int(rng.integers(2, 6)), "radius": _u(0.35, 0.7)(rng)},
          lambda p: 1.5 + p["count"] * 0.7, G.arm_circles)
_register("push", "arms", lambda rng: {"count": int(rng.integers(1, 4))}, lambda p: 1.4 + p["count"] * 0.8,
          G.push)
_register("jump", "whole_body", lambda rng: {"count": int(_pick(rng, (1, 1, 2, 3))), "height": _u(0.12, 0.3)(rng),
                                             "crouch": _u(0.12, 0.22)(rng), "flight_s": _u(0.3, 0.45)(rng),
                                             "distance": float(_pick(rng, (0.0, 0.0, 0.5, 0.8))),
                                             "arm_swing": _u(0.6, 1.0)(rng)},
          lambda p: 0.8 + p["count"] * 1.3, W.jump)
_register("crouch_jump", "whole_body", lambda rng: {"count": 1, "height": _u(0.3, 0.4)(rng),
                                                    "crouch": _u(0.3, 0.4)(rng), "flight_s": _u(0.45, 0.55)(rng),
                                                    "distance": 0.0, "arm_swing": 1.0},
          lambda p: 2.6, W.jump)
_register("jumping_jacks", "whole_body", lambda rng: {"count": int(rng.integers(2, 6)), "width": _u(0.26, 0.34)(rng),
                                                      "hop": _u(0.08, 0.13)(rng)},
          lambda p: 0.8 + p["count"] * 0.9, W.jumping_jacks)
_register("squat", "whole_body", lambda rng: {"count": int(rng.integers(1, 5)), "depth": _u(0.22, 0.36)(rng),
                                              "arms_forward": float(rng.random() < 0.6)},
          lambda p: 1.0 + p["count"] * 1.6, W.squat)
_register("kick", "sport", lambda rng: {"side": _side2(rng), "count": int(_pick(rng, (1, 1, 2, 3))),
                                        "height": _u(0.35, 0.75)(rng), "reach": _u(0.5, 0.7)(rng)},
          lambda p: 1.0 + p["count"] * 1.0, W.kick)
_register("lunge", "whole_body", lambda rng: {"side": _side2(rng), "length": _u(0.45, 0.65)(rng),
                                              "depth": _u(0.2, 0.3)(rng), "hands_on_hips": float(rng.random() < 0.5)},
          lambda p: 3.2, W.lunge)
_register("balance", "posture", lambda rng: {"side": _side2(rng), "lift": _u(0.18, 0.4)(rng),
                                             "forward": _u(-0.2, 0.25)(rng), "arms_out": float(rng.random() < 0.7)},
          lambda p: 3.5, W.balance)
_register("bow", "posture", lambda rng: {"depth": _u(0.5, 1.1)(rng), "down_s": _u(0.6, 1.0)(rng)},
          lambda p: 2 * p["down_s"] + 1.2, W.bow)
_register("stretch", "posture", lambda rng: {"kind": _pick(rng, ("overhead", "side", "toes")), "side": _side2(rng)},
          lambda p: 4.0, W.stretch)
_register("pick_up", "posture", lambda rng: {"side": _side2(rng), "knee_bend": _u(0.2, 0.38)(rng)},
          lambda p: 3.6, W.pick_up)
_register("sit_down", "posture", lambda rng: {"seat": _u(0.46, 0.56)(rng), "move_s": _u(1.2, 1.8)(rng),
                                              "hands_on_knees": float(rng.random() < 0.6)},
          lambda p: p["move_s"] + 1.2, lambda ctx, p, n: W.sit(ctx, p, n, True), position="last")
_register("stand_up", "posture", lambda rng: {"seat": _u(0.46, 0.56)(rng), "move_s": _u(1.2, 1.8)(rng),
                                              "hands_on_knees": float(rng.random() < 0.6)},
          lambda p: p["move_s"] + 1.0, lambda ctx, p, n: W.sit(ctx, p, n, False), position="first")
_register("dance", "whole_body", lambda rng: {"tempo": _u(1.6, 2.4)(rng), "step": _u(0.15, 0.3)(rng),
                                              "arms": _pick(rng, ("up", "bent"))},
          lambda p: 4.5, W.dance)
_register("golf_swing", "sport", lambda rng: {"side": _side2(rng), "backswing": _u(1.0, 1.4)(rng),
                                              "follow": _u(0.9, 1.3)(rng)},
          lambda p: 3.2, lambda ctx, p, n: G.swing(ctx, p, n, "golf"))
_register("bat_swing", "sport", lambda rng: {"side": _side2(rng), "backswing": _u(0.4, 0.7)(rng),
                                             "follow": _u(1.0, 1.4)(rng)},
          lambda p: 2.8, lambda ctx, p, n: G.swing(ctx, p, n, "bat"))
_register("throw", "sport", lambda rng: {"side": _side2(rng), "backswing": _u(0.5, 0.8)(rng),
                                         "follow": _u(0.5, 0.8)(rng)},
          lambda p: 2.6, lambda ctx, p, n: G.swing(ctx, p, n, "throw"))

ACTION_NAMES = tuple(ACTIONS)

