"""Attribute checks on joints (repro/attributes.py): each check on generated clips of known parameters, their
mirrors, the caption parser on known captions and on the grammar, and the >= 95% ground-truth filter."""
import numpy as np
import pytest

from motionduet_lite import features as F
from motionduet_lite import skeleton as sk
from motionduet_lite.repro import attributes as AT
from motionduet_lite.synth import actions as A
from motionduet_lite.synth import captions as CAP
from motionduet_lite.synth import compose as C
from motionduet_lite.synth import poses as P


def clip(name: str, seed: int = 0, **params):
    """One action with some parameters fixed, as the dataset stores it (through the 263 features)."""
    rng = np.random.default_rng([seed, 11])
    a = A.ACTIONS[name]
    p = {**a.sample(rng), **params}
    n = int(np.clip(round(a.seconds(p) * 20), 40, 196)) + 1
    joints = P.build_joints(a.make(C.Context(rng), p, n))
    return F.features_to_joints(F.joints_to_features(joints, uniform=False)), p


def mirrored(j):
    return F.features_to_joints(F.joints_to_features(sk.mirror_joints(j), uniform=False))


# (action, fixed params, attribute, true value, a wrong value)
CASES = [
    ("raise_arms", {"side": "left"}, "wrist_up", "left", "right"),
    ("raise_arms", {"side": "both"}, "wrist_up", "both", "left"),
    ("wave", {"side": "right"}, "wrist_up", "right", "both"),
    ("punch", {"side": "left", "count": 2}, "punch_hand", "left", "right"),
    ("kick", {"side": "right", "count": 1}, "kick_foot", "right", "left"),
    ("kick", {"side": "left", "count": 3}, "kick_count", 3, 1),
    ("hop", {"side": "left"}, "lifted_foot", "right", "left"),
    ("balance", {"side": "right"}, "lifted_foot", "left", "right"),
    ("walk", {"path": "straight", "speed_mps": 1.3}, "travel", "forward", "backward"),
    ("walk_backward", {"path": "straight"}, "travel", "backward", "forward"),
    ("side_step", {"direction": "left"}, "travel", "left", "right"),
    ("walk", {"path": "straight", "speed_mps": 0.8}, "speed", "walk:slow", "walk:fast"),
    ("run", {"path": "straight", "speed_mps": 3.7}, "speed", "run:fast", "run:slow"),
    ("turn", {"turn": "left", "angle": 90}, "turn", "left", "right"),
    ("turn", {"turn": "right", "angle": 180}, "turn_angle", "180", "90"),
    ("spin", {"turn": "right", "angle": 720}, "turn_angle", "720", "360"),
    ("walk", {"path": "turn", "turn": "left", "angle": 45}, "turn_angle", "45", "180"),
    ("walk", {"path": "curve", "turn": "right", "angle": 90}, "turn", "right", "left"),
    ("jump", {"count": 2, "distance": 0.0}, "jump_count", 2, 1),
    ("jump", {"count": 1, "height": 0.29}, "jump_high", True, False),
    ("jumping_jacks", {"count": 4}, "jacks_count", 4, 3),
    ("squat", {"count": 3}, "squat_count", 3, 2),
    ("sit_down", {}, "sit", "down", "up"),
    ("stand_up", {}, "sit", "up", "down"),
    ("march", {}, "in_place", True, False),
    ("stretch", {"kind": "side", "side": "left"}, "lean", "left", "right"),
    ("pick_up", {"side": "right"}, "reach_floor", True, False),
    ("pick_up", {"side": "left"}, "pick_hand", "left", "right"),
]
MIRROR = {"left": "right", "right": "left"}


@pytest.mark.parametrize("name,params,key,value,wrong", CASES, ids=[f"{c[0]}-{c[2]}-{c[3]}" for c in CASES])
def test_check_on_a_generated_clip_and_its_mirror(name, params, key, value, wrong):
    j, p = clip(name, **params)
    assert AT.attributes_of(name, p)[key] == value            # the parameters imply the attribute
    assert AT.check(j, key, value), AT.measure(j, key, value)
    assert not AT.check(j, key, wrong), AT.measure(j, key, wrong)
    if isinstance(value, str) and value in MIRROR:            # a mirrored clip shows the other side
        m = mirrored(j)
        assert AT.check(m, key, MIRROR[value]), AT.measure(m, key, MIRROR[value])
        assert not AT.check(m, key, value)


def test_checks_see_a_motion_that_does_not_move():
    still = np.repeat(sk.rest_pose()[None], 60, axis=0)
    assert not AT.check(still, "travel", "forward")
    assert not AT.check(still, "turn", "left")
    assert not AT.check(still, "wrist_up", "left")
    assert not AT.check(still, "jump_count", 1)
    assert AT.check(still, "in_place", True)


def test_stride_of_a_walk_and_of_the_same_walk_gliding():
    """stride: a generated walk swings its feet; the same root path with the legs of frame 0 does not."""
    j, _ = clip("walk")
    assert 0.15 < AT.stride(j) < 0.8
    assert AT.stride(mirrored(j)) == pytest.approx(AT.stride(j), rel=0.05)
    glide = j.copy()
    legs = [sk.JOINT_NAMES.index(n) for n in sk.JOINT_NAMES if "hip" in n or "knee" in n or "ankle" in n
            or "foot" in n]
    glide[:, legs] = j[:1, legs] - j[:1, :1] + j[:, :1]        # frame 0's legs carried along with the pelvis
    assert AT.stride(glide) < 0.05
    assert AT.check(j, "steps", True) and not AT.check(glide, "steps", True)    # the steps check tells them apart
    with pytest.raises(ValueError, match="joints"):
        AT.stride(np.zeros((5, 21, 3)))


@pytest.mark.parametrize("text,expected", [
    ("a person leaps forward once.", {"travel": "forward", "jump_count": 1}),
    ("the woman is putting her right hand up.", {"wrist_up": "right"}),
    ("a man raised both hands and waved.", {"wrist_up": "both"}),
    ("a person walks forward slowly and turns slightly left.",
     {"travel": "forward", "speed": "walk:slow", "turn": "left", "turn_angle": "45", "steps": True}),
    ("someone runs lightly forward at a fast pace.", {"travel": "forward", "speed": "jog:fast", "steps": True}),
    ("a guy spins twice clockwise with his arms out.", {"turn": "right", "turn_angle": "720"}),
    ("the figure walks around in a circle counterclockwise.", {"turn": "left", "turn_angle": "circle", "steps": True}),
    ("a person marches in place.", {"in_place": True}),
    ("someone walks in place.", {"in_place": True}),
    ("a man sidesteps to the left.", {"travel": "left"}),
    ("this person is hopping on their left leg.", {"lifted_foot": "right"}),
    ("a woman kicks with her right leg high three times.", {"kick_foot": "right", "kick_count": 3}),
    ("a human did five jumping jacks.", {"jacks_count": 5}),
    ("a person does three squats.", {"squat_count": 3}),
    ("someone sat down on a chair.", {"sit": "down"}),
    ("a woman rose from a chair.", {"sit": "up"}),
    ("a person turns around in place.", {"turn_angle": "180", "in_place": True}),
    ("the man bends sideways to the right.", {"lean": "right"}),
    ("a figure reaches down with his left hand and picks something up.", {"reach_floor": True, "pick_hand": "left"}),
    ("a person throws a left punch.", {"punch_hand": "left"}),
    ("a person waves.", {}),
])
def test_parser_on_known_captions(text, expected):
    assert AT.parse_caption(text) == expected


def test_parser_agrees_with_the_parameters_over_the_grammar():
    """Captions drawn from the grammar for every action (and their mirrors): every attribute the parser reads
    agrees with the parameters the caption was made from."""
    bad, n = [], 0
    for name, a in A.ACTIONS.items():
        for i in range(25):
            rng = np.random.default_rng([i, 3])
            p = a.sample(rng)
            for mirror in (False, True):
                toks = CAP.sentence([(name, p)], rng, [int(rng.integers(0, 3))])
                truth = AT.attributes_of(name, A.mirror_params(p) if mirror else p)
                text = CAP.caption_text(CAP.mirror_tokens(toks) if mirror else toks)
                for k, ok in AT.consistent(AT.parse_caption(text), truth).items():
                    n += 1
                    if not ok:
                        bad.append((text, k))
    assert n > 300 and not bad, bad[:5]


def test_conflicting_statements_are_dropped():
    got = AT.parse_caption("first a person turns left, then walks forward in a curve to the right.")
    assert "turn" not in got and got["travel"] == "forward"


def test_filter_keeps_checks_at_95_percent_of_ground_truth():
    j_left, _ = clip("raise_arms", side="left")
    j_jump, _ = clip("jump", count=2, distance=0.0)
    items = [(f"{i:06d}", j_left, ["a person raises his left arm."]) for i in range(3)]
    items += [("000009", j_jump, ["a person jumps twice."])] * 19
    items += [("000010", j_jump, ["a person jumps three times."])]      # 1 wrong of 20: 95% still passes
    items += [("000011", j_left, ["a person raises his right arm."])] * 3   # wrist_up: 3 of 6 right
    v = AT.validate(items)
    assert v["checks"]["jump_count"]["accuracy"] == pytest.approx(0.95)
    assert v["checks"]["wrist_up"]["accuracy"] == pytest.approx(0.5)
    assert v["kept"] == ["jump_count"] and v["excluded"] == ["wrist_up"]
    assert v["kept_overall"]["n"] == 20 and v["failures"]["wrist_up"]
    assert AT.kept_checks({"a": {"accuracy": 0.949}, "b": {"accuracy": 0.95}}) == ["b"]


def test_scoring_uses_only_the_kept_checks_and_rejects_bad_joints():
    j, _ = clip("raise_arms", side="left")
    assert AT.score(j, {"wrist_up": "left", "travel": "forward"}, ["wrist_up"]) == {"wrist_up": True}
    t = AT.tally([{"wrist_up": True}, {"wrist_up": False, "travel": True}])
    assert t["overall"]["n"] == 3 and t["checks"]["wrist_up"]["accuracy"] == 0.5
    with pytest.raises(ValueError, match="22, 3"):
        AT.check(np.zeros((10, 21, 3)), "travel", "forward")
    with pytest.raises(ValueError, match="attribute"):
        AT.check(j, "colour", "red")
