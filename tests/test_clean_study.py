"""Targeted anomalies (synth/anomalies.targeted) and the cleaning study's scores (studies/clean_rules.py)."""
import json

import numpy as np
import pytest

from motionduet_lite import config
from motionduet_lite import skeleton as sk
from motionduet_lite.clean import geometry as G
from motionduet_lite.clean import landmarks as LM
from motionduet_lite.studies import clean_rules as S
from motionduet_lite.render import cameras as C
from motionduet_lite.render.body import build_body
from motionduet_lite.synth import anomalies as AN
from motionduet_lite.synth import poses as P

CC = config.load("smoke").clean


@pytest.fixture(scope="module")
def rest():
    return build_body().rest


def angles(track, rest, view="south"):
    j = P.build_joints(track)
    cams = C.make_cameras(j[:, 0])
    return G.frame_angles(LM.in_camera(LM.world_landmarks(j, rest), cams, view))


@pytest.mark.parametrize("kind,key,sign", [("head_turn", "backface_corrected", 1), ("head_pitch", "head_ears", 1),
                                           ("toe_raise", "foot_knee", -1), ("knee_flip", "foot_knee", -1)])
def test_targeted_anomalies_move_their_rule_with_the_grade(rest, kind, key, sign):
    t = P.standing(16)
    base = angles(t, rest)[key]
    prev = base[..., 0] if key == "foot_knee" else base            # left side (side="left")
    for grade in AN.GRADES[kind]:
        t2, params = AN.targeted(t, kind, grade, "clip", "left")
        a = angles(t2, rest)[key]
        now = a[..., 0] if key == "foot_knee" else a
        assert (sign * (now - prev) > 0.5).all(), (kind, grade)     # every frame moves the intended way
        prev = now
        assert params["kind"] == kind and params["window"] == [0, 15]
    if key == "foot_knee":                                          # the other foot is untouched
        np.testing.assert_allclose(angles(t2, rest)["foot_knee"][:, 1], base[:, 1], atol=1e-9)


def test_knee_flip_bends_backwards_and_the_foot_follows_the_shin(rest):
    t = P.standing(10)
    t2, _ = AN.targeted(t, "knee_flip", 40, "clip", "right")
    assert (t2.knee_flip[1] == 1).all() and (t2.knee_flip[0] == 0).all()
    j0, j = P.build_joints(t), P.build_joints(t2)
    bones = lambda x: np.linalg.norm(x[:, 1:] - x[:, list(sk.PARENTS[1:])], axis=-1)
    np.testing.assert_allclose(bones(j), bones(j0), atol=1e-6)                         # bones keep their length
    fwd = P.heading(t.yaw)
    # the knee sits behind the hip-ankle line, bent 40 degrees past straight
    mid = (j[:, 2] + j[:, 8]) / 2
    assert (((j[:, 5] - mid) * fwd).sum(-1) < -0.02).all()
    thigh, shin = j[:, 2] - j[:, 5], j[:, 8] - j[:, 5]
    np.testing.assert_allclose(P.angle_between(thigh, shin), 140, atol=0.5)
    # the foot keeps (close to) its angle to the shin
    foot0, foot = j0[:, 11] - j0[:, 8], j[:, 11] - j[:, 8]
    shin0 = j0[:, 8] - j0[:, 5]
    np.testing.assert_allclose(P.angle_between(shin, foot), P.angle_between(shin0, foot0), atol=3)


def test_windowed_targeted_anomaly_stays_in_its_window(rest):
    t = P.standing(60)
    t2, params = AN.targeted(t, "head_pitch", 45, "window", "left", np.random.default_rng(3))
    a, b = params["window"]
    assert 0 <= a < b < 60 and 0.3 * 60 - 1 <= b - a + 1 <= 0.7 * 60 + 1
    moved = np.abs(t2.neck[:, 0] - t.neck[:, 0]) > 1e-9
    assert moved.any() and not moved[:a].any() and not moved[b + 1:].any()
    with pytest.raises(ValueError, match="scope"):
        AN.targeted(t, "head_pitch", 45, "everywhere")
    with pytest.raises(ValueError, match="lr_swap"):
        AN.targeted(t, "lr_swap", "arms")


def test_lr_swap_and_back_view_reach_only_the_readings_that_can_see_them(rest):
    t = P.standing(6)
    j = P.build_joints(t)
    cams = C.make_cameras(j[:, 0])
    L = LM.in_camera(LM.world_landmarks(j, rest), cams, "south")
    a = G.frame_angles(S.apply_lr_swap(L, "torso", np.ones(6, bool)))
    assert (a["backface_corrected"] > 170).all() and (a["backface_camera"] > 170).all()
    a_all = G.frame_angles(S.apply_lr_swap(L, "all", np.ones(6, bool)))
    np.testing.assert_allclose(np.sort(a_all["foot_knee"], -1), np.sort(G.frame_angles(L)["foot_knee"], -1))
    np.testing.assert_allclose(a_all["head_ears"], G.frame_angles(L)["head_ears"], atol=1e-9)   # mid-points
    back = angles(t, rest, "north")
    front = angles(t, rest, "south")
    assert (back["backface_camera"] > 170).all() and (front["backface_camera"] < 10).all()
    for key in ("backface_corrected", "head_ears", "foot_knee"):
        np.testing.assert_allclose(back[key], front[key], atol=1e-6)                 # 3D: rotation-invariant


def test_not_visible_kinds_move_no_landmark_a_rule_reads(rest):
    """The table's "not visible by construction" for the arm kinds: the 13 landmarks stay where they were."""
    t = P.standing(40)
    seen = set()
    for s in range(60):
        for typ in ("data_quality", "mild_deviation"):
            t2, params = AN.apply(t, typ, np.random.default_rng(s))
            kind = params["kind"]
            if all(v == S.NV for v in S.VISIBILITY[kind].values()):
                w0 = LM.world_landmarks(P.build_joints(t), rest)
                w1 = LM.world_landmarks(P.build_joints(t2), rest)
                np.testing.assert_allclose(w1, w0, atol=1e-9)
                seen.add(kind)
    assert seen == {"exaggerate_arm", "jitter_arm", "elbow_hyperextension"}


def test_visibility_table_covers_every_kind():
    kinds = {f"skin_{k}_{limb}" for k in ("swap", "invert", "collapse") for limb in ("arm", "leg")}
    kinds |= {"exaggerate_arm", "jitter_arm", "jitter_leg", "jitter_head", "twisted_foot", "twisted_knee",
              "elbow_hyperextension", "head_tilt"}
    kinds |= {k for k in AN.TARGETED if k != "lr_swap"} | {f"lr_swap_{g}" for g in AN.GRADES["lr_swap"]}
    assert set(S.VISIBILITY) == kinds
    assert S.visibility("skin_invert_leg", "foot_knee", "skinned") == S.V
    assert S.visibility("skin_invert_leg", "foot_knee", "projected") == S.NV        # the skeleton has no skin
    assert S.visibility("back_view", "backface:camera") == S.V
    assert S.visibility("back_view", "combined:corrected") == S.NV
    assert S.visibility("back_view", "combined:camera") == S.V


def test_lift_separates_skill_from_chance():
    rng = np.random.default_rng(0)
    clean = rng.random(400) < 0.1
    chance = rng.random(400) < 0.1                                  # a rejector blind to the anomaly
    skilled = rng.random(400) < 0.5
    r_chance = S.score_group(chance, clean, 0.2)
    r_skill = S.score_group(skilled, clean, 0.2)
    assert r_chance["lo"] < 1 < r_chance["hi"]                      # indistinguishable from chance
    assert r_skill["lo"] > 2 and r_skill["lift"] == pytest.approx(skilled.mean() / clean.mean())
    # precision at a stated base rate follows from the two rates
    pi, r1, r0 = 0.2, r_skill["recall"], r_skill["clean_rate"]
    assert r_skill["precision"] == pytest.approx(pi * r1 / (pi * r1 + (1 - pi) * r0))
    assert r_skill["set_base_rate"] == pytest.approx(0.5)
    z = S.lift_interval(0, 20, 3, 60)                               # zero cell: Haldane-Anscombe
    assert z["corrected"] and np.isfinite(z["lift"]) and z["lo"] < 1
    assert np.isnan(S.lift_interval(0, 20, 0, 60)["lift"]) and S.fmt_lift(S.lift_interval(0, 20, 0, 60)).startswith("n/a")
    inf = S.lift_interval(5, 20, 0, 60)                             # no clean clip rejected: infinite, bounded below
    assert np.isinf(inf["lift"]) and inf["lo"] > 1 and S.fmt_lift(inf).startswith("inf [")
    exact = S.lift_interval(30, 100, 10, 100)
    assert exact["lift"] == pytest.approx(3) and exact["lo"] < 3 < exact["hi"] and not exact["corrected"]


def test_window_ceiling():
    assert S.needed_invalid(12, 0.7) == 4 and S.needed_invalid(10, 0.5) == 6
    assert G.sample_indices(100, 12)[:5].tolist() == [0, 9, 18, 27, 36]
    # frames 9..36 inside (5, 40); the envelope rises over 6 frames, so 18 and 27 only are at full magnitude
    assert S.ceiling_hits([(5, 40), (5, 30)], [100, 100], 12, 0.7).tolist() == [True, False]
    assert S.ceiling_hits([(5, 40)], [100], 12, 0.7, level=0.99).tolist() == [False]
    c = S.simulated_ceiling([60, 120, 196], 12, 0.7, n=1000, seed=1)
    full = S.simulated_ceiling([60, 120, 196], 12, 0.7, n=1000, seed=1, level=0.99)
    assert 0.3 < full < c < 1 and c == S.simulated_ceiling([60, 120, 196], 12, 0.7, n=1000, seed=1)


def test_run_study_smoke(tmp_path):
    out = tmp_path / "study.json"
    s = S.run_study("smoke", bases=1, mediapipe_bases=0, out=out, extra_clean=2)
    d = json.loads(out.read_text())
    assert d["clips"] == s["clips"] and d["needed_invalid_frames"] == 4
    row = d["sources"]["projected"]["foot_knee"]
    assert row["clean"]["n"] == 3 and "toe_raise" in row["kinds"]
    assert {g["scope"] for g in row["grades"] if g["kind"] == "knee_flip"} == {"clip", "window"}
    assert all(v["visibility"] == S.visibility(k, "foot_knee", "projected") for k, v in row["kinds"].items())
    assert row["kinds"]["toe_raise"]["visibility"] == S.V and row["kinds"]["head_turn"]["visibility"] == S.NV
    assert "| toe_raise |" in S.kind_table(d, "projected") and "| knee_flip | 60 | clip |" in S.grade_table(d, "projected")
