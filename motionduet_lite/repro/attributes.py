"""Attribute accuracy: does a motion do what its caption says? Checks on joint positions, a caption parser.

The generated captions come from known action parameters (synth/actions.py, synth/captions.py): which side,
which direction, how far to turn, how many times. Every stated detail can be measured on the joints (T, 22, 3)
(HumanML3D layout, Y up, the initial facing is read from the hips and shoulders of frame 0):

    attribute      values                     measured as
    wrist_up       left | right | both        which wrist rises > 0.4 m above its start (relative to the pelvis)
    punch_hand     left | right               which wrist reaches further forward of the chest, in the body frame
    kick_foot      left | right               which ankle rises higher above the floor
    kick_count     2, 3                       times an ankle rises > 0.25 m above the floor
    lifted_foot    left | right               which ankle is held higher on average (hop on one foot, balance)
    travel         forward | backward |       direction of the first stretch of the root's path against the
                   left | right               initial facing (and at least 0.3 m of travel)
    speed          walk:slow, run:fast, ...   95th percentile of the root's smoothed speed against the middle of
                                              that gait's speed range
    turn           left | right               sign of the net change of facing (left = counterclockwise)
    turn_angle     45 | 90 | 135 | 180 | ...  |net change of facing| inside the class's band (TURN_BANDS)
    jump_count     1, 2, 3                    flight phases (every foot joint > 4 cm above the floor)
    jump_high      true                       pelvis rise over its standing height > 0.18 m
    jacks_count    2..5                       times both wrists go above the head
    squat_count    1..4                       pelvis dips of > 12 cm below its standing height
    sit            down | up                  pelvis ends (down) / starts (up) > 0.2 m lower than it starts / ends
    in_place       true                       net root displacement < 0.4 m
    steps          true                       a gait (walk, jog, run) steps: the spread of one ankle's lead over
                                              the other along the facing (stride) > STEP_M; a glide stays near 0
    lean           left | right               side to which the head leans furthest from the pelvis
    reach_floor    true                       lowest wrist < 0.4 m above the floor
    pick_hand      left | right               which wrist gets lower

`parse_caption(text)` reads the attributes a caption states (the grammar is known, so a few patterns per
attribute suffice); `check(joints, key, value)` measures one. `validate` runs every check on ground-truth
motions and keeps the ones that pass at least `MIN_ACCURACY` of them; `attribute_accuracy` scores any motions
(a model's, the VAE's reconstructions) against their captions with the kept checks. Only single-action
captions are scored (a whole clip of one action, or a sub-segment caption with its crop): in a composition the
parser cannot tell which part of the motion an attribute belongs to.
Mirrored clips swap left and right in both the caption and the motion, so the same checks hold for them.
"""
from __future__ import annotations

import argparse
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .. import config as C
from .. import features as F
from ..dataset import FPS as DFPS
from ..dataset import read_captions, read_split
from ..io import load_json, save_json
from . import data_root, root_hash

MIN_ACCURACY = 0.95
FPS = 20
PELVIS, L_HIP, R_HIP, HEAD = 0, 1, 2, 15
L_ANKLE, R_ANKLE, L_FOOT, R_FOOT = 7, 8, 10, 11
L_SHOULDER, R_SHOULDER, L_WRIST, R_WRIST, SPINE3 = 16, 17, 20, 21, 9
FEET = (L_ANKLE, R_ANKLE, L_FOOT, R_FOOT)
SIDES = ("left", "right")
OTHER = {"left": "right", "right": "left"}
# |net facing change| (degrees) a turn class allows. "90" also covers the turn action's 135 degrees, which its
# bare captions ("turns left") state without the "sharply" of the detailed ones.
TURN_BANDS = {"45": (15, 75), "90": (60, 150), "ninety": (60, 120), "135": (105, 165), "180": (140, 220),
              "360": (290, 430), "720": (630, 810), "full": (290, 810), "circle": (270, 450),
              "curve": (35, 145)}
# middle of each gait's speed range between the "slow" and "fast" phrases (synth/captions.py: _speed)
SPEED_SPLIT = {"walk": (1.0 + 1.45) / 2, "jog": (2.05 + 2.45) / 2, "run": (3.15 + 3.6) / 2}
# a gait's stride (stride(): sd of the ankles' lead, m) must pass this; every ground-truth gait caption of the
# lite data does (results/lite/attribute_checks.json, check "steps")
STEP_M = 0.1
NUMBER_WORDS = {"once": 1, "twice": 2, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6,
                "seven": 7, "eight": 8, "nine": 9}
KEYS = ("wrist_up", "punch_hand", "kick_foot", "kick_count", "lifted_foot", "travel", "speed", "turn", "turn_angle",
        "jump_count", "jump_high", "jacks_count", "squat_count", "sit", "in_place", "steps", "lean", "reach_floor",
        "pick_hand")


# ---------------------------------------------------------------------------------------------- measures
def _joints(joints) -> np.ndarray:
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1:] != (22, 3) or len(j) < 2:
        raise ValueError(f"joints: expected (T >= 2, 22, 3) positions, got shape {j.shape}")
    if not np.isfinite(j).all():
        raise ValueError("joints: contain NaN or infinite values")
    return j


def facing(j: np.ndarray) -> np.ndarray:
    """Unit facing direction on XZ per frame (T, 2), from hips and shoulders (HumanML3D's rule)."""
    across = (j[:, R_HIP] - j[:, L_HIP]) + (j[:, R_SHOULDER] - j[:, L_SHOULDER])
    f = np.stack([across[:, 2], -across[:, 0]], -1)           # up x across, on (x, z)
    return f / np.maximum(np.linalg.norm(f, axis=-1, keepdims=True), 1e-9)


def yaw_degrees(j: np.ndarray) -> np.ndarray:
    """Facing angle per frame, unwrapped, degrees; increasing = turning left (counterclockwise from above)."""
    f = facing(j)
    return np.degrees(np.unwrap(np.arctan2(f[:, 0], f[:, 1])))


def _body_axes(j: np.ndarray, frame: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(forward, left) unit vectors on XZ at `frame`."""
    fwd = facing(j[frame:frame + 1])[0]
    return fwd, np.array([fwd[1], -fwd[0]])                    # left of +Z is +X


def _floor(j: np.ndarray) -> float:
    return float(j[:, FEET, 1].min())


def net_turn(j: np.ndarray) -> float:
    y = yaw_degrees(j)
    k = min(3, len(y))
    return float(y[-k:].mean() - y[:k].mean())


def _root_xz(j: np.ndarray) -> np.ndarray:
    return gaussian_filter1d(j[:, PELVIS][:, [0, 2]], 3.0, axis=0, mode="nearest")


def travel_direction(j: np.ndarray, stretch: float = 0.5, minimum: float = 0.3) -> tuple[str | None, float]:
    """Direction of the root's first `stretch` metres (or half its path) against the initial facing, and the
    path length. None when the root travels less than `minimum` metres."""
    xz = _root_xz(j)
    step = np.linalg.norm(np.diff(xz, axis=0), axis=-1)
    length = float(step.sum())
    if length < minimum:
        return None, length
    cum = np.concatenate([[0.0], np.cumsum(step)])
    k = int(np.searchsorted(cum, min(stretch, 0.5 * length)))
    d = xz[min(k, len(xz) - 1)] - xz[0]
    fwd, left = _body_axes(j)
    a = np.degrees(np.arctan2(d @ left, d @ fwd))              # 0 forward, +90 left
    label = "forward" if abs(a) <= 45 else "backward" if abs(a) >= 135 else ("left" if a > 0 else "right")
    return label, length


def root_speed(j: np.ndarray, fps: int = FPS) -> float:
    """95th percentile of the smoothed horizontal root speed (m/s): the cruising speed of a gait (short clips
    spend much of their time speeding up and slowing down)."""
    xz = _root_xz(j)
    v = np.linalg.norm(np.diff(xz, axis=0), axis=-1) * fps
    return float(np.percentile(v, 95))


def net_displacement(j: np.ndarray) -> float:
    """Distance (m) on the ground plane between the first and last root positions."""
    return float(np.linalg.norm(j[-1, PELVIS, [0, 2]] - j[0, PELVIS, [0, 2]]))


def stride(j: np.ndarray) -> float:
    """Spread (standard deviation over the clip, m) of the left ankle's lead over the right along each frame's
    facing: about 0.2-0.5 m for a walk or run, near 0 when the feet stay side by side (a glide). A measure, not
    one of the caption checks."""
    j = _joints(j)
    lead = np.einsum("tk,tk->t", (j[:, L_ANKLE] - j[:, R_ANKLE])[:, [0, 2]], facing(j))
    return float(lead.std())


def wrist_rise(j: np.ndarray) -> dict[str, float]:
    """Highest rise of each wrist above its first-frame height, relative to the pelvis (m)."""
    rel = j[:, [L_WRIST, R_WRIST], 1] - j[:, [PELVIS], 1]
    r = rel.max(0) - rel[0]
    return {"left": float(r[0]), "right": float(r[1])}


def wrist_reach(j: np.ndarray) -> dict[str, float]:
    """Furthest forward reach of each wrist in front of the upper spine, along each frame's facing (m),
    above its first-frame value."""
    f = facing(j)
    out = {}
    for side, w in zip(SIDES, (L_WRIST, R_WRIST)):
        d = np.einsum("tk,tk->t", (j[:, w] - j[:, SPINE3])[:, [0, 2]], f)
        out[side] = float(d.max() - d[0])
    return out


def ankle_height(j: np.ndarray, reduce: str = "max") -> dict[str, float]:
    """Height of each ankle above the clip's floor (m): its maximum, or its mean ('mean')."""
    h = j[:, [L_ANKLE, R_ANKLE], 1] - _floor(j)
    v = h.max(0) if reduce == "max" else h.mean(0)
    return {"left": float(v[0]), "right": float(v[1])}


def _runs(mask: np.ndarray, min_len: int = 1) -> int:
    """Number of runs of True of at least min_len frames."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    starts, ends = np.flatnonzero(~m[:-1] & m[1:]), np.flatnonzero(m[:-1] & ~m[1:])
    return int(np.sum(ends - starts >= min_len))


def flight_phases(j: np.ndarray, clearance: float = 0.04) -> int:
    """Phases of at least 2 frames with every foot joint more than `clearance` above the floor."""
    low = j[:, FEET, 1].min(1) - _floor(j)
    return _runs(low > clearance, 2)


def pelvis_rise(j: np.ndarray) -> float:
    """Highest pelvis height above its first-frame (standing) height (m)."""
    y = j[:, PELVIS, 1]
    return float(y.max() - y[0])


def arms_overhead(j: np.ndarray) -> int:
    """Times both wrists go above the head."""
    above = np.minimum(j[:, L_WRIST, 1], j[:, R_WRIST, 1]) > j[:, HEAD, 1]
    return _runs(gaussian_filter1d(above.astype(float), 1.0) > 0.5, 2)


def pelvis_dips(j: np.ndarray, depth: float = 0.12) -> int:
    """Times the pelvis goes more than `depth` below its first-frame height (and comes back half way)."""
    y = gaussian_filter1d(j[:, PELVIS, 1], 1.0)
    rel = y[0] - y
    count, down = 0, False
    for v in rel:
        if not down and v > depth:
            count, down = count + 1, True
        elif down and v < depth / 2:
            down = False
    return count


def head_lean(j: np.ndarray) -> dict[str, float]:
    """Largest lean of the head to each side of the pelvis, in the body frame of each frame (m)."""
    f = facing(j)
    left = np.stack([f[:, 1], -f[:, 0]], -1)
    d = np.einsum("tk,tk->t", (j[:, HEAD] - j[:, PELVIS])[:, [0, 2]], left)
    d = d - d[0]
    return {"left": float(d.max()), "right": float(-d.min())}


def wrist_low(j: np.ndarray) -> dict[str, float]:
    """Lowest height of each wrist above the floor (m)."""
    h = j[:, [L_WRIST, R_WRIST], 1].min(0) - _floor(j)
    return {"left": float(h[0]), "right": float(h[1])}


def _side_of(values: dict[str, float], minimum: float, ratio: float = 0.0) -> str | None:
    """The side whose value is larger, if it is at least `minimum` and leads the other by `ratio` of itself."""
    s = max(SIDES, key=lambda k: values[k])
    top, other = values[s], values[OTHER[s]]
    return s if top >= minimum and top - other >= ratio * top else None


# ---------------------------------------------------------------------------------------------- checks
def measure(joints, key: str, value=None):
    """What the motion shows for attribute `key` (same kinds of values as the parser's), plus a raw number."""
    j = _joints(joints)
    if key == "wrist_up":
        r = wrist_rise(j)
        up = [s for s in SIDES if r[s] > 0.4]
        return ("both" if len(up) == 2 else up[0] if up else None), r
    if key == "punch_hand":
        r = wrist_reach(j)
        return _side_of(r, 0.15, 0.25), r
    if key == "kick_foot":
        r = ankle_height(j)
        return _side_of(r, 0.25, 0.3), r
    if key == "lifted_foot":
        r = ankle_height(j, "mean")
        s = max(SIDES, key=lambda k: r[k])
        return (s if r[s] - r[OTHER[s]] > 0.05 else None), r
    if key == "travel":
        return travel_direction(j)
    if key == "speed":
        v = root_speed(j)
        gait = str(value).split(":")[0] if value else "walk"
        return f"{gait}:{'fast' if v > SPEED_SPLIT[gait] else 'slow'}", v
    if key == "turn":
        a = net_turn(j)
        return ("left" if a > 20 else "right" if a < -20 else None), a
    if key == "turn_angle":
        a = abs(net_turn(j))
        lo, hi = TURN_BANDS[str(value)]
        return (str(value) if lo <= a <= hi else None), a
    if key == "kick_count":
        h = j[:, [L_ANKLE, R_ANKLE], 1].max(1) - _floor(j)
        n = _runs(h > 0.25, 2)
        return n, n
    if key == "jump_count":
        n = flight_phases(j)
        return n, n
    if key == "jump_high":
        r = pelvis_rise(j)
        return r > 0.18, r
    if key == "jacks_count":
        n = arms_overhead(j)
        return n, n
    if key == "squat_count":
        n = pelvis_dips(j)
        return n, n
    if key == "sit":
        y = j[:, PELVIS, 1]
        k = min(3, len(y))
        d = float(y[-k:].mean() - y[:k].mean())
        return ("down" if d < -0.2 else "up" if d > 0.2 else None), d
    if key == "in_place":
        d = net_displacement(j)
        return d < 0.4, d
    if key == "steps":
        s = stride(j)
        return s > STEP_M, s
    if key == "lean":
        r = head_lean(j)
        return _side_of(r, 0.08, 0.3), r
    if key == "reach_floor":
        r = wrist_low(j)
        return min(r.values()) < 0.4, r
    if key == "pick_hand":
        r = wrist_low(j)
        s = min(SIDES, key=lambda k: r[k])
        return (s if r[OTHER[s]] - r[s] > 0.05 else None), r
    raise ValueError(f"attribute {key!r}: expected one of {', '.join(KEYS)}")


def check(joints, key: str, value) -> bool:
    """Does the motion show attribute `key` = `value`?"""
    got, _ = measure(joints, key, value)
    return got == value


# ---------------------------------------------------------------------------------------------- parser
_S = r"(left|right)"
_POSS = r"(?:his|her|their|the)"
_CLOCK = {"clockwise": "right", "counterclockwise": "left"}


def _count_after(text: str, start: int) -> int | None:
    """A count word in the rest of the phrase that starts at `start` (up to the next ',', 'and', 'then')."""
    rest = re.split(r",| and | then ", text[start:], maxsplit=1)[0]
    m = re.search(r"\b(once|twice|(one|two|three|four|five|six|seven|eight|nine) times)\b", rest)
    if not m:
        return None
    return NUMBER_WORDS[m.group(1).split()[0]]


def parse_caption(text: str) -> dict:
    """The attributes a generated caption states, {key: value} (keys in KEYS). Unstated ones are absent; an
    attribute stated twice with different values (a composition) is dropped."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError("caption: expected a non-empty string")
    t = " " + re.sub(r"\s+", " ", text.lower().strip().rstrip(".")) + " "
    found: dict[str, list] = {}

    def add(key, value):
        found.setdefault(key, []).append(value)

    # arms up: raise_arms and wave
    for m in re.finditer(rf"\bwav\w* (?:with )?{_POSS} {_S} (?:hand|arm)\b", t):
        add("wrist_up", m.group(1))
    for m in re.finditer(rf"\b(?:rais|lift|put)\w* {_POSS} {_S} (?:arm|hand)\b", t):
        add("wrist_up", m.group(1))
    if re.search(r"\bwav\w* (?:with )?both (?:hands|arms)\b|\b(?:rais|lift)\w* both (?:arms|hands)\b"
                 r"|\b(?:rais|lift)\w* (?:his|her|their) arms\b|\bput\w* (?:his|her|their) hands up\b", t):
        add("wrist_up", "both")
    # punches, kicks, feet
    for m in re.finditer(rf"\bpunch\w*(?: forward)? with {_POSS} {_S} (?:fist|hand)\b"
                         rf"|\b(?:throw|throws|throwing|threw) (?:a )?{_S} punch", t):
        add("punch_hand", m.group(1) or m.group(2))
    for m in re.finditer(rf"\bkick\w*[a-z ]*? {_S} (?:leg|foot)\b", t):
        add("kick_foot", m.group(1))
        n = _count_after(t, m.end())
        if n:
            add("kick_count", n)
    for m in re.finditer(rf"\bhop\w*(?: forward)? on {_POSS} {_S} (?:leg|foot)\b"
                         rf"|\b(?:stand|stands|standing|stood|balanc\w*) on {_POSS} {_S} (?:leg|foot)\b", t):
        add("lifted_foot", OTHER[m.group(1) or m.group(2)])
    for m in re.finditer(rf"\b(?:lift|rais)\w* {_POSS} {_S} (?:leg|foot)\b", t):
        add("lifted_foot", m.group(1))
    # travel
    if re.search(r"\b(?:walk|step|move)\w* backwards?\b", t):
        add("travel", "backward")
    for m in re.finditer(rf"\b(?:sidestep\w*|sideways|shuffl\w*) to (?:the|his|her|their) {_S}\b", t):
        if not re.search(r"\bbend\w* sideways|\bbent sideways", t[max(0, m.start() - 8):m.end()]):
            add("travel", m.group(1))
    if re.search(r"\b(?:walk|stroll|jog|trot|run|ran|sprint|dash|sneak|tiptoe|creep|crept|hop|bounc|jump|leap)\w*"
                 r"(?: \w+ly)? (?:forward|forwards|ahead)\b", t):
        add("travel", "forward")
    # speed of a gait
    gait = None
    if re.search(r"\b(?:jog|trot)\w*\b|\b(?:run|runs|running|ran) lightly\b", t):
        gait = "jog"
    elif re.search(r"\b(?:run|runs|running|ran|sprint\w*|dash\w*)\b", t):
        gait = "run"
    elif re.search(r"\b(?:walk|stroll)\w*\b", t) and not re.search(r"\bwalk\w* (?:backwards?|stealthily)\b", t):
        gait = "walk"
    stepping = re.search(r"\b(?:walk|stroll|jog|trot|sprint|dash)\w*\b|\b(?:run|runs|running|ran)\b", t)
    if stepping and not re.search(r"\bin place\b|\bon the spot\b", t):
        add("steps", True)
    if gait:
        if re.search(r"\bslowly\b|\bat a slow pace\b|\bleisurely\b|\bat an easy pace\b|\bat a moderate pace\b", t):
            add("speed", f"{gait}:slow")
        if re.search(r"\bquickly\b|\bbriskly\b|\bat a fast pace\b|\bfast\b", t):
            add("speed", f"{gait}:fast")
    # turning: spins, circles, curves, turns
    spin = re.search(r"\b(?:spin|spins|spinning|spun|twirl\w*)\b|\bturn\w* around in a full circle\b", t)
    if spin:
        rest = t[spin.start():]
        rest = re.split(r",| then ", rest, maxsplit=1)[0]
        sense = re.search(r"\b(clockwise|counterclockwise)\b|\bto the (left|right)\b", rest)
        twice = re.search(r"\btwice\b", rest)
        if sense:
            add("turn", _CLOCK.get(sense.group(1)) if sense.group(1) else sense.group(2))
        add("turn_angle", "720" if twice else ("360" if sense else "full"))
    circle = re.search(r"\bin a (?:(clockwise|counterclockwise) )?circle\b(?: (clockwise|counterclockwise)\b)?", t)
    if circle and not spin:
        clock = circle.group(1) or circle.group(2)
        if clock:
            add("turn", _CLOCK[clock])
        add("turn_angle", "circle")
    for m in re.finditer(rf"\b(?:in a curve|curving|in an arc) to the {_S}\b|\bpath that curves {_S}\b", t):
        add("turn", m.group(1) or m.group(2))
        add("turn_angle", "curve")
    if not spin:
        if re.search(r"\bturn\w* (?:around|back)\b|\bturn\w* to face the other way\b", t):
            add("turn_angle", "180")
        for m in re.finditer(rf"\bturn\w* (?:(slightly|sharply) )?(?:to the )?{_S}\b"
                             rf"|\bturn\w* ninety degrees to the {_S}\b"
                             rf"|\brotat\w* {_POSS} body to the {_S}\b"
                             rf"|\bma(?:ke|kes|king|de) a (?:(slight|sharp) )?{_S} turn\b", t):
            g = m.groups()
            side = g[1] or g[2] or g[3] or g[5]
            adv = g[0] or g[4]
            add("turn", side)
            add("turn_angle", "ninety" if g[2] else "45" if adv in ("slightly", "slight")
                else "135" if adv in ("sharply", "sharp") else "90")
    # jumps
    jumping = [m for m in re.finditer(r"\b(?:jump|jumps|jumped|jumping|leap|leaps|leapt|leaping)\b", t)
               if not t.startswith(" jacks", m.end()) and not t.startswith(" forward repeatedly", m.end())]
    crouch_jump = re.search(r"\bcrouch\w*(?: down)? and jump|\bsquat\w* low and leap|\bsquat jump\b"
                            r"|\bjump\w* from a crouch\b", t)
    if crouch_jump:
        add("jump_count", 1)
    else:
        for m in jumping:
            if t[m.start() - 5:m.start()] == "star ":
                continue
            n = _count_after(t, m.end())
            if n:
                add("jump_count", n)
    for m in jumping:
        rest = re.split(r",| and (?!jump)| then ", t[m.end():], maxsplit=1)[0]
        if re.search(r"\bhigh\b", rest):
            add("jump_high", True)
    m = re.search(r"\b(two|three|four|five|six|seven|eight|nine) jumping jacks\b", t)
    if m:
        add("jacks_count", NUMBER_WORDS[m.group(1)])
    # squats, sitting, standing up
    if not crouch_jump:
        m = re.search(r"\bd(?:o|oes|oing|id) (two|three|four|five) squats\b", t)
        if m:
            add("squat_count", NUMBER_WORDS[m.group(1)])
        if re.search(r"\bd(?:o|oes|oing|id) a squat\b(?! jump)|\bsquat\w* down and stand\w* back up\b", t):
            add("squat_count", 1)
        m = re.search(r"\bsquat(?:s|ted|ting)?\b(?! down)(?! low)", t)
        if m:
            n = _count_after(t, m.end())
            if n:
                add("squat_count", n)
        m = re.search(r"\b(?:bend|bends|bending|bent) \w+ knees and lower\w* \w+ body\b", t)
        if m:
            add("squat_count", _count_after(t, m.end()) or 1)
    if re.search(r"\b(?:sit|sits|sitting|sat) down\b|\bt(?:ake|akes|aking|ook) a seat\b", t):
        add("sit", "down")
    if re.search(r"\b(?:stand|stands|standing|stood|get|gets|getting|got) up\b|\b(?:rise|rises|rising|rose) from\b",
                 t):
        add("sit", "up")
    # in place, leaning, reaching the floor
    if re.search(r"\bin place\b|\bon the spot\b", t):
        add("in_place", True)
    for m in re.finditer(rf"\bstretch\w* to the {_S}\b|\blean\w* to the {_S}\b|\b(?:bend|bends|bending|bent) "
                         rf"sideways to the {_S}\b", t):
        add("lean", m.group(1) or m.group(2) or m.group(3))
    if re.search(r"\btouch\w* (?:his|her|their) toes\b|\breach\w* for the floor\b|\bpick\w* (?:up )?(?:something|an "
                 r"object)\b|\bpick\w* up (?:something|an object)\b|\blift\w* something off the ground\b", t):
        add("reach_floor", True)
    for m in re.finditer(rf"\bpick\w* up an object with {_POSS} {_S} hand\b|\breach\w* down with {_POSS} {_S} hand\b",
                         t):
        add("pick_hand", m.group(1) or m.group(2))
    return {k: v[0] for k, v in found.items() if len(set(v)) == 1}


def composed(text: str) -> bool:
    """True for captions of the grammar's composition shapes ("first ..., then ...", "after ...", lists)."""
    t = " " + text.lower() + " "
    return bool(re.search(r",| then | first | after | finally ", t))


# ---------------------------------------------------------------------------------------------- scoring
def score(joints, attributes: Mapping, keys: Iterable[str] | None = None) -> dict[str, bool]:
    """{key: passed} for the stated attributes (restricted to `keys`, e.g. the checks kept by `validate`)."""
    keep = set(KEYS if keys is None else keys)
    j = _joints(joints)
    return {k: check(j, k, v) for k, v in attributes.items() if k in keep and k in KEYS}


def tally(results: Iterable[dict[str, bool]]) -> dict:
    """Per-check and overall accuracy of many `score` results: {"overall": {...}, "checks": {key: {...}}}."""
    per: dict[str, list[bool]] = {}
    for r in results:
        for k, ok in r.items():
            per.setdefault(k, []).append(bool(ok))
    checks = {k: {"n": len(v), "correct": int(sum(v)), "accuracy": float(np.mean(v))} for k, v in sorted(per.items())}
    allv = [x for v in per.values() for x in v]
    n = len(allv)
    acc = float(np.mean(allv)) if n else float("nan")
    return {"overall": {"n": n, "correct": int(sum(allv)), "accuracy": acc, "interval": binomial_interval(acc, n)},
            "checks": checks}


def binomial_interval(p: float, n: int, z: float = 1.96) -> float:
    """Half-width of the 95% Wilson interval of a proportion p over n trials (not 0 at p = 0 or 1; nan for n = 0)."""
    if n == 0 or not np.isfinite(p):
        return float("nan")
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(half)


def kept_checks(validation: Mapping, min_accuracy: float = MIN_ACCURACY) -> list[str]:
    """The checks whose ground-truth accuracy is at least `min_accuracy` (a `validate` result or its 'checks')."""
    checks = validation.get("checks", validation)
    return sorted(k for k, c in checks.items() if c["accuracy"] >= min_accuracy)


# ---------------------------------------------------------------------------------------------- ground truth
def single_action_items(root, split: str = "test", ids: Iterable[str] | None = None,
                        min_frames: int = 40, max_frames: int = 196) -> list[tuple[str, np.ndarray, list[str]]]:
    """(item id, joints (T, 22, 3), captions) of every single-action item of a split: whole clips of one action
    (their whole-clip captions) and each sub-segment of a composition (its own caption, its crop), as the
    dataset loader makes items. Joints are recovered from the 263 features (features.features_to_joints)."""


    root = Path(root)
    meta_path = root / "metadata.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path}: the attribute checks need the generator's metadata (a dataset "
                                "built by `motionduet-lite data build`)")
    clips = load_json(meta_path).get("clips", {})
    wanted = read_split(root, split)
    if ids is not None:
        keep = set(ids)
        wanted = [i for i in wanted if i in keep]
    out = []
    for cid in wanted:
        if cid not in clips:
            raise ValueError(f"{meta_path}: clips: no entry for {cid!r} (listed in split {split!r})")
        feats = np.load(root / "new_joint_vecs" / f"{cid}.npy", allow_pickle=False)
        caps = read_captions(root / "texts" / f"{cid}.txt")
        whole = [c.text for c in caps if c.start == 0.0 and c.end == 0.0]
        segs = [c for c in caps if not (c.start == 0.0 and c.end == 0.0)]
        if len(clips[cid]["segments"]) == 1 and whole and len(feats) >= min_frames:
            out.append((cid, F.features_to_joints(feats[:max_frames]), whole))
        for k, c in enumerate(segs):
            crop = feats[int(c.start * DFPS):int(c.end * DFPS)]
            if len(crop) >= min_frames:
                out.append((f"{cid}#{k}", F.features_to_joints(crop[:max_frames]), [c.text]))
    return out


def validate(items, min_accuracy: float = MIN_ACCURACY) -> dict:
    """Every check on ground-truth motions [(id, joints, captions)], each caption scored: per-check accuracy,
    which checks are kept (>= min_accuracy) and which excluded, and the kept checks' overall accuracy."""
    results, failures, mirrored = [], {}, []
    for item_id, joints, captions in items:
        for cap in captions:
            r = score(joints, parse_caption(cap))
            results.append(r)
            mirrored.append(str(item_id).startswith("M"))
            for k, ok in r.items():
                if not ok and len(failures.setdefault(k, [])) < 5:
                    failures[k].append({"id": item_id, "caption": cap,
                                        "measured": _jsonable(measure(joints, k, parse_caption(cap)[k])[1])})
    t = tally(results)
    kept = kept_checks(t, min_accuracy)
    overall = tally([{k: v for k, v in r.items() if k in kept} for r in results])["overall"]
    # mirrored clips (IDs "M...") swap left and right in caption and motion: the same checks must hold on both
    halves = {name: tally([r for r, m in zip(results, mirrored) if m == flag])
              for name, flag in (("original", False), ("mirrored", True))}
    for k, c in t["checks"].items():
        c.update({f"accuracy_{name}": h["checks"].get(k, {}).get("accuracy") for name, h in halves.items()})
    return {"min_accuracy": min_accuracy, "captions": len(results), "items": len(items),
            "checks": t["checks"], "kept": kept, "excluded": sorted(set(t["checks"]) - set(kept)),
            "kept_overall": overall, "by_mirror": {k: h["overall"] for k, h in halves.items()},
            "failures": failures}


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (np.floating, float)):
        return round(float(x), 4)
    if isinstance(x, (np.integer, int)):
        return int(x)
    return x


# ---------------------------------------------------------------------------------------------- from parameters
def attributes_of(action: str, params: Mapping) -> dict:
    """Everything an action's parameters imply, in the parser's terms (metadata.json 'segments' hold them):
    a caption may state any subset of it. Used to test the parser and to read intended attributes."""
    p, out = dict(params), {}
    side = p.get("side")
    if action in ("raise_arms", "wave") and side:
        out["wrist_up"] = side
    if action == "punch" and side in SIDES:
        out["punch_hand"] = side
    if action == "kick":
        out["kick_foot"] = side
        if p["count"] > 1:
            out["kick_count"] = p["count"]
    if action == "hop" and side in SIDES:
        out["lifted_foot"] = OTHER[side]
    if action == "balance":
        out["lifted_foot"] = OTHER[side]
    if action in ("walk", "jog", "run", "sneak", "walk_backward", "hop") or (
            action == "jump" and p.get("distance", 0) > 0):
        out["travel"] = "backward" if action == "walk_backward" else "forward"
    if action == "side_step":
        out["travel"] = p["direction"]
    if action in ("walk", "jog", "run", "sneak", "walk_backward"):
        out["steps"] = True
    if action in SPEED_SPLIT:
        v, mid = p["speed_mps"], SPEED_SPLIT[action]
        out["speed"] = f"{action}:{'fast' if v > mid else 'slow'}"
    path = p.get("path")
    if action in ("turn", "spin") or path in ("turn", "curve", "circle"):
        out["turn"] = p["turn"]
        a = p["angle"]
        out["turn_angle"] = {45: "45", 90: "90", 135: "135", 180: "180", 360: "360", 720: "720"}.get(a, "curve") \
            if path != "circle" else "circle"
        if path == "curve":
            out["turn_angle"] = "curve"
    if action in ("jump", "crouch_jump"):
        out["jump_count"] = p["count"]
        if p["height"] > 0.24:
            out["jump_high"] = True
    if action == "jumping_jacks":
        out["jacks_count"] = p["count"]
    if action == "squat":
        out["squat_count"] = p["count"]
    if action in ("sit_down", "stand_up"):
        out["sit"] = "down" if action == "sit_down" else "up"
    if action in ("march", "turn", "spin") or (action == "jump" and p.get("distance", 0) == 0):
        out["in_place"] = True
    if action == "stretch" and p.get("kind") == "side":
        out["lean"] = side
    if action == "pick_up" or (action == "stretch" and p.get("kind") == "toes"):
        out["reach_floor"] = True
    if action == "pick_up":
        out["pick_hand"] = side
    return out


def consistent(parsed: Mapping, truth: Mapping) -> dict[str, bool]:
    """{key: agrees} for every parsed attribute against the parameters' attributes (`attributes_of`); a turn
    class agrees when the true angle lies in its band, a parsed key the action does not imply disagrees."""
    out = {}
    for k, v in parsed.items():
        if k not in truth:
            out[k] = False
        elif k == "turn_angle":
            t = truth[k]
            nominal = {"45": 45, "90": 90, "135": 135, "180": 180, "360": 360, "720": 720, "circle": 360}.get(t)
            lo, hi = TURN_BANDS[v]
            out[k] = (v == t) or (nominal is not None and lo <= nominal <= hi and v != "curve")
        else:
            out[k] = truth[k] == v
    return out


def main(argv: list[str] | None = None) -> int:
    """python -m motionduet_lite.repro.attributes --profile lite --split all --out results/lite/attribute_checks.json

    Validates every check on a split's ground-truth single-action captions of the profile's dataset."""


    p = argparse.ArgumentParser(description=main.__doc__.split("\n")[0])
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("--split", default="test")
    p.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE")
    p.add_argument("--out", default="")
    args = p.parse_args(argv)
    cfg = C.load(args.profile, args.set)
    root = data_root(cfg)
    v = validate(single_action_items(root, args.split, min_frames=cfg.data.min_frames, max_frames=cfg.data.max_frames))
    v["dataset"] = {"profile": args.profile, "split": args.split, "data": root_hash(Path(root))}
    for k, c in v["checks"].items():
        print(f"{k:12s} {c['n']:6d} captions  accuracy {c['accuracy']:.4f}  {'kept' if k in v['kept'] else 'EXCLUDED'}")
    print(f"kept checks overall: {v['kept_overall']['accuracy']:.4f} over {v['kept_overall']['n']}")
    if args.out:
        save_json(args.out, v)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
