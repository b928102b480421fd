"""Captions from a small paraphrase grammar, with HumanML3D's word/POS tokens.

Every word the grammar can emit is written with its universal POS tag (`word/POS`, or `word/POS/lemma` for
an inflected noun or verb; `V:lemma` is a verb the sentence shape inflects), so the tokens are exact by
construction: no tagger is run. Tokens follow HumanML3D's text_process.py: punctuation dropped, nouns and
verbs lemmatised (except the word "left"), other words as written. A text line is

    caption#word/POS word/POS ...#start#end        (start = end = 0.0: the whole clip; else seconds)

Paraphrase comes from three independent choices: the subject (a person / someone / a man ...), the sentence
shape (present, progressive, past, fragment, "first ..., then ...", "after ...ing, ...") and the level of
detail per action (bare verb, + side / direction, + count / speed). Details that are stated are true of the
motion (they come from the same parameters). Mirrored copies swap left/right and clockwise/counterclockwise
word by word (`mirror_tokens`). Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import numpy as np

Token = tuple[str, str, str]           # (word as written, UPOS, lemma)

IRREGULAR_PAST = {"run": "ran", "go": "went", "throw": "threw", "hold": "held", "put": "put", "bend": "bent",
                  "stand": "stood", "sit": "sat", "get": "got", "rise": "rose", "swing": "swung", "spin": "spun",
                  "creep": "crept", "leap": "leapt", "take": "took", "make": "made", "do": "did", "wind": "wound"}
DOUBLE = {"jog", "run", "step", "sidestep", "hop", "clap", "spin", "squat", "sit", "get", "put", "stop", "trot"}
FLIP_WORDS = {"left": "right", "right": "left", "clockwise": "counterclockwise", "counterclockwise": "clockwise"}
NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine"}
SUBJECTS = (("a person", "n"), ("someone", "n"), ("the person", "n"), ("a man", "m"), ("the man", "m"),
            ("a woman", "f"), ("a human", "n"), ("this person", "n"), ("the woman", "f"), ("a figure", "n"),
            ("a guy", "m"), ("the figure", "n"), ("a person", "n"), ("a man", "m"))
POSSESSIVE = {"m": ("his",), "f": ("her",), "n": ("their", "his")}


def inflect(lemma: str, form: str) -> str:
    """Verb forms the grammar uses: base, 3sg ("walks"), ing ("walking"), past ("walked")."""
    if form == "base":
        return lemma
    if form == "3sg":
        if lemma in ("go", "do"):
            return lemma + "es"
        return lemma + ("es" if lemma.endswith(("s", "sh", "ch", "x")) else "s")
    if form == "ing":
        if lemma in DOUBLE:
            return lemma + lemma[-1] + "ing"
        if lemma.endswith("e") and not lemma.endswith(("ee", "oe")):
            return lemma[:-1] + "ing"
        return lemma + "ing"
    if lemma in IRREGULAR_PAST:
        return IRREGULAR_PAST[lemma]
    if lemma in DOUBLE:
        return lemma + lemma[-1] + "ed"
    return lemma + ("d" if lemma.endswith("e") else "ed")


def parse(markup: str, form: str) -> list[Token]:
    """'V:walk forward/ADV' -> tokens, with V: verbs in `form` (V0: always base form)."""
    out = []
    for item in markup.split():
        if item.startswith(("V:", "V0:")):
            lemma = item.split(":", 1)[1]
            out.append((inflect(lemma, "base" if item.startswith("V0:") else form), "VERB", lemma))
            continue
        parts = item.split("/")
        if len(parts) not in (2, 3):
            raise ValueError(f"caption grammar: bad token {item!r}; expected word/POS or word/POS/lemma")
        word, pos = parts[0], parts[1]
        out.append((word, pos, parts[2] if len(parts) == 3 else word))
    return out


def token_string(tokens: list[Token]) -> str:
    """HumanML3D's token field: lemma for NOUN/VERB (but 'left' kept), word otherwise; non-alphabetic dropped."""
    out = []
    for word, pos, lemma in tokens:
        if not word.isalpha():
            continue
        w = lemma if pos in ("NOUN", "VERB") and word != "left" else word
        out.append(f"{w}/{pos}")
    return " ".join(out)


def caption_text(tokens: list[Token]) -> str:
    text = " ".join(w for w, _, _ in tokens)
    return text.replace(" ,", ",") + "."


def mirror_tokens(tokens: list[Token]) -> list[Token]:
    """Swap left/right and clockwise/counterclockwise (the mirrored motion)."""
    return [(FLIP_WORDS.get(w, w), p, FLIP_WORDS.get(l, l)) for w, p, l in tokens]


def text_line(tokens: list[Token], start: float = 0.0, end: float = 0.0) -> str:
    return f"{caption_text(tokens)}#{token_string(tokens)}#{start:.1f}#{end:.1f}"


# ---------------------------------------------------------------------------------------------- phrases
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


def phrase(action: str, p: dict, detail: int, poss: str, rng) -> str:
    """One verb phrase (markup) for an action with params p at detail 0 (bare) .. 2 (everything)."""
    c = rng.choice
    side = p.get("side", "")
    if action in ("walk", "jog", "run", "sneak", "walk_backward"):
        verb = {"walk": c(["V:walk", "V:walk", "V:stroll"]) if p.get("speed_mps", 1) < 1.0 else "V:walk",
                "jog": c(["V:jog", "V:jog", "V:run lightly/ADV", "V:trot"]),
                "run": c(["V:run", "V:sprint"]) if p.get("speed_mps", 0) > 3.4 else (
                    c(["V:run", "V:dash"]) if p.get("speed_mps", 0) > 3.15 else "V:run"),
                "sneak": c(["V:sneak", "V:tiptoe", "V:creep", "V:walk stealthily/ADV"]),
                "walk_backward": c(["V:walk backward/ADV", "V:walk backwards/ADV", "V:step backwards/ADV",
                                    "V:move backward/ADV"])}[action]
        if action != "walk_backward" and (detail > 0 or rng.random() < 0.5) and p.get("path") != "circle":
            verb += c([" forward/ADV", " forward/ADV", " ahead/ADV", " forwards/ADV"])
        if action == "sneak" and detail > 1:
            verb += c([" in/ADP a/DET crouch/NOUN", " with/ADP {poss} knees/NOUN/knee bent/VERB/bend", ""])
        if detail == 0:
            return verb
        lo, hi = {"walk": (1.0, 1.45), "jog": (2.05, 2.45), "run": (3.15, 3.6)}.get(action, (0, 9))
        speed = _speed(p, lo, hi, rng, action == "walk") if detail > 1 else ""
        path = _path(p, rng)
        return _join(verb, speed, path) if rng.random() < 0.5 else _join(verb, path, speed) if "V:" not in path else _join(verb, speed, path)
    if action == "side_step":
        d = p["direction"]
        opts = [f"V:sidestep to/ADP the/DET {d}/NOUN", f"V:step sideways/ADV to/ADP the/DET {d}/NOUN",
                f"V:shuffle to/ADP {poss} {d}/NOUN", f"V:move sideways/ADV to/ADP the/DET {d}/NOUN"]
        return c(["V:sidestep", "V:step sideways/ADV", "V:shuffle sideways/ADV"]) if detail == 0 else c(opts)
    if action == "hop":
        if side == "both":
            return c(["V:hop forward/ADV", "V:hop"]) if detail == 0 else c(
                ["V:hop forward/ADV with/ADP both/DET feet/NOUN/foot", "V:hop forward/ADV with/ADP feet/NOUN/foot together/ADV",
                 "V:bounce forward/ADV on/ADP both/DET feet/NOUN/foot",
                 "V:jump forward/ADV repeatedly/ADV"])
        return c(["V:hop on/ADP one/NUM leg/NOUN", "V:hop forward/ADV on/ADP one/NUM foot/NOUN"]) if detail == 0 else c(
            [f"V:hop on/ADP {poss} {side}/ADJ leg/NOUN", f"V:hop forward/ADV on/ADP the/DET {side}/ADJ foot/NOUN",
             f"V:hop on/ADP {poss} {side}/ADJ foot/NOUN"])
    if action == "turn":
        t, a = p["turn"], p["angle"]
        if a >= 180:
            return c(["V:turn around/ADV", "V:turn to/PART V0:face the/DET other/ADJ way/NOUN", "V:turn around/ADV in/ADP place/NOUN"])
        if detail == 0:
            return c(["V:turn", f"V:turn {t}/ADV"])
        adv = "sharply/ADV " if a > 120 else ""
        return c([f"V:turn {adv}{t}/ADV", f"V:turn {adv}to/ADP the/DET {t}/NOUN", f"V:turn {t}/ADV in/ADP place/NOUN",
                  f"V:rotate {poss} body/NOUN to/ADP the/DET {t}/NOUN"] + ([f"V:turn ninety/NUM degrees/NOUN/degree to/ADP the/DET {t}/NOUN"] if a == 90 else []))
    if action == "spin":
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
    if action == "march":
        base = c(["V:march in/ADP place/NOUN", "V:march on/ADP the/DET spot/NOUN", "V:step in/ADP place/NOUN"])
        if detail > 1 and p["knee_height"] > 0.27:
            base = c([_join(base, "lifting/VERB/lift {poss} knees/NOUN/knee high/ADV"), "V:do high/ADJ knees/NOUN/knee in/ADP place/NOUN"])
        return base
    if action == "wave":
        if side == "both":
            opts = ["V:wave with/ADP both/DET hands/NOUN/hand", "V:wave both/DET arms/NOUN/arm above/ADP {poss} head/NOUN",
                    "V:raise both/DET hands/NOUN/hand and/CCONJ V:wave"]
        else:
            opts = [f"V:wave with/ADP {poss} {side}/ADJ hand/NOUN", f"V:wave {poss} {side}/ADJ hand/NOUN",
                    f"V:raise {poss} {side}/ADJ hand/NOUN and/CCONJ V:wave", f"V:wave {poss} {side}/ADJ arm/NOUN"]
        base = c(["V:wave", "V:wave hello/INTJ", "V:wave", "V:wave goodbye/INTJ"]) if detail == 0 else c(opts)
        if detail > 1:
            base = _join(base, c([_count(p["count"]), "from/ADP side/NOUN to/ADP side/NOUN", ""]))
        return base
    if action == "clap":
        base = c(["V:clap", "V:clap {poss} hands/NOUN/hand", "V:applaud"])
        if detail > 0:
            base = _join(base, c([_count(p["count"]), "in/ADP front/NOUN of/ADP {poss} chest/NOUN", _count(p["count"])]))
        return base
    if action == "punch":
        k = p["count"]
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
    if action == "raise_arms":
        if side == "both":
            opts = ["V:raise both/DET arms/NOUN/arm above/ADP {poss} head/NOUN", "V:put {poss} hands/NOUN/hand up/ADV",
                    "V:lift both/DET arms/NOUN/arm up/ADP", "V:raise {poss} arms/NOUN/arm and/CCONJ V:lower them/PRON"]
        else:
            opts = [f"V:raise {poss} {side}/ADJ arm/NOUN", f"V:lift {poss} {side}/ADJ hand/NOUN up/ADP",
                    f"V:raise {poss} {side}/ADJ arm/NOUN up/ADP and/CCONJ V:lower it/PRON", f"V:put {poss} {side}/ADJ hand/NOUN up/ADV"]
        return c(["V:raise {poss} arm/NOUN" if side != "both" else "V:raise {poss} arms/NOUN/arm", "V:put a/DET hand/NOUN up/ADV" if side != "both" else "V:put {poss} hands/NOUN/hand up/ADV"]) if detail == 0 else c(opts)
    if action == "arm_circles":
        d = p["direction"]
        base = c(["V:circle {poss} arms/NOUN/arm", "V:make circles/NOUN/circle with/ADP {poss} arms/NOUN/arm", "V:do arm/NOUN circles/NOUN/circle",
                  "V:rotate {poss} arms/NOUN/arm in/ADP circles/NOUN/circle", "V:swing {poss} arms/NOUN/arm in/ADP circles/NOUN/circle"])
        return _join(base, c([f"{d}/ADV", f"{d}/ADV with/ADP {poss} arms/NOUN/arm out/ADV", f"{d}/ADV"]) if detail > 0 else "")
    if action == "push":
        base = c(["V:push forward/ADV", "V:push something/PRON away/ADV", "V:push forward/ADV with/ADP both/DET hands/NOUN/hand"])
        return _join(base, _count(p["count"])) if detail > 1 else base
    if action in ("jump", "crouch_jump"):
        if action == "crouch_jump":
            return c(["V:crouch down/ADP and/CCONJ V:jump up/ADP", "V:squat low/ADV and/CCONJ V:leap into/ADP the/DET air/NOUN",
                      "V:crouch and/CCONJ V:jump high/ADV", "V:do a/DET squat/NOUN jump/NOUN"]) if detail else c(["V:crouch and/CCONJ V:jump", "V:jump from/ADP a/DET crouch/NOUN"])
        fwd = p.get("distance", 0) > 0
        base = c(["V:jump forward/ADV", "V:leap forward/ADV", "V:jump ahead/ADV"]) if fwd else c(
            ["V:jump", "V:jump up/ADP", "V:jump in/ADP place/NOUN"] + (["V:jump up/ADP and/CCONJ down/ADP"] if p["count"] > 1 else []))
        if detail == 0:
            return c(["V:jump", base])
        bits = [_count(p["count"])] + (["high/ADV"] if p["height"] > 0.24 else [])
        return _join(base, *[b for b in bits if rng.random() < 0.8 or detail > 1])
    if action == "jumping_jacks":
        k = p["count"]
        return c(["V:do jumping/NOUN/jumping jacks/NOUN/jack", "V:perform jumping/NOUN/jumping jacks/NOUN/jack",
                  "V:do star/NOUN jumps/NOUN/jump"]) if detail < 2 else c(
            [f"V:do {NUMBERS.get(k, str(k))}/NUM jumping/NOUN/jumping jacks/NOUN/jack", f"V:perform {NUMBERS.get(k, str(k))}/NUM jumping/NOUN/jumping jacks/NOUN/jack"])
    if action == "squat":
        k = p["count"]
        if detail == 0:
            return c(["V:squat", "V:squat down/ADP", "V:do squats/NOUN/squat" if k > 1 else "V:do a/DET squat/NOUN"])
        opts = [f"V:do {NUMBERS.get(k, 'a')}/{'NUM' if k > 1 else 'DET'} {'squats/NOUN/squat' if k > 1 else 'squat/NOUN'}",
                "V:squat down/ADP and/CCONJ V:stand back/ADV up/ADP" if k == 1 else _join("V:squat", _count(k)),
                "V:bend {poss} knees/NOUN/knee and/CCONJ V:lower {poss} body/NOUN" + ("" if k == 1 else " " + _count(k))]
        base = c(opts)
        return _join(base, "with/ADP {poss} arms/NOUN/arm held/VERB/hold out/ADV in/ADP front/NOUN") if detail > 1 and p["arms_forward"] else base
    if action == "kick":
        if detail == 0:
            return c(["V:kick", "V:kick something/PRON", "V:kick forward/ADV", "V:kick out/ADP"])
        base = c([f"V:kick with/ADP {poss} {side}/ADJ leg/NOUN", f"V:kick {poss} {side}/ADJ foot/NOUN forward/ADV",
                  f"V:kick something/PRON with/ADP {poss} {side}/ADJ leg/NOUN", f"V:kick forward/ADV with/ADP the/DET {side}/ADJ foot/NOUN"])
        extra = (["high/ADV"] if p["height"] > 0.6 else []) + ([_count(p["count"])] if p["count"] > 1 else [])
        return _join(base, *extra) if detail > 1 else base
    if action == "lunge":
        base = c(["V:lunge forward/ADV", "V:step forward/ADV into/ADP a/DET lunge/NOUN", "V:do a/DET lunge/NOUN"])
        if detail > 0:
            base = c([f"V:lunge forward/ADV with/ADP {poss} {side}/ADJ leg/NOUN", f"V:step forward/ADV with/ADP the/DET {side}/ADJ leg/NOUN into/ADP a/DET lunge/NOUN",
                      f"V:do a/DET lunge/NOUN with/ADP {poss} {side}/ADJ leg/NOUN"])
        return _join(base, "with/ADP {poss} hands/NOUN/hand on/ADP {poss} hips/NOUN/hip") if detail > 1 and p["hands_on_hips"] else base
    if action == "balance":
        other = "right" if side == "left" else "left"
        if detail == 0:
            return c(["V:balance on/ADP one/NUM leg/NOUN", "V:stand on/ADP one/NUM foot/NOUN"])
        base = c([f"V:stand on/ADP {poss} {side}/ADJ leg/NOUN", f"V:balance on/ADP the/DET {side}/ADJ foot/NOUN",
                  f"V:lift {poss} {other}/ADJ leg/NOUN and/CCONJ V:balance", f"V:raise {poss} {other}/ADJ foot/NOUN off/ADP the/DET ground/NOUN"])
        return _join(base, "with/ADP {poss} arms/NOUN/arm out/ADV") if detail > 1 and p["arms_out"] else base
    if action == "bow":
        base = c(["V:bow", "V:bow down/ADP", "V:bend forward/ADV at/ADP the/DET waist/NOUN", "V:take a/DET bow/NOUN"])
        if detail > 1:
            base = _join(base, "deeply/ADV" if p["depth"] > 0.85 else ("slightly/ADV" if p["depth"] < 0.65 else ""))
        return base
    if action == "stretch":
        k = p["kind"]
        if detail == 0:
            return c(["V:stretch", "V:do a/DET stretch/NOUN"]) if k != "toes" else c(["V:touch {poss} toes/NOUN/toe", "V:bend down/ADP"])
        if k == "overhead":
            return c(["V:stretch {poss} arms/NOUN/arm above/ADP {poss} head/NOUN", "V:reach up/ADP high/ADV", "V:stretch upwards/ADV",
                      "V:stretch {poss} arms/NOUN/arm up/ADP"])
        if k == "side":
            s = p["side"]
            return c([f"V:stretch to/ADP the/DET {s}/NOUN", f"V:lean to/ADP the/DET {s}/NOUN with/ADP {poss} arms/NOUN/arm up/ADV",
                      f"V:bend sideways/ADV to/ADP the/DET {s}/NOUN"])
        return c(["V:touch {poss} toes/NOUN/toe", "V:bend down/ADP to/PART V0:touch {poss} toes/NOUN/toe",
                  "V:bend forward/ADV and/CCONJ V:reach for/ADP the/DET floor/NOUN"])
    if action == "pick_up":
        if detail == 0:
            return c(["V:pick something/PRON up/ADP", "V:pick up/ADP something/PRON", "V:lift something/PRON off/ADP the/DET ground/NOUN"])
        return c(["V:pick up/ADP something/PRON from/ADP the/DET floor/NOUN",
                  f"V:bend down/ADP and/CCONJ V:pick up/ADP an/DET object/NOUN with/ADP {poss} {side}/ADJ hand/NOUN",
                  f"V:reach down/ADV with/ADP {poss} {side}/ADJ hand/NOUN and/CCONJ V:pick something/PRON up/ADP"])
    if action == "sit_down":
        base = c(["V:sit down/ADP", "V:sit down/ADP on/ADP a/DET chair/NOUN", "V:take a/DET seat/NOUN"])
        return _join(base, "with/ADP {poss} hands/NOUN/hand on/ADP {poss} knees/NOUN/knee") if detail > 1 and p["hands_on_knees"] else base
    if action == "stand_up":
        return c(["V:stand up/ADP", "V:get up/ADP"]) if detail == 0 else c(
            ["V:stand up/ADP from/ADP a/DET chair/NOUN", "V:get up/ADP from/ADP a/DET seated/ADJ position/NOUN", "V:rise from/ADP a/DET chair/NOUN"])
    if action == "dance":
        base = c(["V:dance", "V:dance from/ADP side/NOUN to/ADP side/NOUN", "V:sway and/CCONJ V:dance", "V:do some/DET dance/NOUN steps/NOUN/step",
                  "V:dance around/ADV"])
        if detail > 1:
            base = _join(base, "with/ADP {poss} arms/NOUN/arm raised/VERB/raise" if p["arms"] == "up" else "",
                         "energetically/ADV" if p["tempo"] > 2.1 else "")
        return base
    if action == "golf_swing":
        base = c(["V:swing a/DET golf/NOUN club/NOUN", "V:take a/DET golf/NOUN swing/NOUN", "V:play golf/NOUN", "V:make a/DET golf/NOUN swing/NOUN",
                  "V:swing a/DET club/NOUN"])
        return _join(base, f"{side}/ADJ handed/ADJ") if detail > 1 and rng.random() < 0.5 else base
    if action == "bat_swing":
        base = c(["V:swing a/DET baseball/NOUN bat/NOUN", "V:swing a/DET bat/NOUN", "V:take a/DET swing/NOUN with/ADP a/DET bat/NOUN",
                  "V:swing {poss} arms/NOUN/arm like/ADP a/DET batter/NOUN"])
        return _join(base, f"{side}/ADJ handed/ADJ") if detail > 1 and rng.random() < 0.5 else base
    if action == "throw":
        if detail == 0:
            return c(["V:throw", "V:throw something/PRON", "V:pitch a/DET ball/NOUN", "V:toss something/PRON"])
        return c([f"V:throw a/DET ball/NOUN with/ADP {poss} {side}/ADJ hand/NOUN", f"V:throw something/PRON with/ADP the/DET {side}/ADJ arm/NOUN",
                  f"V:pitch a/DET ball/NOUN with/ADP {poss} {side}/ADJ arm/NOUN", f"V:wind up/ADP and/CCONJ V:throw with/ADP the/DET {side}/ADJ hand/NOUN"])
    raise ValueError(f"captions: no phrases for action {action!r}")


# ---------------------------------------------------------------------------------------------- sentences
def _vp(action, p, detail, poss, rng, form) -> list[Token]:
    tagged = f"{poss}/DET"                     # f-string phrases insert it directly, plain ones via {poss}
    return parse(phrase(action, p, detail, tagged, rng).replace("{poss}", tagged), form)


def _subject(rng) -> tuple[list[Token], str]:
    text, g = SUBJECTS[int(rng.integers(len(SUBJECTS)))]
    words = text.split()
    toks = [(w, "PRON" if w == "someone" else ("DET" if i == 0 and len(words) > 1 else "NOUN"), w)
            for i, w in enumerate(words)]
    return toks, g


def _clauses(segs, rng, form, detail, poss, commas=True):
    """'vp1, vp2 and vp3' as tokens."""
    out = []
    for i, (a, p) in enumerate(segs):
        if i > 0:
            if i == len(segs) - 1:
                out += [("and", "CCONJ", "and")] + ([("then", "ADV", "then")] if rng.random() < 0.4 else [])
            else:
                out += [(",", "PUNCT", ",")] if commas else [("then", "ADV", "then")]
        out += _vp(a, p, detail[i], poss, rng, form)
    return out


def sentence(segs: list[tuple[str, dict]], rng: np.random.Generator, detail: list[int]) -> list[Token]:
    """One caption for a clip made of actions `segs` [(name, params), ...]."""
    subj, g = _subject(rng)
    poss = POSSESSIVE[g][int(rng.integers(len(POSSESSIVE[g])))]
    shapes = ["present", "present", "progressive", "past", "fragment"] + (["first_then", "after"] if len(segs) > 1 else [])
    shape = shapes[int(rng.integers(len(shapes)))]
    if shape == "present":
        return subj + _clauses(segs, rng, "3sg", detail, poss)
    if shape == "past":
        return subj + _clauses(segs, rng, "past", detail, poss)
    if shape == "progressive":
        aux = "was" if rng.random() < 0.3 else "is"
        return subj + [(aux, "AUX", "be")] + _clauses(segs, rng, "ing", detail, poss)
    if shape == "fragment":
        return subj + _clauses(segs, rng, "ing", detail, poss) if rng.random() < 0.6 else _clauses(segs, rng, "ing", detail, poss)
    if shape == "first_then":
        out = [("first", "ADV", "first")] + subj + _vp(*segs[0], detail[0], poss, rng, "3sg")
        for i, s in enumerate(segs[1:], 1):
            word = "finally" if (i == len(segs) - 1 and len(segs) > 2) else "then"
            out += [(",", "PUNCT", ",")] + ([("and", "CCONJ", "and")] if word == "finally" else []) + [(word, "ADV", word)]
            out += _vp(*s, detail[i], poss, rng, "3sg")
        return out
    # "after": after walking forward, a person turns left and waves
    out = [("after", "ADP", "after")] + _vp(*segs[0], detail[0], poss, rng, "ing") + [(",", "PUNCT", ",")] + subj
    return out + _clauses(segs[1:], rng, "3sg", detail[1:], poss)


def clip_captions(segs: list[tuple[str, dict]], rng: np.random.Generator, n: int = 3) -> list[list[Token]]:
    """n distinct captions for a clip; the first states every detail, the others vary the level of detail."""
    out, seen = [], set()
    for attempt in range(12 * n):
        if attempt == 0:
            detail = [2] * len(segs)
        else:
            detail = [int(rng.choice(3, p=[0.25, 0.4, 0.35])) for _ in segs]
        toks = sentence(segs, rng, detail)
        text = caption_text(toks)
        if text not in seen:
            seen.add(text)
            out.append(toks)
        if len(out) == n:
            break
    return out
