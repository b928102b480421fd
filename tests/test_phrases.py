"""Caption phrases live with each action in the registry; the captions they make are fixed by the seed."""
import numpy as np
import pytest

from motionduet_lite.synth import captions
from motionduet_lite.synth.actions import ACTIONS, mirror_params
from motionduet_lite.synth.phrases import PHRASES, Phrases

# captions of two fixed clips (three captions each), written when the phrases moved into the registry
GOLDEN = {
    "1": [
        [
            "wave",
            "kick"
        ],
        [
            "the man waves his right hand from side to side and then kicks something with his right leg.#the/DET man/NOUN wave/VERB his/DET right/ADJ hand/NOUN from/ADP side/NOUN to/ADP side/NOUN and/CCONJ then/ADV kick/VERB something/PRON with/ADP his/DET right/ADJ leg/NOUN#0.0#0.0",
            "the figure waved their right arm five times and kicked their right foot forward.#the/DET figure/NOUN wave/VERB their/DET right/ADJ arm/NOUN five/NUM time/NOUN and/CCONJ kick/VERB their/DET right/ADJ foot/NOUN forward/ADV#0.0#0.0",
            "a person waved hello and kicked with their right leg.#a/DET person/NOUN wave/VERB hello/INTJ and/CCONJ kick/VERB with/ADP their/DET right/ADJ leg/NOUN#0.0#0.0"
        ]
    ],
    "2": [
        [
            "lunge",
            "turn",
            "throw"
        ],
        [
            "this person lunges forward with their right leg with their hands on their hips, turns left in place and then pitches a ball with their right arm.#this/DET person/NOUN lunge/VERB forward/ADV with/ADP their/DET right/ADJ leg/NOUN with/ADP their/DET hand/NOUN on/ADP their/DET hip/NOUN turn/VERB left/ADV in/ADP place/NOUN and/CCONJ then/ADV pitch/VERB a/DET ball/NOUN with/ADP their/DET right/ADJ arm/NOUN#0.0#0.0",
            "after doing a lunge with his right leg with his hands on his hips, a human turns to the left and then throws something with the right arm.#after/ADP do/VERB a/DET lunge/NOUN with/ADP his/DET right/ADJ leg/NOUN with/ADP his/DET hand/NOUN on/ADP his/DET hip/NOUN a/DET human/NOUN turn/VERB to/ADP the/DET left/NOUN and/CCONJ then/ADV throw/VERB something/PRON with/ADP the/DET right/ADJ arm/NOUN#0.0#0.0",
            "after doing a lunge with his right leg, a person turns ninety degrees to the left and pitches a ball with his right arm.#after/ADP do/VERB a/DET lunge/NOUN with/ADP his/DET right/ADJ leg/NOUN a/DET person/NOUN turn/VERB ninety/NUM degree/NOUN to/ADP the/DET left/NOUN and/CCONJ pitch/VERB a/DET ball/NOUN with/ADP his/DET right/ADJ arm/NOUN#0.0#0.0"
        ]
    ]
}


def test_every_action_has_its_phrases():
    assert set(PHRASES) == set(ACTIONS)
    assert all(isinstance(a.phrases, Phrases) and a.phrases is PHRASES[n] for n, a in ACTIONS.items())
    with pytest.raises(ValueError, match="no phrases"):
        captions.phrase("moonwalk", {}, 0, "his/DET", np.random.default_rng(0))


@pytest.mark.parametrize("seed", sorted(GOLDEN))
def test_captions_are_fixed_by_the_seed(seed):
    names, lines = GOLDEN[seed]
    rng = np.random.default_rng(int(seed))
    segs = [(n, ACTIONS[n].sample(rng)) for n in names]
    assert [captions.text_line(t) for t in captions.clip_captions(segs, rng)] == lines


def test_phrases_parse_and_state_their_params():
    for name, action in ACTIONS.items():
        for seed in range(12):
            p = action.sample(np.random.default_rng(seed))
            p = mirror_params(p) if seed % 2 else p
            for detail in (0, 1, 2):
                toks = captions._vp(name, p, detail, "their", np.random.default_rng(seed), "3sg")
                assert toks and all(w and "{" not in w and "}" not in w for w, _, _ in toks), (name, p, detail)
                words = {w for w, _, _ in toks}
                side = p.get("side")
                if side in ("left", "right"):                     # a stated side is the action's own side
                    other = {"left": "right", "right": "left"}[side]
                    assert other not in words or name == "balance", (name, p, detail, words)
