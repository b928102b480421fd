"""The cleaning rules on hand-made landmarks with known angles (clean/geometry.py)."""
import dataclasses

import numpy as np
import pytest

from motionduet_lite import config
from motionduet_lite.clean import geometry as G

CFG = config.load("smoke").clean


def upright(n=1, yaw=0.0):
    """A standing person facing +Z (left = +X), nose ahead of and above the shoulders, feet forward."""
    L = np.zeros((len(G.LANDMARKS), 3))
    put = {"nose": (0, 1.60, 0.08), "left_shoulder": (0.18, 1.40, 0), "right_shoulder": (-0.18, 1.40, 0),
           "left_hip": (0.1, 0.9, 0), "right_hip": (-0.1, 0.9, 0), "left_knee": (0.1, 0.5, 0),
           "right_knee": (-0.1, 0.5, 0), "left_ankle": (0.1, 0.08, 0), "right_ankle": (-0.1, 0.08, 0),
           "left_foot": (0.1, 0.08, 0.15), "right_foot": (-0.1, 0.08, 0.15),
           "left_ear": (0.08, 1.62, -0.01), "right_ear": (-0.08, 1.62, -0.01)}
    for k, v in put.items():
        L[G.IDX[k]] = v
    c, s = np.cos(yaw), np.sin(yaw)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.repeat((L @ Ry.T)[None], n, axis=0)


def test_angle_deg():
    assert G.angle_deg(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])) == pytest.approx(90)
    assert G.angle_deg(np.array([1.0, 0, 0]), np.array([-2.0, 0, 0])) == pytest.approx(180)
    assert np.isnan(G.angle_deg(np.zeros(3), np.ones(3)))


def test_literal_backface_rejects_a_normal_upright_frame():
    """docs/paper_notes.md#backface: v_body is sideways, v_face up/forward: ~90 degrees on a perfectly normal pose."""
    a = G.frame_angles(upright())
    assert a["backface_literal"][0] == pytest.approx(90, abs=1e-6)
    ok = G.frame_validity(a, dataclasses.replace(CFG, backface_rule="literal"))
    assert not ok["B"][0]
    assert G.frame_validity(a, dataclasses.replace(CFG, backface_rule="corrected"))["B"][0]


@pytest.mark.parametrize("yaw", [0.0, 1.0, 2.5, -2.0])
def test_corrected_backface_is_yaw_invariant_and_measures_head_turn(yaw):
    L = upright(yaw=yaw)
    assert G.frame_angles(L)["backface_corrected"][0] == pytest.approx(0, abs=1e-6)
    # turn the head 35 degrees about the vertical through the neck, which sits above and a little ahead of the
    # mid-shoulder point (as the skeleton's neck joint does): the nose swings about the neck, so its level
    # direction from the mid-shoulder point turns by less than the head
    mid = (L[0, G.IDX["left_shoulder"]] + L[0, G.IDX["right_shoulder"]]) / 2
    fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    neck = mid + np.array([0, 0.12, 0]) + 0.03 * fwd
    c, s = np.cos(np.radians(35)), np.sin(np.radians(35))
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    L[0, G.IDX["nose"]] = neck + R @ (L[0, G.IDX["nose"]] - neck)
    nose = L[0, G.IDX["nose"]] - mid
    expected = np.degrees(np.arctan2(abs(np.cross(fwd, nose)[1]), nose @ fwd))     # level nose vs forward
    got = G.frame_angles(L)["backface_corrected"][0]
    assert got == pytest.approx(expected, abs=1e-6) and 15 < got < 30 < 35


def test_camera_reading_measures_facing_only():
    """Body facing the camera (south view, yaw 0): 0 deg; turned by yaw about the vertical: |yaw|. The corrected
    reading does not move."""
    for yaw in (0.0, 0.6, np.pi / 2, np.pi):
        a = G.frame_angles(upright(yaw=yaw))
        assert a["backface_camera"][0] == pytest.approx(np.degrees(abs(yaw)), abs=1e-6)
        assert a["backface_corrected"][0] == pytest.approx(0, abs=1e-6)
    ok = G.frame_validity(G.frame_angles(upright(yaw=np.pi)), dataclasses.replace(CFG, backface_rule="camera"))
    assert not ok["B"][0]


def test_foot_knee_upper_bound_cannot_be_exceeded():
    rng = np.random.default_rng(0)
    L = np.repeat(upright(), 500, axis=0) + rng.normal(0, 0.3, (500, len(G.LANDMARKS), 3))
    assert (G.frame_angles(L)["foot_knee"] <= 180).all()


def test_swapped_left_right_fails_corrected_backface():
    """A pose estimator that mixes up left and right (a back view) flips the chest normal: 180 degrees."""
    L = upright()
    for a, b in (("left_shoulder", "right_shoulder"), ("left_hip", "right_hip")):
        L[:, [G.IDX[a], G.IDX[b]]] = L[:, [G.IDX[b], G.IDX[a]]]
    assert G.frame_angles(L)["backface_corrected"][0] == pytest.approx(180, abs=1e-6)


def test_head_pose_angle():
    L = upright()
    expected = np.degrees(np.arctan2(0.08, 0.20))                     # nose 8 cm ahead, 20 cm above
    a = G.frame_angles(L)
    assert a["head_literal"][0] == pytest.approx(expected)
    assert a["head_ears"][0] == pytest.approx(np.degrees(np.arctan2(0.01, 0.22)))   # ears above the neck
    L[0, G.IDX["nose"]] = (0.0, 1.40 + 0.2 * np.cos(np.radians(40)), 0.2 * np.sin(np.radians(40)))
    a = G.frame_angles(L)
    lit = dataclasses.replace(CFG, head_rule="literal")
    assert a["head_literal"][0] == pytest.approx(40) and not G.frame_validity(a, lit)["H"][0]
    # tilt the whole head (ears too) 45 degrees sideways: the ears reading rejects it
    for side in ("left_ear", "right_ear"):
        x = L[0, G.IDX[side], 0]
        L[0, G.IDX[side]] = (0.22 * np.sin(np.radians(45)) + x * np.cos(np.radians(45)), 1.40 + 0.22 * np.cos(np.radians(45)), 0)
    a = G.frame_angles(L)
    assert a["head_ears"][0] == pytest.approx(45, abs=1e-6)
    assert not G.frame_validity(a, dataclasses.replace(CFG, head_rule="ears"))["H"][0]


def test_foot_knee_range():
    L = upright()
    assert G.frame_angles(L)["foot_knee"][0] == pytest.approx([90, 90])   # thigh up, foot forward
    # left foot pointing up along the shin towards the knee: 0 degrees, invalid
    L[0, G.IDX["left_foot"]] = L[0, G.IDX["left_ankle"]] + (0, 0.15, 0)
    a = G.frame_angles(L)
    assert a["foot_knee"][0, 0] == pytest.approx(0) and not G.frame_validity(a, CFG)["F"][0]
    # tilted 60 degrees from the thigh direction: still below 75 -> invalid; 80 -> valid
    for deg, valid in ((60, False), (80, True), (180, True)):
        L[0, G.IDX["left_foot"]] = L[0, G.IDX["left_ankle"]] + 0.15 * np.array(
            [0, np.cos(np.radians(deg)), np.sin(np.radians(deg))])
        a = G.frame_angles(L)
        assert a["foot_knee"][0, 0] == pytest.approx(deg) and G.frame_validity(a, CFG)["F"][0] == valid


def test_video_ratio_and_rho():
    L = upright(12)
    L[:4, G.IDX["left_foot"]] = L[:4, G.IDX["left_ankle"]] + (0, 0.15, 0)   # 4 of 12 frames broken
    r = G.judge(L, CFG)
    assert r["P"] == pytest.approx(8 / 12) and not r["keep"]                 # 0.667 < rho = 0.7
    L[3, G.IDX["left_foot"]] = L[3, G.IDX["left_ankle"]] + (0, 0, 0.15)     # 9 of 12 valid
    assert G.judge(L, CFG)["keep"]
    det = np.ones(12, bool)
    det[:5] = False                                                          # undetected frames are invalid
    assert not G.judge(upright(12), CFG, det)["keep"]


def test_sample_indices_and_bad_inputs():
    np.testing.assert_array_equal(G.sample_indices(23, 12), np.round(np.linspace(0, 22, 12)))
    with pytest.raises(ValueError, match=r"\(N, 13, 3\)"):
        G.frame_angles(np.zeros((3, 10, 3)))
    with pytest.raises(ValueError, match="head_rule"):
        G.frame_validity(G.frame_angles(upright()), dataclasses.replace(CFG, head_rule="chin"))
    with pytest.raises(ValueError, match="backface_rule"):
        G.frame_validity(G.frame_angles(upright()), dataclasses.replace(CFG, backface_rule="sideways"))
    nan = upright()
    nan[0, 0] = np.nan
    assert not G.judge(nan, CFG)["keep"]                                     # NaN landmarks never pass
