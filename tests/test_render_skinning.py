"""Body mesh, LBS weights and skinning (render/body.py, render/skinning.py); no OpenGL needed."""
import numpy as np
import pytest

from motionduet_lite import skeleton as sk
from motionduet_lite.render import body as B
from motionduet_lite import teach
from motionduet_lite.render import skinning as S
from motionduet_lite.render.body import bone_segments


@pytest.fixture(scope="module")
def body():
    return B.build_body()


@pytest.fixture(scope="module")
def weights(body):
    return S.skinning_weights(body)


def test_body_size_and_colours(body):
    assert 2000 <= len(body.faces) <= 8000                     # "a few thousand triangles"
    assert body.colors.dtype == np.uint8 and body.colors.shape == body.vertices.shape
    left = body.vertices[body.colors[:, 0] == B.LEFT[0]]
    right = body.vertices[body.colors[:, 2] == B.RIGHT[2]]
    assert left[:, 0].mean() > 0.1 and right[:, 0].mean() < -0.1   # left (+X) red, right blue
    torso = np.array([p.name == "torso" for p in body.parts])[body.part]
    chest = torso & (body.colors == B.CHEST).all(1)
    back = torso & (body.colors == B.BACK).all(1)
    assert body.vertices[chest, 2].min() > body.vertices[back, 2].max() - 1e-9   # chest in front (+Z)


def test_rest_joints_match_bone_lengths():
    r = B.rest_joints()
    lengths = np.linalg.norm(r[1:] - r[sk.PARENTS[1:]], axis=-1)
    np.testing.assert_allclose(lengths, sk.BONE_LENGTHS[1:], atol=1e-12)
    assert abs(r[:, 1].min()) < 1e-12


def test_weights_sum_to_one_and_stay_local(body, weights):
    np.testing.assert_allclose(weights.sum(1), 1.0, atol=1e-12)
    assert (weights >= 0).all()
    for i, p in enumerate(body.parts):          # no weight leaks to bones outside the part's candidates
        others = np.setdiff1d(np.arange(sk.N_JOINTS), p.bones)
        assert weights[body.part == i][:, others].max(initial=0) == 0


def test_weights_smooth_across_the_elbow(body, weights):
    """Along the upper arm -> forearm, the elbow weight rises smoothly from ~0 to ~1, ~0.5 at the elbow."""
    seg = bone_segments(body.rest)
    names = [p.name for p in body.parts]
    m = np.isin(body.part, [names.index("left_upper_arm"), names.index("left_forearm")])
    v = body.vertices[m]
    axis = seg[16, 1] - seg[16, 0]
    t = (v - body.rest[18]) @ (axis / np.linalg.norm(axis))   # signed distance along the arm past the elbow
    w = weights[m, 18]
    fore = weights[m, 18] + weights[m, 20]           # the wrist (a leaf) moves rigidly with the forearm
    assert w[t < -0.1].max() < 0.05 and fore[t > 0.1].min() > 0.95
    near = np.abs(t) < 0.01
    assert near.any() and 0.3 < w[near].mean() < 0.7
    zone = np.abs(t) < 0.08                          # inside the blend zone the weight grows with t
    assert np.corrcoef(t[zone], w[zone])[0, 1] > 0.9


def test_rest_pose_reproduces_rest_mesh(body, weights):
    v = S.skin_motion(body, weights, body.rest[None].repeat(3, 0))
    np.testing.assert_allclose(v, body.vertices[None].repeat(3, 0), atol=1e-9)
    R = S.bone_rotations(body.rest[None], body.rest)
    np.testing.assert_allclose(R, np.broadcast_to(np.eye(3), R.shape), atol=1e-9)


def test_posed_mesh_follows_skeleton(body, weights):
    """Every limb vertex stays within its capsule radius (+ blend slack) of its posed bone segment."""
    joints = teach.swing_motion(30, amplitude=0.9, speed=0.02, turn=1.5)
    verts = S.skin_motion(body, weights, joints)
    for name, (a, b), radius in [("left_upper_arm", (16, 18), 0.048), ("right_shin", (5, 8), 0.055),
                                 ("left_thigh", (1, 4), 0.075), ("right_forearm", (19, 21), 0.04)]:
        m = body.part == [p.name for p in body.parts].index(name)
        for f in (0, 10, 29):
            d = S._point_segment_distance(verts[f, m], joints[f, a][None], joints[f, b][None])[:, 0]
            assert d.max() < radius + 0.03, (name, f, d.max())
    # the whole body moves with the root
    np.testing.assert_allclose(verts[-1].mean(0)[[0, 2]], joints[-1, 0, [0, 2]], atol=0.15)


def test_rotations_are_proper(body):
    R = S.bone_rotations(teach.swing_motion(20, turn=2.0), body.rest)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)


def test_swing_handles_opposite_vectors():
    a = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    R = S.swing(a, -a)
    np.testing.assert_allclose(np.einsum("nab,nb->na", R, a), -a, atol=1e-12)


@pytest.mark.parametrize("kind", S.SKINNING_KINDS)
@pytest.mark.parametrize("limb", ["arm", "leg"])
def test_skinning_errors_move_only_their_limb(body, weights, kind, limb):
    joints = teach.swing_motion(20, amplitude=0.9)
    tag = {"type": "skinning_error", "params": {"kind": kind, "limb": limb, "side": "left"}}
    clean = S.skin_motion(body, weights, joints)
    bad = S.skin_motion(body, weights, joints, tag)
    in_limb = np.array([p.limb == limb and p.side == "left" for p in body.parts])[body.part]
    moved = np.linalg.norm(bad - clean, axis=-1).max(0)            # (V,)
    assert moved[in_limb].max() > 0.1                              # the limb's skin is visibly wrong
    assert moved[~in_limb].max() < 1e-9                            # nothing else changes
    # data-quality tags are baked into the joints: skinning ignores them
    other = S.skin_motion(body, weights, joints, {"type": "data_quality", "params": {}})
    np.testing.assert_array_equal(other, clean)


def test_bad_inputs(body, weights):
    j = teach.swing_motion(5)
    j[2, 3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        S.skin_motion(body, weights, j)
    with pytest.raises(ValueError, match=r"\(\.\.\., 22, 3\)"):
        S.skin_motion(body, weights, np.zeros((5, 21, 3)))
    with pytest.raises(ValueError, match="kind"):
        S.skin_motion(body, weights, teach.swing_motion(5), {"type": "skinning_error", "params": {"kind": "melt",
                                                                                                "limb": "arm", "side": "left"}})
