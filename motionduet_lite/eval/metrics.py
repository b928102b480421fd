"""The T2M metrics on evaluator embeddings, computed exactly as the T2M / MDM / MLD evaluation code does.

All functions take numpy arrays of embeddings (N, E) and return floats or small arrays:

    R-precision    in batches of 32 (text, motion) pairs: Euclidean distance matrix text x motion, the share of
                   texts whose own motion is among the k nearest (k = 1, 2, 3)
    MM-Dist        mean distance between matched text and motion embeddings ("matching score")
    FID            ||mu_1 - mu_2||^2 + Tr(S_1 + S_2 - 2 sqrt(S_1 S_2)) between Gaussian fits
    Diversity      mean distance between 300 random pairs of motion embeddings
    MultiModality  per text, mean distance between 10 random pairs of its 30 generations, averaged over texts
    intervals      over replications: mean and the Student-t 95% half-width t(0.975, n-1) * s / sqrt(n)
                   (sample std s); T2M prints 1.96 * population std / sqrt(n) (`t2m_mean_interval`), which for
                   n = 3 replications is about 2.7 times too narrow to be a 95% interval. Both formulas are
                   eval/stats.py's (`student_t_half`, `t2m_half`); these two add the mean

The loop that produces the embeddings (generators, replications, the Real row) is in eval/protocol.py.
Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import numpy as np
from scipy import linalg

from . import stats


def _as_embeddings(x, name: str, min_rows: int = 1) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"{name}: expected embeddings of shape (N, E), got {x.shape}")
    if x.shape[0] < min_rows:
        raise ValueError(f"{name}: expected at least {min_rows} embeddings, got {x.shape[0]}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name}: contains NaN or inf")
    return x


def euclidean_distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N1, E), (N2, E) -> (N1, N2) with dist[i, j] = ||a_i - b_j||.

    T2M expands the square as -2 a.b + |a|^2 + |b|^2; we clip tiny negative round-off to 0 before the sqrt
    (T2M would return NaN there, which only happens for identical rows).
    """
    a, b = _as_embeddings(a, "a"), _as_embeddings(b, "b")
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"embedding widths differ: {a.shape[1]} vs {b.shape[1]}")
    d2 = -2.0 * a @ b.T + np.sum(a * a, axis=1, keepdims=True) + np.sum(b * b, axis=1)
    return np.sqrt(np.maximum(d2, 0.0))


def top_k_hits(dist: np.ndarray, top_k: int = 3) -> np.ndarray:
    """(N, N) distances, row i's match at column i -> (top_k,) counts of rows whose match is in the k nearest.

    Ties are broken by np.argsort's order, as in T2M's calculate_top_k.
    """
    order = np.argsort(dist, axis=1)                               # (N, N) nearest first
    hit = order[:, :top_k] == np.arange(dist.shape[0])[:, None]    # (N, top_k)
    return np.cumsum(hit, axis=1).astype(bool).sum(axis=0)         # hit within the first k, k = 1..top_k


def r_precision_and_mm_dist(text_emb, motion_emb, batch_size: int = 32, top_k: int = 3
                            ) -> tuple[np.ndarray, float, int]:
    """R-precision (top_k,) and MM-Dist over consecutive batches of `batch_size` pairs.

    text_emb, motion_emb: (N, E), row i matched. An incomplete last batch is dropped (T2M's loaders use
    drop_last=True), so N must be at least batch_size. Returns (R-precision, MM-Dist, pairs used).
    """
    t = _as_embeddings(text_emb, "text embeddings")
    m = _as_embeddings(motion_emb, "motion embeddings")
    if t.shape != m.shape:
        raise ValueError(f"text and motion embeddings must pair up row by row: {t.shape} vs {m.shape}")
    if batch_size <= top_k:
        raise ValueError(f"R-precision batch ({batch_size}) must exceed top_k ({top_k})")
    n_batches = t.shape[0] // batch_size
    if n_batches == 0:
        raise ValueError(f"R-precision needs at least {batch_size} pairs (one batch), got {t.shape[0]}")
    hits = np.zeros(top_k)
    dist_sum = 0.0
    for i in range(n_batches):
        sl = slice(i * batch_size, (i + 1) * batch_size)
        dist = euclidean_distance_matrix(t[sl], m[sl])             # (32, 32) text x motion
        dist_sum += np.trace(dist)                                 # matched pairs on the diagonal
        hits += top_k_hits(dist, top_k)
    n = n_batches * batch_size
    return hits / n, dist_sum / n, n


def activation_statistics(emb) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian fit: mean (E,) and sample covariance (E, E) (np.cov, ddof = 1)."""
    x = _as_embeddings(emb, "embeddings", min_rows=2)
    return x.mean(axis=0), np.cov(x, rowvar=False)


def frechet_distance(mu1, sigma1, mu2, sigma2, eps: float = 1e-6) -> float:
    """Frechet distance between N(mu1, sigma1) and N(mu2, sigma2) (the T2M / pytorch-fid computation).

    sqrtm of sigma1 @ sigma2; if that is not finite, retry with eps on both diagonals; a small imaginary
    part from round-off is dropped, a large one (> 1e-3 on the diagonal) is an error, as in the reference.
    """
    mu1, mu2 = np.atleast_1d(mu1), np.atleast_1d(mu2)
    sigma1, sigma2 = np.atleast_2d(sigma1), np.atleast_2d(sigma2)
    if mu1.shape != mu2.shape or sigma1.shape != sigma2.shape or sigma1.shape != (mu1.shape[0],) * 2:
        raise ValueError(f"frechet_distance: shapes do not match: mu {mu1.shape} / {mu2.shape}, "
                         f"sigma {sigma1.shape} / {sigma2.shape}")
    diff = mu1 - mu2
    covmean = linalg.sqrtm(sigma1.dot(sigma2))
    if not np.isfinite(covmean).all():
        offset = np.eye(sigma1.shape[0]) * eps
        covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))
    if np.iscomplexobj(covmean):
        if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
            raise ValueError(f"frechet_distance: sqrtm has an imaginary component {np.max(np.abs(covmean.imag)):.3g}")
        covmean = covmean.real
    return float(diff.dot(diff) + np.trace(sigma1) + np.trace(sigma2) - 2.0 * np.trace(covmean))


def fid(emb_a, emb_b) -> float:
    """FID between two sets of embeddings (N_a, E), (N_b, E)."""
    return frechet_distance(*activation_statistics(emb_a), *activation_statistics(emb_b))


def diversity(emb, n_pairs: int = 300, rng: np.random.Generator | None = None) -> float:
    """Mean distance between n_pairs random pairs (two index draws without replacement; T2M needs N > n_pairs)."""
    x = _as_embeddings(emb, "motion embeddings")
    if x.shape[0] <= n_pairs:
        raise ValueError(f"diversity: needs more samples than pairs ({n_pairs}), got {x.shape[0]}")
    rng = rng if rng is not None else np.random.default_rng()
    first = rng.choice(x.shape[0], n_pairs, replace=False)
    second = rng.choice(x.shape[0], n_pairs, replace=False)
    return float(np.linalg.norm(x[first] - x[second], axis=1).mean())


def multimodality(emb, n_pairs: int = 10, rng: np.random.Generator | None = None) -> float:
    """emb (N_texts, R, E): R generations per text. Mean over texts and n_pairs pairs (same pair indices for
    every text, as in T2M; needs R > n_pairs)."""
    x = np.asarray(emb, dtype=np.float64)
    if x.ndim != 3 or x.shape[0] == 0:
        raise ValueError(f"multimodality: expected (N_texts >= 1, R, E) embeddings, got {x.shape}")
    if x.shape[1] <= n_pairs:
        raise ValueError(f"multimodality: needs more generations per text than pairs ({n_pairs}), got {x.shape[1]}")
    if not np.isfinite(x).all():
        raise ValueError("multimodality: embeddings contain NaN or inf")
    rng = rng if rng is not None else np.random.default_rng()
    first = rng.choice(x.shape[1], n_pairs, replace=False)
    second = rng.choice(x.shape[1], n_pairs, replace=False)
    return float(np.linalg.norm(x[:, first] - x[:, second], axis=2).mean())


def mean_interval(values) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Replications (n, ...) -> (mean, Student-t 95% half-width t(0.975, n-1) * s / sqrt(n)), s with ddof = 1
    (eval/stats.py `student_t_half`).

    One replication has no spread to measure: its half-width is 0 and the claims treat it as "no interval".
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0 or v.shape[0] == 0:
        raise ValueError("mean_interval: expected at least one replication")
    mean = v.mean(axis=0)
    half = np.zeros_like(mean) if v.shape[0] < 2 else stats.student_t_half(v, axis=0)
    return (float(mean), float(half)) if v.ndim == 1 else (mean, half)


def t2m_mean_interval(values) -> tuple[np.ndarray | float, np.ndarray | float]:
    """T2M's get_metric_statistics: (mean, 1.96 * population std / sqrt(n)), the ± the paper prints
    (eval/stats.py `t2m_half`)."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0 or v.shape[0] == 0:
        raise ValueError("t2m_mean_interval: expected at least one replication")
    mean, half = v.mean(axis=0), stats.t2m_half(v, axis=0)
    return (float(mean), float(half)) if v.ndim == 1 else (mean, half)
