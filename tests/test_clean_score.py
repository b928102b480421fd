"""Landmark sources and scoring of the cleaning rules (clean/landmarks.py, clean/score.py)."""
import numpy as np
import pytest

from motionduet_lite import config
from motionduet_lite.clean import geometry as G
from motionduet_lite.clean import landmarks as LM
from motionduet_lite.clean import score as SC
from motionduet_lite.render import cameras as C
from motionduet_lite import teach
from motionduet_lite.render.body import build_body
from motionduet_lite.render.skinning import skinning_weights


@pytest.fixture(scope="module")
def body():
    return build_body()


def test_projected_landmarks_are_the_joints_in_camera_space(body):
    j = teach.swing_motion(12, turn=1.0)
    cams = C.make_cameras(j[:, 0])
    for view in cams.views:
        L, px = LM.projected(j, cams, view, body.rest, 64)
        assert L.shape == (12, len(G.LANDMARKS), 3) and px.shape == (12, len(G.LANDMARKS), 2)
        # distances are preserved by the camera transform
        d_cam = np.linalg.norm(L[:, G.IDX["left_knee"]] - L[:, G.IDX["left_ankle"]], axis=-1)
        d_world = np.linalg.norm(j[:, 4] - j[:, 7], axis=-1)
        np.testing.assert_allclose(d_cam, d_world, atol=1e-9)
        assert (L[..., 2] < 0).all()                                   # in front of the camera
    # the rules are yaw-invariant: every view gives the same angles, except the camera-facing reading, which
    # measures the body's facing relative to the camera and so is the only one that tells the views apart
    a = [G.frame_angles(LM.projected(j, cams, v, body.rest, 64)[0]) for v in cams.views]
    for other in a[1:]:
        for k in a[0]:
            if k != "backface_camera":
                np.testing.assert_allclose(other[k], a[0][k], atol=1e-6)
    assert np.ptp([x["backface_camera"][0] for x in a]) > 60


def test_nose_is_in_front_of_the_face(body):
    j = teach.swing_motion(8, turn=3.0)
    nose = LM.nose_positions(j, body.rest)
    fwd = np.cross(np.array([0, 1.0, 0]), (j[:, 2] - j[:, 1]) + (j[:, 17] - j[:, 16]))   # HumanML3D forward
    assert ((nose - j[:, 15]) * fwd).sum(-1).min() > 0


def test_skinned_landmarks_see_skinning_errors_projected_do_not(body):
    W = skinning_weights(body)
    j = teach.swing_motion(12, amplitude=0.9)
    clean = LM.skinned(j, body, W, None)
    world = LM.world_landmarks(j, body.rest)
    assert np.abs(clean - world).max() < 0.12                          # mesh landmarks sit on the joints
    tag = {"type": "skinning_error", "params": {"kind": "invert", "limb": "leg", "side": "left"}}
    bad = LM.skinned(j, body, W, tag)
    moved = np.linalg.norm(bad - clean, axis=-1).max(0)
    assert moved[G.IDX["left_foot"]] > 0.2 and moved[G.IDX["right_foot"]] < 1e-9


def test_mediapipe_mapping_axes():
    world = np.zeros((1, 33, 3))
    world[0, 0] = (0.0, -0.6, -0.1)        # MediaPipe: nose above the hips (y down), nearer the camera (z < 0)
    L = LM.from_mediapipe(world)
    np.testing.assert_allclose(L[0, G.IDX["nose"]], (0.0, 0.6, 0.1))
    assert sorted(LM.MEDIAPIPE_INDEX) == sorted(G.LANDMARKS)


def test_prf():
    r = SC.prf(np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 1, 0, 1], bool))
    assert (r["tp"], r["fp"], r["fn"]) == (2, 1, 1)
    assert r["precision"] == pytest.approx(2 / 3) and r["recall"] == pytest.approx(2 / 3)


def test_stratified_subset():
    meta = {f"{i}": {"anomaly": None if i % 4 == 0 else {"type": SC.GROUPS[i % 4]}} for i in range(40)}
    sub = SC.stratified_subset(sorted(meta), meta, 8)
    assert len(sub) == 8 and {SC.anomaly_type(meta, c) for c in sub} == set(SC.GROUPS)


def test_run_clean_scores_and_writes_the_split(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=8, T=40)
    m = SC.run_clean("smoke", root=root, sources=["projected", "skinned"], out=tmp_path / "clean", progress=False)
    assert set(m["sources"]) == {"projected", "skinned"}
    row = m["sources"]["projected"]["corrected"]["combined"]
    assert set(m["sources"]["projected"]) == set(SC.READINGS)
    assert row["all"]["n"] == 8 and 0 <= row["kept"] <= 1
    # the literal back-face rule rejects (almost) everything, clean clips included
    assert m["sources"]["projected"]["paper"]["backface"]["kept"] == 0.0
    kept = (tmp_path / "clean" / "kept.txt").read_text().split()
    train = (tmp_path / "clean" / "train_filtered.txt").read_text().split()
    assert set(train) <= set(kept) and len(kept) == m["split"]["kept"]
    with np.load(tmp_path / "clean" / "angles_skinned.npz") as d:
        assert d["head_literal"].shape == (8, 12) and d["foot_knee"].shape == (8, 12, 2)
    assert "| skinned | corrected | combined |" in SC.table(m)
    # the corrected reading keeps the clean demo clips (0 and 4); the swap-arm clip's skin is caught
    res = __import__("json").loads((tmp_path / "clean" / "results_skinned.json").read_text())
    assert res["000000"]["keep"] and res["000004"]["keep"]
    with pytest.raises(ValueError, match="sources"):
        SC.run_clean("smoke", root=root, sources=["openpose"], out=tmp_path / "c2", progress=False)


@pytest.mark.render
@pytest.mark.skipif(not LM.mediapipe_available(), reason="no MediaPipe environment (.venv-pose)")
def test_mediapipe_finds_the_rendered_body(tmp_path):
    root = teach.write_demo_dataset(tmp_path / "data", n=2, T=24, tags=(None,))
    cfg = config.load("smoke", ["clean.n_sample_frames=3"])
    ctx = SC.Context(cfg)
    lms, timing = SC.mediapipe_landmarks(["000000", "000001"], root, {}, ctx, tmp_path / "mp", progress=False)
    world, detected = lms["000000"]
    assert world.shape == (1, 3, 33, 3) and detected.all()
    assert timing["frames"] == 6 and timing["mediapipe_s"] > 0
    a = G.frame_angles(LM.from_mediapipe(world[0]))
    assert (a["backface_corrected"] < 45).all()                       # the south view sees the front
