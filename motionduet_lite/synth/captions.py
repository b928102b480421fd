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

from .actions import ACTIONS

Token = tuple[str, str, str]           # (word as written, UPOS, lemma)

IRREGULAR_PAST = {"run": "ran", "go": "went", "throw": "threw", "hold": "held", "put": "put", "bend": "bent",
                  "stand": "stood", "sit": "sat", "get": "got", "rise": "rose", "swing": "swung", "spin": "spun",
                  "creep": "crept", "leap": "leapt", "take": "took", "make": "made", "do": "did", "wind": "wound"}
DOUBLE = {"jog", "run", "step", "sidestep", "hop", "clap", "spin", "squat", "sit", "get", "put", "stop", "trot"}
FLIP_WORDS = {"left": "right", "right": "left", "clockwise": "counterclockwise", "counterclockwise": "clockwise"}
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


def phrase(action: str, p: dict, detail: int, poss: str, rng) -> str:
    """One verb phrase (markup) for an action with params p at detail 0 (bare) .. 2 (everything).

    The words live with the action in the registry: `actions.ACTIONS[action].phrases` (see phrases.py).
    """
    if action not in ACTIONS:
        raise ValueError(f"captions: no phrases for action {action!r}")
    return ACTIONS[action].phrases.phrase(p, detail, poss, rng)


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
