"""Linear-blend skinning of the body mesh by the motion's joints, and the paper's "skinning error" anomalies.

LBS (the standard formula): each vertex v is moved by a weighted blend of its bones' rigid transforms,

    v'(f) = sum_j w_vj * ( R_j(f) @ (v - r_j) + p_j(f) ),      sum_j w_vj = 1, w_vj >= 0

with r_j the rest joint, p_j(f) the posed joint and R_j(f) the bone's world rotation in frame f.

Weights: softmax over the part's candidate bones (the owning bone and its neighbours) of -d^2 / sigma^2, where d
is the distance from the vertex to the bone segment; far from a joint one bone wins, near a joint two blend
smoothly, and no weight ever crosses to an unrelated limb.

World rotations come from the joints themselves ("IK on the joints"). HumanML3D's own IK
(`skeleton.inverse_kinematics`) restarts every chain from the root and takes the minimal twist about each bone,
which leaves the twist of an arm dependent on the root; for a mesh we want each bone's twist to follow its
neighbours, so rotations are computed directly:
  * pelvis: frame of (left hip - right hip, spine1 - pelvis); spine3: frame of (left collar - right collar,
    neck - spine3); spine1 / spine2: the across vector interpolated between hips and collars, so a twisting torso
    spreads its twist over the spine;
  * every other bone: the parent's world rotation followed by the minimal swing that turns the parent-rotated
    rest direction onto the posed direction (twist carried down the chain, "parallel transport");
  * leaves (head, hands, toes): their parent's rotation.
At the rest pose every R_j is the identity, so skinning reproduces the rest mesh exactly.

The same numbers on every processor: everything here is + - * / and sqrt in a fixed order (IEEE rounds those
identically on every CPU) plus numpy's einsum, whose loops are not dispatched by CPU feature. Matrix products
of the 3 x 3 rotations are written out (`matmul3`) instead of `@`, which goes through BLAS and so through
OpenBLAS's per-core kernels, and the weights' exponential is a fixed polynomial (`exp_nonpositive`) instead of
np.exp, which has its own AVX-512 kernel (docs/reproducibility.md#renders-across-processors).

Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import numpy as np

from .. import skeleton as sk
from .body import PRIMARY_CHILD, Body, bone_segments

SIGMA = 0.05   # metres: width of the blend zone around each joint
MIRROR = np.arange(sk.N_JOINTS)
MIRROR[list(sk.LEFT_JOINTS + sk.RIGHT_JOINTS)] = list(sk.RIGHT_JOINTS + sk.LEFT_JOINTS)
LIMB_CHAINS = {("arm", "left"): (13, 16, 18, 20), ("arm", "right"): (14, 17, 19, 21),
               ("leg", "left"): (1, 4, 7, 10), ("leg", "right"): (2, 5, 8, 11)}
SKINNING_KINDS = ("swap", "invert", "collapse")
_LN2_HI = 6.93147180369123816490e-01     # ln 2 split in two (fdlibm's constants): k * _LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
_EXP_TERMS = 14                          # Taylor terms of exp on |r| <= ln 2 / 2: truncation < 1e-17 relative


def exp_nonpositive(x: np.ndarray) -> np.ndarray:
    """exp(x) for x <= 0 with IEEE + - * and an exact power-of-two scaling only, so every processor gives the
    same bits (np.exp dispatches to a processor-specific kernel). Accurate to a few ulp; x < -700 -> exp(-700)."""
    x = np.maximum(np.asarray(x, dtype=np.float64), -700.0)
    k = np.round(x / _LN2_HI)
    r = (x - k * _LN2_HI) - k * _LN2_LO                             # |r| <= ~0.347
    p = np.ones_like(r)
    for n in range(_EXP_TERMS, 0, -1):                              # Horner: 1 + r/1 (1 + r/2 (1 + ...))
        p = 1.0 + p * r / n
    return np.ldexp(p, k.astype(np.int64))


def matmul3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for stacks of 3 x 3 matrices (a (..., 3, 3), b (..., 3, n)), written out as three products summed
    in a fixed order: the same bits on every processor, unlike `@` (BLAS)."""
    return a[..., :, 0, None] * b[..., None, 0, :] + a[..., :, 1, None] * b[..., None, 1, :] + \
        a[..., :, 2, None] * b[..., None, 2, :]


def matvec3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """a @ v for 3 x 3 matrices (..., 3, 3) and vectors (..., 3), in a fixed order (see matmul3)."""
    v = np.asarray(v)[..., None, :]
    return a[..., 0] * v[..., 0] + a[..., 1] * v[..., 1] + a[..., 2] * v[..., 2]


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points p (V, 3) to segments a -> b (K, 3) each. Returns (V, K)."""
    ab = b - a                                                     # (K, 3)
    t = np.einsum("vkc,kc->vk", p[:, None] - a[None], ab) / np.maximum((ab * ab).sum(-1), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]                    # (V, K, 3)
    return _norm(p[:, None] - closest)[..., 0]


def skinning_weights(body: Body, sigma: float = SIGMA) -> np.ndarray:
    """Per-vertex LBS weights (V, 22): non-negative, summing to 1, smooth across joints."""
    seg = bone_segments(body.rest)
    W = np.zeros((body.n_vertices, sk.N_JOINTS))
    for i, p in enumerate(body.parts):
        m = np.flatnonzero(body.part == i)
        bones = np.array(p.bones)
        d = _point_segment_distance(body.vertices[m], seg[bones, 0], seg[bones, 1])  # (Vp, K)
        logits = -(d ** 2 - (d ** 2).min(1, keepdims=True)) / sigma ** 2
        w = exp_nonpositive(logits)
        W[m[:, None], bones[None]] = w / w.sum(1, keepdims=True)
    return W


def _norm(v: np.ndarray) -> np.ndarray:
    """Length of 3-vectors (..., 3) -> (..., 1), with + * sqrt in a fixed order."""
    return np.sqrt(v[..., 0:1] * v[..., 0:1] + v[..., 1:2] * v[..., 1:2] + v[..., 2:3] * v[..., 2:3])


def _normalize(v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    return v / np.maximum(_norm(v), eps)


def _frame(across: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Orthonormal frame (..., 3, 3) with columns (x = across, y = up made orthogonal, z = x cross y)."""
    x = _normalize(across)
    y = _normalize(up - (up * x).sum(-1, keepdims=True) * x)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotation matrices (..., 3, 3) taking directions a onto b (..., 3) (Rodrigues), as
    quaternion.swing_matrix computes them but with the products written out (matmul3), so the same bits
    on every processor. When b = -a: a half turn about an axis perpendicular to a."""
    a, b = _normalize(a, 1e-12), _normalize(b, 1e-12)
    v = np.cross(a, b)
    c = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    R = np.eye(3) + K + matmul3(K, K) / np.maximum(1 + c, 1e-8)[..., None, None]
    anti = c < -1 + 1e-8
    if anti.any():
        alt = np.cross(a[anti], np.array([1.0, 0.0, 0.0]))
        small = _norm(alt)[..., 0] < 1e-6
        alt[small] = np.cross(a[anti][small], np.array([0.0, 1.0, 0.0]))
        axis = alt / _norm(alt)
        R[anti] = 2 * axis[..., :, None] * axis[..., None, :] - np.eye(3)
    return R


def bone_rotations(joints: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """World rotation of every bone relative to the rest pose. joints (F, 22, 3), rest (22, 3) -> (F, 22, 3, 3)."""
    sk.check_joints(joints)
    j = np.asarray(joints, dtype=np.float64)
    F = j.shape[0]
    R = np.zeros((F, sk.N_JOINTS, 3, 3))

    def frame_rot(posed_across, posed_up, rest_across, rest_up):
        return matmul3(_frame(posed_across, posed_up), _frame(rest_across, rest_up).T)

    hips, hips0 = j[:, 1] - j[:, 2], rest[1] - rest[2]
    coll, coll0 = j[:, 13] - j[:, 14], rest[13] - rest[14]
    R[:, 0] = frame_rot(hips, j[:, 3] - j[:, 0], hips0, rest[3] - rest[0])
    R[:, 9] = frame_rot(coll, j[:, 12] - j[:, 9], coll0, rest[12] - rest[9])
    for k, a in ((3, 1 / 3), (6, 2 / 3)):   # spine twist spread between the hips and the collars
        child = PRIMARY_CHILD[k]
        R[:, k] = frame_rot((1 - a) * _normalize(hips) + a * _normalize(coll), j[:, child] - j[:, k],
                            (1 - a) * _normalize(hips0) + a * _normalize(coll0), rest[child] - rest[k])
    for k in range(1, sk.N_JOINTS):   # parents come first in HumanML3D's joint order
        if k in (3, 6, 9):
            continue
        Rp = R[:, sk.PARENTS[k]]
        if k not in PRIMARY_CHILD:    # leaf: head, hands, toes follow their parent bone
            R[:, k] = Rp
            continue
        c = PRIMARY_CHILD[k]
        rest_dir = matvec3(Rp, rest[c] - rest[k])
        R[:, k] = matmul3(swing(rest_dir, j[:, c] - j[:, k]), Rp)
    return R


def transforms(joints: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Per-bone affine transforms A (F, 22, 3, 4) with v' = A @ [v; 1] = R (v - r) + p."""
    R = bone_rotations(joints, rest)
    t = np.asarray(joints, np.float64) - matvec3(R, rest)
    return np.concatenate([R, t[..., None]], axis=-1)


def skin(body: Body, weights: np.ndarray, A: np.ndarray, normals: bool = False):
    """Linear-blend skinning, vectorised over frames. weights (V, 22), A (F, 22, 3, 4) -> vertices (F, V, 3).

    normals=True also returns the skinned unit normals (F, V, 3): the blended rotation applied to the rest
    normals (the usual LBS approximation), so the renderer need not recompute them every frame.
    """
    F = A.shape[0]
    M = np.einsum("vj,fjk->fvk", weights, A.reshape(F, sk.N_JOINTS, 12)).reshape(F, -1, 3, 4)  # blended
    verts = np.einsum("fvab,vb->fva", M[..., :3], body.vertices) + M[..., 3]
    if not normals:
        return verts
    n = np.einsum("fvab,vb->fva", M[..., :3], body.normals)
    return verts, _normalize(n)


def check_tag(tag: dict) -> tuple[str, str, str]:
    """Validate a skinning_error params dict {"kind", "limb", "side"}; returns the triple."""
    try:
        kind, limb, side = tag["kind"], tag["limb"], tag["side"]
    except (KeyError, TypeError):
        raise ValueError(f"skinning_error params: expected {{'kind', 'limb', 'side'}}, got {tag!r}") from None
    if kind not in SKINNING_KINDS or (limb, side) not in LIMB_CHAINS:
        raise ValueError(f"skinning_error params: kind in {SKINNING_KINDS}, limb in (arm, leg), side in "
                         f"(left, right); got {tag!r}")
    return kind, limb, side


def corrupt(body: Body, weights: np.ndarray, A: np.ndarray, rest: np.ndarray, tag: dict):
    """Apply a skinning_error tag: returns corrupted (weights (V, 22), A (F, 22, 3, 4)).

    swap:     the limb's vertices take the other side's bones (weights columns mirrored), so that limb's skin
              is driven by the opposite limb and tears away from its own skeleton;
    invert:   the limb's local rotations below its first bone are inverted (R_loc -> R_loc^T) down the chain
              (shoulder, elbow / knee, ankle), so the skin bends the wrong way while the skeleton (and every
              landmark taken from it) stays correct;
    collapse: all the limb's weight collapses onto the bone it hangs from (collar or pelvis): the skin stays
              rigid in the rest pose however the limb moves.
    """
    kind, limb, side = check_tag(tag)
    chain = LIMB_CHAINS[(limb, side)]
    in_limb = np.array([p.limb == limb and p.side == side for p in body.parts])[body.part]   # (V,)
    weights, A = weights.copy(), A.copy()
    if kind == "swap":
        weights[in_limb] = weights[in_limb][:, MIRROR]
    elif kind == "collapse":
        anchor = sk.PARENTS[chain[0]]
        weights[in_limb] = 0.0
        weights[in_limb, anchor] = 1.0
    else:   # invert: FK down the chain with transposed local rotations, starting from the true chain root
        R, p = A[..., :3], A[..., 3] + matvec3(A[..., :3], rest)   # world rot, posed joints
        # chain[0] (collar / thigh) also moves torso or pelvis skin near the joint: it stays correct, the
        # inversion starts at the next bone (upper arm / shin)
        chain = chain[1:]
        parent = sk.PARENTS[chain[0]]
        R_new, pos = R.copy(), p.copy()
        for a, b in zip(chain[:-1], chain[1:]):
            R_loc = matmul3(np.swapaxes(R[:, parent], -1, -2), R[:, a])
            R_new[:, a] = matmul3(R_new[:, parent], np.swapaxes(R_loc, -1, -2))
            pos[:, b] = pos[:, a] + matvec3(R_new[:, a], rest[b] - rest[a])
            parent = a
        R_new[:, chain[-1]] = R_new[:, chain[-2]]
        for k in chain:
            A[:, k, :, :3] = R_new[:, k]
            A[:, k, :, 3] = pos[:, k] - matvec3(R_new[:, k], rest[k])
    return weights, A


def skin_motion(body: Body, weights: np.ndarray, joints: np.ndarray, anomaly: dict | None = None,
                normals: bool = False):
    """Skinned vertices (F, V, 3) for joints (F, 22, 3); `anomaly` = a metadata tag (only skinning_error acts).

    normals=True returns (vertices, normals), both (F, V, 3).
    """
    A = transforms(joints, body.rest)
    if anomaly and anomaly.get("type") == "skinning_error":
        weights, A = corrupt(body, weights, A, body.rest, anomaly.get("params"))
    return skin(body, weights, A, normals)
