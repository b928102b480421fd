"""How much motion is in the video features: a linear probe and a retrieval score.

    scores = probe_scores(train_feats, train_motion, test_feats, test_motion)
      feats  (N, V, Tv, D) or (N, Tv, D)   video tokens (V views share the clip's motion)
      motion (N, Tv, Dm)                   e.g. normalised 263-features at the token times (data.motion_targets)
    -> {"r2": ..., "r_at_1": ..., "r_at_5": ..., "median_rank": ..., "chance_r_at_1": ..., "lambda": ...,
        "r2_groups": {"root": ..., "centre_joints": ..., "pairs_symmetric": ..., "pairs_side": ...,
                      "foot_contacts": ...}}      (r2_groups with 263-feature targets: motion_groups)

Ridge regression from each token to the motion at its time (closed form, ridge strength picked on a held-out
fifth of the training clips). r2 = 1 - SSE/SST on the test clips, pooled over dimensions. Retrieval: each test
view's predicted motion sequence is ranked against all test motions by Euclidean distance; r_at_k is the share
whose own motion is among the k nearest. This is the lite stand-in for the paper's encoder ablation
(Tab. "video encoder": fine-tuned vs frozen vs distilled). notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import numpy as np

from ..skeleton import LEFT_JOINTS, RIGHT_JOINTS


def _views(feats: np.ndarray, motion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(feats, dtype=np.float64)
    if f.ndim == 3:
        f = f[:, None]
    m = np.asarray(motion, dtype=np.float64)
    if f.ndim != 4 or m.ndim != 3 or len(f) != len(m) or f.shape[2] != m.shape[1]:
        raise ValueError(f"expected feats (N, V, Tv, D) and motion (N, Tv, Dm) with the same N and Tv, "
                         f"got {f.shape} and {m.shape}")
    if not (np.isfinite(f).all() and np.isfinite(m).all()):
        raise ValueError("probe inputs contain NaN or inf values")
    return f, m


def _rows(f: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (view, token) as one regression row: X (N*V*Tv, D), Y (N*V*Tv, Dm)."""
    N, V, Tv, D = f.shape
    return f.reshape(-1, D), np.repeat(m[:, None], V, axis=1).reshape(-1, m.shape[-1])


def ridge_fit(X: np.ndarray, Y: np.ndarray, lam: float):
    """W, b minimising |X W + b - Y|^2 + lam |W|^2 on standardised X. Returns a predict function."""
    mu, sd = X.mean(0), X.std(0) + 1e-8
    Xs = (X - mu) / sd
    ym = Y.mean(0)
    W = np.linalg.solve(Xs.T @ Xs + lam * len(X) * np.eye(X.shape[1]), Xs.T @ (Y - ym))   # (D, Dm)
    return lambda Z: ((Z - mu) / sd) @ W + ym


def r2_score(pred: np.ndarray, Y: np.ndarray) -> float:
    return float(1 - ((pred - Y) ** 2).sum() / max(((Y - Y.mean(0)) ** 2).sum(), 1e-12))


def motion_groups(Y: np.ndarray) -> dict[str, np.ndarray]:
    """Parts of HumanML3D 263-feature rows Y (..., 263) that a probe may read unequally: the root (rotation and
    linear velocity, height), the centre joints' positions (pelvis to head), the left/right pairs' positions split
    into their mirror-symmetric part (what a view that cannot tell front from back still sees) and their
    mirror-antisymmetric part (which side does what), and the foot contacts. Positions are in the body's frame,
    x its left-right axis, so the mirror of a right joint is its position with x negated."""
    if Y.shape[-1] != 263:
        return {}
    ric = Y[..., 4:67].reshape(*Y.shape[:-1], 21, 3)          # joints 1..21 (the root is not in ric)
    left, right = [j - 1 for j in LEFT_JOINTS], [j - 1 for j in RIGHT_JOINTS]
    centre = [j for j in range(21) if j not in left + right]
    mirror = np.array([-1.0, 1.0, 1.0])
    flat = lambda a: a.reshape(*Y.shape[:-1], -1)               # noqa: E731
    return {"root": Y[..., 0:4], "centre_joints": flat(ric[..., centre, :]),
            "pairs_symmetric": flat(ric[..., left, :] + ric[..., right, :] * mirror),
            "pairs_side": flat(ric[..., left, :] - ric[..., right, :] * mirror), "foot_contacts": Y[..., 259:263]}


def probe_scores(train_feats, train_motion, test_feats, test_motion,
                 lambdas=(1e-4, 1e-3, 1e-2, 1e-1, 1.0), seed: int = 0) -> dict:
    ftr, mtr = _views(train_feats, train_motion)
    fte, mte = _views(test_feats, test_motion)
    if len(ftr) < 5 or len(fte) < 2:
        raise ValueError(f"need at least 5 training and 2 test clips, got {len(ftr)} and {len(fte)}")
    # Pick the ridge strength on a held-out fifth of the training clips.
    perm = np.random.default_rng(seed).permutation(len(ftr))
    hold, fit = perm[: len(ftr) // 5], perm[len(ftr) // 5:]
    (Xf, Yf), (Xh, Yh) = _rows(ftr[fit], mtr[fit]), _rows(ftr[hold], mtr[hold])
    best = max(lambdas, key=lambda lam: r2_score(ridge_fit(Xf, Yf, lam)(Xh), Yh))
    predict = ridge_fit(*_rows(ftr, mtr), best)
    X, Y = _rows(fte, mte)
    pred = predict(X)                                                        # (N*V*Tv, Dm)
    N, V, Tv, _ = fte.shape
    q = pred.reshape(N * V, -1)                                              # one predicted sequence per view
    g = mte.reshape(N, -1)                                                   # gallery: the test motions
    d = (q ** 2).sum(1)[:, None] + (g ** 2).sum(1)[None, :] - 2 * q @ g.T   # (N*V, N) squared distances
    own = np.repeat(np.arange(N), V)
    rank = (d < d[np.arange(N * V), own][:, None]).sum(1)                    # 0 = nearest
    out = {"r2": r2_score(pred, Y), "r_at_1": float((rank < 1).mean()), "r_at_5": float((rank < 5).mean()),
           "median_rank": float(np.median(rank) + 1), "chance_r_at_1": 1.0 / N, "lambda": float(best),
           "n_train": int(len(ftr)), "n_test": int(N)}
    truth, guess = motion_groups(Y), motion_groups(pred)
    if truth:                                                 # 263-feature targets: R^2 by part (motion_groups)
        out["r2_groups"] = {k: r2_score(guess[k], truth[k]) for k in truth}
    return out
