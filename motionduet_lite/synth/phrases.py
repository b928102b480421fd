"""How captions name each action: word lists in the caption grammar's markup, one `Phrases` per action.

Markup (captions.parse): `word/POS`, `word/POS/lemma`, `V:lemma` (a verb the sentence shape inflects), `V0:lemma`
(always the base form). Placeholders filled from the action's params: {poss} (his/her/their), {side}, {other}
(the other side), {d} (direction), {t} (turn side), {clock} (clockwise or counterclockwise for that turn).

    Phrases(bare=(...), detailed=(...))    detail 0 picks from `bare`, detail 1-2 from `detailed` (or `bare`)
    both_bare / both_detailed              used instead when params["side"] == "both"
    extra(base, p, detail, poss, rng)      appends what the params make true (a count, "high", "deeply") at
                                           detail 1-2
    wording(p, detail, poss, rng)          the whole phrase, for the actions whose wording follows the params
                                           (locomotion paths and speeds, turn angles, counts of jumps and squats)

Every Action in actions.ACTIONS carries its Phrases (`ACTIONS[name].phrases`); captions.phrase reads it.
Details that are stated are true of the motion: they come from the same params the motion was made with.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine"}


@dataclass(frozen=True)
class Phrases:
    bare: tuple[str, ...] = ()
    detailed: tuple[str, ...] = ()
    both_bare: tuple[str, ...] = ()
    both_detailed: tuple[str, ...] = ()
    extra: Callable | None = None
    wording: Callable | None = None

    def phrase(self, p: dict, detail: int, poss: str, rng) -> str:
        """One verb phrase (markup) for params p at detail 0 (bare) .. 2 (everything)."""
        if self.wording is not None:
            return self.wording(p, detail, poss, rng)
        both = p.get("side") == "both"
        bare = (self.both_bare if both and self.both_bare else self.bare)
        detailed = (self.both_detailed if both and self.both_detailed else self.detailed)
        base = fill(rng.choice(bare if detail == 0 or not detailed else detailed), p, poss)
        return self.extra(base, p, detail, poss, rng) if self.extra is not None else base


def fill(template: str, p: dict, poss: str) -> str:
    """Put the params' words into a template's placeholders."""
    side, turn = p.get("side", ""), p.get("turn", "left")
    return template.format(poss=poss, side=side, other="right" if side == "left" else "left",
                           d=p.get("direction", ""), t=turn,
                           clock="counterclockwise" if turn == "left" else "clockwise")


# ---------------------------------------------------------------------------------------------- shared bits
def _count(n: int, noun_ok: bool = True) -> str:
    if n == 1:
        return "once/ADV"
    if n == 2 and not noun_ok:
        return "twice/ADV"
    return f"{NUMBERS.get(n, str(n))}/NUM times/NOUN/time" if n != 2 else "twice/ADV"


def _speed(p: dict, lo: float, hi: float, rng, walking: bool = True) -> str:
    """A speed phrase when the speed is in the low or high part of the action's range, else nothing."""
    v = p.get("speed_mps", 0.0)
    if v < lo:
        return rng.choice(["slowly/ADV", "at/ADP a/DET slow/ADJ pace/NOUN", "leisurely/ADV"] if walking else
                          ["slowly/ADV", "at/ADP an/DET easy/ADJ pace/NOUN", "at/ADP a/DET moderate/ADJ pace/NOUN"])
    if v > hi:
        return rng.choice(["quickly/ADV", "briskly/ADV", "at/ADP a/DET fast/ADJ pace/NOUN"] if walking else
                          ["quickly/ADV", "fast/ADV", "at/ADP a/DET fast/ADJ pace/NOUN"])
    return ""


def _path(p: dict, rng) -> str:
    path, turn = p.get("path", "straight"), p.get("turn", "left")
    clock = "counterclockwise" if turn == "left" else "clockwise"
    if path == "curve":
        return rng.choice([f"in/ADP a/DET curve/NOUN to/ADP the/DET {turn}/NOUN", f"while/SCONJ curving/VERB/curve to/ADP the/DET {turn}/NOUN",
                           f"along/ADP a/DET path/NOUN that/PRON curves/VERB/curve {turn}/ADV", f"in/ADP an/DET arc/NOUN to/ADP the/DET {turn}/NOUN"])
    if path == "turn":
        if p["angle"] >= 180:
            return rng.choice(["and/CCONJ V:turn around/ADV", "then/ADV V:turn around/ADV", "and/CCONJ V:turn back/ADV"])
        adv = "slightly/ADV " if p["angle"] < 60 else ("sharply/ADV " if p["angle"] > 120 else "")
        return rng.choice([f"and/CCONJ V:turn {adv}{turn}/ADV", f"then/ADV V:turn {adv}to/ADP the/DET {turn}/NOUN",
                           f"and/CCONJ V:make a/DET {adv.replace('ly/ADV', '/ADJ')}{turn}/ADJ turn/NOUN"])
    if path == "circle":
        return rng.choice(["in/ADP a/DET circle/NOUN", f"in/ADP a/DET {clock}/ADJ circle/NOUN",
                           f"around/ADP in/ADP a/DET circle/NOUN {clock}/ADV"])
    return ""


def _join(*parts: str) -> str:
    return " ".join(x for x in parts if x)


# ---------------------------------------------------------------------------------------------- locomotion
LOCO_VERBS = {"jog": ("V:jog", "V:jog", "V:run lightly/ADV", "V:trot"),
              "sneak": ("V:sneak", "V:tiptoe", "V:creep", "V:walk stealthily/ADV"),
              "walk_backward": ("V:walk backward/ADV", "V:walk backwards/ADV", "V:step backwards/ADV",
                                "V:move backward/ADV")}
LOCO_FORWARD = (" forward/ADV", " forward/ADV", " ahead/ADV", " forwards/ADV")
LOCO_SPEED_RANGE = {"walk": (1.0, 1.45), "jog": (2.05, 2.45), "run": (3.15, 3.6)}   # m/s: slower / faster words


def _locomotion(action: str) -> Callable:
    def wording(p, detail, poss, rng):
        c, v = rng.choice, p.get("speed_mps")
        # every entry is drawn, in this order, whichever action it is: the draws fix the generated captions
        verb = {"walk": c(["V:walk", "V:walk", "V:stroll"]) if p.get("speed_mps", 1) < 1.0 else "V:walk",
                "jog": c(list(LOCO_VERBS["jog"])),
                "run": c(["V:run", "V:sprint"]) if (v or 0) > 3.4 else (c(["V:run", "V:dash"]) if (v or 0) > 3.15 else "V:run"),
                "sneak": c(list(LOCO_VERBS["sneak"])),
                "walk_backward": c(list(LOCO_VERBS["walk_backward"]))}[action]
        if action != "walk_backward" and (detail > 0 or rng.random() < 0.5) and p.get("path") != "circle":
            verb += c(list(LOCO_FORWARD))
        if action == "sneak" and detail > 1:
            verb += c([" in/ADP a/DET crouch/NOUN", " with/ADP {poss} knees/NOUN/knee bent/VERB/bend", ""])
        if detail == 0:
            return verb
        lo, hi = LOCO_SPEED_RANGE.get(action, (0, 9))
        speed = _speed(p, lo, hi, rng, action == "walk") if detail > 1 else ""
        path = _path(p, rng)
        return _join(verb, speed, path) if rng.random() < 0.5 else _join(verb, path, speed) if "V:" not in path else _join(verb, speed, path)
    return wording


def _turn(p, detail, poss, rng):
    c, t, a = rng.choice, p["turn"], p["angle"]
    if a >= 180:
        return c(["V:turn around/ADV", "V:turn to/PART V0:face the/DET other/ADJ way/NOUN", "V:turn around/ADV in/ADP place/NOUN"])
    if detail == 0:
        return c(["V:turn", f"V:turn {t}/ADV"])
    adv = "sharply/ADV " if a > 120 else ""
    return c([f"V:turn {adv}{t}/ADV", f"V:turn {adv}to/ADP the/DET {t}/NOUN", f"V:turn {t}/ADV in/ADP place/NOUN",
              f"V:rotate {poss} body/NOUN to/ADP the/DET {t}/NOUN"] + ([f"V:turn ninety/NUM degrees/NOUN/degree to/ADP the/DET {t}/NOUN"] if a == 90 else []))


def _spin(p, detail, poss, rng):
    c = rng.choice
    clock = "counterclockwise" if p["turn"] == "left" else "clockwise"
    base = c(["V:spin around/ADV", "V:spin in/ADP a/DET circle/NOUN", "V:turn around/ADV in/ADP a/DET full/ADJ circle/NOUN",
              "V:spin", "V:twirl around/ADV"])
    if detail == 0:
        return base
    extra = [f"{clock}/ADV", f"to/ADP the/DET {p['turn']}/NOUN"]
    if p["angle"] >= 720:
        extra = ["twice/ADV", f"twice/ADV {clock}/ADV"]
    out = _join(base, c(extra))
    return _join(out, "with/ADP {poss} arms/NOUN/arm out/ADV") if p.get("arms_out") and detail > 1 else out


def _march_extra(base, p, detail, poss, rng):
    if detail > 1 and p["knee_height"] > 0.27:
        return rng.choice([_join(base, "lifting/VERB/lift {poss} knees/NOUN/knee high/ADV"), "V:do high/ADJ knees/NOUN/knee in/ADP place/NOUN"])
    return base


# ---------------------------------------------------------------------------------------------- arms
def _wave_extra(base, p, detail, poss, rng):
    return _join(base, rng.choice([_count(p["count"]), "from/ADP side/NOUN to/ADP side/NOUN", ""])) if detail > 1 else base


def _clap_extra(base, p, detail, poss, rng):
    if detail > 0:
        return _join(base, rng.choice([_count(p["count"]), "in/ADP front/NOUN of/ADP {poss} chest/NOUN", _count(p["count"])]))
    return base


def _punch(p, detail, poss, rng):
    c, k, side = rng.choice, p["count"], p.get("side", "")
    if detail == 0:
        return c(["V:punch", "V:throw punches/NOUN/punch" if k > 1 else "V:throw a/DET punch/NOUN", "V:punch the/DET air/NOUN", "V:box"])
    if side == "both":
        opts = ["V:punch with/ADP both/DET fists/NOUN/fist", "V:throw punches/NOUN/punch with/ADP both/DET hands/NOUN/hand",
                "V:punch forward/ADV with/ADP alternating/VERB/alternate fists/NOUN/fist"]
    else:
        opts = [f"V:punch forward/ADV with/ADP {poss} {side}/ADJ fist/NOUN", f"V:punch with/ADP {poss} {side}/ADJ hand/NOUN",
                f"V:throw a/DET {side}/ADJ punch/NOUN" if k == 1 else f"V:throw {side}/ADJ punches/NOUN/punch"]
    base = c(opts)
    return _join(base, _count(k)) if detail > 1 and k > 1 and "punches" not in base else base


def _arm_circles_extra(base, p, detail, poss, rng):
    d = p["direction"]
    return _join(base, rng.choice([f"{d}/ADV", f"{d}/ADV with/ADP {poss} arms/NOUN/arm out/ADV", f"{d}/ADV"]) if detail > 0 else "")


def _count_extra(min_detail: int) -> Callable:
    def extra(base, p, detail, poss, rng):
        return _join(base, _count(p["count"])) if detail >= min_detail else base
    return extra


# ---------------------------------------------------------------------------------------------- whole body
def _jump(p, detail, poss, rng):
    c = rng.choice
    fwd = p.get("distance", 0) > 0
    base = c(["V:jump forward/ADV", "V:leap forward/ADV", "V:jump ahead/ADV"]) if fwd else c(
        ["V:jump", "V:jump up/ADP", "V:jump in/ADP place/NOUN"] + (["V:jump up/ADP and/CCONJ down/ADP"] if p["count"] > 1 else []))
    if detail == 0:
        return c(["V:jump", base])
    bits = [_count(p["count"])] + (["high/ADV"] if p["height"] > 0.24 else [])
    return _join(base, *[b for b in bits if rng.random() < 0.8 or detail > 1])


def _jumping_jacks(p, detail, poss, rng):
    k = p["count"]
    return rng.choice(["V:do jumping/NOUN/jumping jacks/NOUN/jack", "V:perform jumping/NOUN/jumping jacks/NOUN/jack",
                       "V:do star/NOUN jumps/NOUN/jump"]) if detail < 2 else rng.choice(
        [f"V:do {NUMBERS.get(k, str(k))}/NUM jumping/NOUN/jumping jacks/NOUN/jack", f"V:perform {NUMBERS.get(k, str(k))}/NUM jumping/NOUN/jumping jacks/NOUN/jack"])


def _squat(p, detail, poss, rng):
    c, k = rng.choice, p["count"]
    if detail == 0:
        return c(["V:squat", "V:squat down/ADP", "V:do squats/NOUN/squat" if k > 1 else "V:do a/DET squat/NOUN"])
    opts = [f"V:do {NUMBERS.get(k, 'a')}/{'NUM' if k > 1 else 'DET'} {'squats/NOUN/squat' if k > 1 else 'squat/NOUN'}",
            "V:squat down/ADP and/CCONJ V:stand back/ADV up/ADP" if k == 1 else _join("V:squat", _count(k)),
            "V:bend {poss} knees/NOUN/knee and/CCONJ V:lower {poss} body/NOUN" + ("" if k == 1 else " " + _count(k))]
    base = c(opts)
    return _join(base, "with/ADP {poss} arms/NOUN/arm held/VERB/hold out/ADV in/ADP front/NOUN") if detail > 1 and p["arms_forward"] else base


def _kick_extra(base, p, detail, poss, rng):
    extra = (["high/ADV"] if p["height"] > 0.6 else []) + ([_count(p["count"])] if p["count"] > 1 else [])
    return _join(base, *extra) if detail > 1 else base


LUNGE_DETAILED = ("V:lunge forward/ADV with/ADP {poss} {side}/ADJ leg/NOUN",
                  "V:step forward/ADV with/ADP the/DET {side}/ADJ leg/NOUN into/ADP a/DET lunge/NOUN",
                  "V:do a/DET lunge/NOUN with/ADP {poss} {side}/ADJ leg/NOUN")


def _lunge_extra(base, p, detail, poss, rng):
    if detail > 0:                       # the bare choice was drawn first, then the detailed one replaces it
        base = fill(rng.choice(LUNGE_DETAILED), p, poss)
    return _join(base, "with/ADP {poss} hands/NOUN/hand on/ADP {poss} hips/NOUN/hip") if detail > 1 and p["hands_on_hips"] else base


def _when(key: str, words: str, min_detail: int = 2) -> Callable:
    """Append `words` at detail >= min_detail when params[key] is true."""
    def extra(base, p, detail, poss, rng):
        return _join(base, words) if detail >= min_detail and p[key] else base
    return extra


def _bow_extra(base, p, detail, poss, rng):
    if detail > 1:
        return _join(base, "deeply/ADV" if p["depth"] > 0.85 else ("slightly/ADV" if p["depth"] < 0.65 else ""))
    return base


STRETCH = {"overhead": ("V:stretch {poss} arms/NOUN/arm above/ADP {poss} head/NOUN", "V:reach up/ADP high/ADV",
                        "V:stretch upwards/ADV", "V:stretch {poss} arms/NOUN/arm up/ADP"),
           "side": ("V:stretch to/ADP the/DET {side}/NOUN",
                    "V:lean to/ADP the/DET {side}/NOUN with/ADP {poss} arms/NOUN/arm up/ADV",
                    "V:bend sideways/ADV to/ADP the/DET {side}/NOUN"),
           "toes": ("V:touch {poss} toes/NOUN/toe", "V:bend down/ADP to/PART V0:touch {poss} toes/NOUN/toe",
                    "V:bend forward/ADV and/CCONJ V:reach for/ADP the/DET floor/NOUN")}


def _stretch(p, detail, poss, rng):
    k = p["kind"]
    if detail == 0:
        return rng.choice(["V:stretch", "V:do a/DET stretch/NOUN"]) if k != "toes" else rng.choice(["V:touch {poss} toes/NOUN/toe", "V:bend down/ADP"])
    return fill(rng.choice(STRETCH[k]), p, poss)


def _dance_extra(base, p, detail, poss, rng):
    if detail > 1:
        return _join(base, "with/ADP {poss} arms/NOUN/arm raised/VERB/raise" if p["arms"] == "up" else "",
                     "energetically/ADV" if p["tempo"] > 2.1 else "")
    return base


def _handed_extra(base, p, detail, poss, rng):
    return _join(base, f"{p.get('side', '')}/ADJ handed/ADJ") if detail > 1 and rng.random() < 0.5 else base


# ---------------------------------------------------------------------------------------------- the table
PHRASES: dict[str, Phrases] = {
    "walk": Phrases(wording=_locomotion("walk")),
    "jog": Phrases(wording=_locomotion("jog")),
    "run": Phrases(wording=_locomotion("run")),
    "sneak": Phrases(wording=_locomotion("sneak")),
    "walk_backward": Phrases(wording=_locomotion("walk_backward")),
    "side_step": Phrases(bare=("V:sidestep", "V:step sideways/ADV", "V:shuffle sideways/ADV"),
                         detailed=("V:sidestep to/ADP the/DET {d}/NOUN", "V:step sideways/ADV to/ADP the/DET {d}/NOUN",
                                   "V:shuffle to/ADP {poss} {d}/NOUN", "V:move sideways/ADV to/ADP the/DET {d}/NOUN")),
    "hop": Phrases(bare=("V:hop on/ADP one/NUM leg/NOUN", "V:hop forward/ADV on/ADP one/NUM foot/NOUN"),
                   detailed=("V:hop on/ADP {poss} {side}/ADJ leg/NOUN", "V:hop forward/ADV on/ADP the/DET {side}/ADJ foot/NOUN",
                             "V:hop on/ADP {poss} {side}/ADJ foot/NOUN"),
                   both_bare=("V:hop forward/ADV", "V:hop"),
                   both_detailed=("V:hop forward/ADV with/ADP both/DET feet/NOUN/foot",
                                  "V:hop forward/ADV with/ADP feet/NOUN/foot together/ADV",
                                  "V:bounce forward/ADV on/ADP both/DET feet/NOUN/foot", "V:jump forward/ADV repeatedly/ADV")),
    "turn": Phrases(wording=_turn),
    "spin": Phrases(wording=_spin),
    "march": Phrases(bare=("V:march in/ADP place/NOUN", "V:march on/ADP the/DET spot/NOUN", "V:step in/ADP place/NOUN"),
                     extra=_march_extra),
    "wave": Phrases(bare=("V:wave", "V:wave hello/INTJ", "V:wave", "V:wave goodbye/INTJ"),
                    detailed=("V:wave with/ADP {poss} {side}/ADJ hand/NOUN", "V:wave {poss} {side}/ADJ hand/NOUN",
                              "V:raise {poss} {side}/ADJ hand/NOUN and/CCONJ V:wave", "V:wave {poss} {side}/ADJ arm/NOUN"),
                    both_detailed=("V:wave with/ADP both/DET hands/NOUN/hand", "V:wave both/DET arms/NOUN/arm above/ADP {poss} head/NOUN",
                                   "V:raise both/DET hands/NOUN/hand and/CCONJ V:wave"),
                    extra=_wave_extra),
    "clap": Phrases(bare=("V:clap", "V:clap {poss} hands/NOUN/hand", "V:applaud"), extra=_clap_extra),
    "punch": Phrases(wording=_punch),
    "raise_arms": Phrases(bare=("V:raise {poss} arm/NOUN", "V:put a/DET hand/NOUN up/ADV"),
                          detailed=("V:raise {poss} {side}/ADJ arm/NOUN", "V:lift {poss} {side}/ADJ hand/NOUN up/ADP",
                                    "V:raise {poss} {side}/ADJ arm/NOUN up/ADP and/CCONJ V:lower it/PRON",
                                    "V:put {poss} {side}/ADJ hand/NOUN up/ADV"),
                          both_bare=("V:raise {poss} arms/NOUN/arm", "V:put {poss} hands/NOUN/hand up/ADV"),
                          both_detailed=("V:raise both/DET arms/NOUN/arm above/ADP {poss} head/NOUN", "V:put {poss} hands/NOUN/hand up/ADV",
                                         "V:lift both/DET arms/NOUN/arm up/ADP", "V:raise {poss} arms/NOUN/arm and/CCONJ V:lower them/PRON")),
    "arm_circles": Phrases(bare=("V:circle {poss} arms/NOUN/arm", "V:make circles/NOUN/circle with/ADP {poss} arms/NOUN/arm",
                                 "V:do arm/NOUN circles/NOUN/circle", "V:rotate {poss} arms/NOUN/arm in/ADP circles/NOUN/circle",
                                 "V:swing {poss} arms/NOUN/arm in/ADP circles/NOUN/circle"),
                           extra=_arm_circles_extra),
    "push": Phrases(bare=("V:push forward/ADV", "V:push something/PRON away/ADV", "V:push forward/ADV with/ADP both/DET hands/NOUN/hand"),
                    extra=_count_extra(2)),
    "jump": Phrases(wording=_jump),
    "crouch_jump": Phrases(bare=("V:crouch and/CCONJ V:jump", "V:jump from/ADP a/DET crouch/NOUN"),
                           detailed=("V:crouch down/ADP and/CCONJ V:jump up/ADP", "V:squat low/ADV and/CCONJ V:leap into/ADP the/DET air/NOUN",
                                     "V:crouch and/CCONJ V:jump high/ADV", "V:do a/DET squat/NOUN jump/NOUN")),
    "jumping_jacks": Phrases(wording=_jumping_jacks),
    "squat": Phrases(wording=_squat),
    "kick": Phrases(bare=("V:kick", "V:kick something/PRON", "V:kick forward/ADV", "V:kick out/ADP"),
                    detailed=("V:kick with/ADP {poss} {side}/ADJ leg/NOUN", "V:kick {poss} {side}/ADJ foot/NOUN forward/ADV",
                              "V:kick something/PRON with/ADP {poss} {side}/ADJ leg/NOUN",
                              "V:kick forward/ADV with/ADP the/DET {side}/ADJ foot/NOUN"),
                    extra=_kick_extra),
    "lunge": Phrases(bare=("V:lunge forward/ADV", "V:step forward/ADV into/ADP a/DET lunge/NOUN", "V:do a/DET lunge/NOUN"),
                     extra=_lunge_extra),
    "balance": Phrases(bare=("V:balance on/ADP one/NUM leg/NOUN", "V:stand on/ADP one/NUM foot/NOUN"),
                       detailed=("V:stand on/ADP {poss} {side}/ADJ leg/NOUN", "V:balance on/ADP the/DET {side}/ADJ foot/NOUN",
                                 "V:lift {poss} {other}/ADJ leg/NOUN and/CCONJ V:balance",
                                 "V:raise {poss} {other}/ADJ foot/NOUN off/ADP the/DET ground/NOUN"),
                       extra=_when("arms_out", "with/ADP {poss} arms/NOUN/arm out/ADV")),
    "bow": Phrases(bare=("V:bow", "V:bow down/ADP", "V:bend forward/ADV at/ADP the/DET waist/NOUN", "V:take a/DET bow/NOUN"),
                   extra=_bow_extra),
    "stretch": Phrases(wording=_stretch),
    "pick_up": Phrases(bare=("V:pick something/PRON up/ADP", "V:pick up/ADP something/PRON", "V:lift something/PRON off/ADP the/DET ground/NOUN"),
                       detailed=("V:pick up/ADP something/PRON from/ADP the/DET floor/NOUN",
                                 "V:bend down/ADP and/CCONJ V:pick up/ADP an/DET object/NOUN with/ADP {poss} {side}/ADJ hand/NOUN",
                                 "V:reach down/ADV with/ADP {poss} {side}/ADJ hand/NOUN and/CCONJ V:pick something/PRON up/ADP")),
    "sit_down": Phrases(bare=("V:sit down/ADP", "V:sit down/ADP on/ADP a/DET chair/NOUN", "V:take a/DET seat/NOUN"),
                        extra=_when("hands_on_knees", "with/ADP {poss} hands/NOUN/hand on/ADP {poss} knees/NOUN/knee")),
    "stand_up": Phrases(bare=("V:stand up/ADP", "V:get up/ADP"),
                        detailed=("V:stand up/ADP from/ADP a/DET chair/NOUN", "V:get up/ADP from/ADP a/DET seated/ADJ position/NOUN",
                                  "V:rise from/ADP a/DET chair/NOUN")),
    "dance": Phrases(bare=("V:dance", "V:dance from/ADP side/NOUN to/ADP side/NOUN", "V:sway and/CCONJ V:dance",
                           "V:do some/DET dance/NOUN steps/NOUN/step", "V:dance around/ADV"),
                     extra=_dance_extra),
    "golf_swing": Phrases(bare=("V:swing a/DET golf/NOUN club/NOUN", "V:take a/DET golf/NOUN swing/NOUN", "V:play golf/NOUN",
                                "V:make a/DET golf/NOUN swing/NOUN", "V:swing a/DET club/NOUN"),
                          extra=_handed_extra),
    "bat_swing": Phrases(bare=("V:swing a/DET baseball/NOUN bat/NOUN", "V:swing a/DET bat/NOUN",
                               "V:take a/DET swing/NOUN with/ADP a/DET bat/NOUN", "V:swing {poss} arms/NOUN/arm like/ADP a/DET batter/NOUN"),
                         extra=_handed_extra),
    "throw": Phrases(bare=("V:throw", "V:throw something/PRON", "V:pitch a/DET ball/NOUN", "V:toss something/PRON"),
                     detailed=("V:throw a/DET ball/NOUN with/ADP {poss} {side}/ADJ hand/NOUN",
                               "V:throw something/PRON with/ADP the/DET {side}/ADJ arm/NOUN",
                               "V:pitch a/DET ball/NOUN with/ADP {poss} {side}/ADJ arm/NOUN",
                               "V:wind up/ADP and/CCONJ V:throw with/ADP the/DET {side}/ADJ hand/NOUN")),
}
