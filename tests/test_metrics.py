"""T2M metrics on constructed cases with known answers."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from motionduet_lite.eval import metrics, stats


def test_distance_matrix_matches_scipy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 5)), rng.normal(size=(4, 5))
    np.testing.assert_allclose(metrics.euclidean_distance_matrix(a, b), cdist(a, b), rtol=1e-10, atol=1e-12)
    assert np.all(np.isfinite(metrics.euclidean_distance_matrix(a, a)))   # identical rows: 0, not NaN


def test_perfect_embeddings_give_r_precision_one_and_zero_mm_dist():
    x = np.random.default_rng(1).normal(size=(96, 16))
    r, mm, n = metrics.r_precision_and_mm_dist(x, x.copy(), 32)
    np.testing.assert_allclose(r, [1.0, 1.0, 1.0])
    assert mm == pytest.approx(0.0, abs=1e-6) and n == 96


def test_r_precision_on_a_hand_made_ranking():
    # texts at 0, 10, 20, ...; motion i at 10 i + 6. Text i sees motion i-1 at distance 4 and its own at 6,
    # so its own motion is 2nd nearest, except text 0 (no motion below it): top-1 = 1/8, top-2 = 1
    t = np.arange(8.0)[:, None] * 10
    m = t + 6.0
    r, mm, _ = metrics.r_precision_and_mm_dist(t, m, 8)
    np.testing.assert_allclose(r, [1 / 8, 1.0, 1.0])
    assert mm == pytest.approx(6.0)


def test_random_embeddings_give_chance_r_precision():
    rng = np.random.default_rng(2)
    r, _, _ = metrics.r_precision_and_mm_dist(rng.normal(size=(32 * 300, 8)), rng.normal(size=(32 * 300, 8)), 32)
    np.testing.assert_allclose(r, [1 / 32, 2 / 32, 3 / 32], atol=0.01)


def test_incomplete_last_batch_is_dropped():
    x = np.random.default_rng(3).normal(size=(70, 4))
    _, _, n = metrics.r_precision_and_mm_dist(x, x, 32)
    assert n == 64


def test_fid_of_identical_sets_is_zero():
    x = np.random.default_rng(4).normal(size=(500, 12))
    assert metrics.fid(x, x.copy()) == pytest.approx(0.0, abs=1e-6)


def test_frechet_distance_matches_closed_form_for_two_gaussians():
    rng = np.random.default_rng(5)
    mu1, mu2 = rng.normal(size=4), rng.normal(size=4)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 4))
    s1, s2 = A @ A.T + 0.1 * np.eye(4), B @ B.T + 0.1 * np.eye(4)      # non-commuting covariances
    # closed form: |mu1 - mu2|^2 + Tr(s1 + s2 - 2 (s1^1/2 s2 s1^1/2)^1/2), via eigen-decompositions only
    w, V = np.linalg.eigh(s1)
    r1 = V @ np.diag(np.sqrt(w)) @ V.T
    w2 = np.linalg.eigvalsh(r1 @ s2 @ r1)
    expect = np.sum((mu1 - mu2) ** 2) + np.trace(s1) + np.trace(s2) - 2 * np.sum(np.sqrt(w2))
    assert metrics.frechet_distance(mu1, s1, mu2, s2) == pytest.approx(expect, rel=1e-8)
    # diagonal case by hand: N(0, I) vs N(m, 4 I) in 3-d: |m|^2 + 3 (1 + 4 - 2 * 2)
    m = np.array([1.0, 2.0, 2.0])
    assert metrics.frechet_distance(np.zeros(3), np.eye(3), m, 4 * np.eye(3)) == pytest.approx(9.0 + 3.0)


def test_fid_from_samples_approaches_the_closed_form():
    rng = np.random.default_rng(6)
    a = rng.normal(size=(40000, 3))
    b = 2.0 * rng.normal(size=(40000, 3)) + np.array([1.0, 2.0, 2.0])
    assert metrics.fid(a, b) == pytest.approx(12.0, rel=0.02)


def test_singular_covariances_still_give_a_finite_fid():
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(5, 20)), rng.normal(size=(5, 20))   # rank-4 covariances in 20-d
    value = metrics.fid(a, b)
    assert np.isfinite(value) and value > 0


def test_diversity_on_known_point_sets():
    assert metrics.diversity(np.ones((50, 3)), 10, np.random.default_rng(0)) == 0.0
    # regular simplex: distinct points are sqrt(2) apart, a pair coincides with probability 1/N
    N = 301
    simplex = np.eye(N)
    values = [metrics.diversity(simplex, 300, np.random.default_rng(s)) for s in range(200)]
    assert np.mean(values) == pytest.approx(np.sqrt(2) * (1 - 1 / N), rel=2e-3)
    x = np.random.default_rng(1).normal(size=(40, 4))
    assert metrics.diversity(3 * x, 20, np.random.default_rng(9)) == pytest.approx(
        3 * metrics.diversity(x, 20, np.random.default_rng(9)))


def test_multimodality_on_known_point_sets():
    same = np.repeat(np.random.default_rng(0).normal(size=(6, 1, 4)), 30, axis=1)   # every generation identical
    assert metrics.multimodality(same, 10, np.random.default_rng(0)) == 0.0
    R, scales = 30, np.array([1.0, 2.0, 3.0])
    gens = scales[:, None, None] * np.eye(R)[None]                 # text i: simplex of side sqrt(2) * s_i
    values = [metrics.multimodality(gens, 10, np.random.default_rng(s)) for s in range(400)]
    assert np.mean(values) == pytest.approx(2.0 * np.sqrt(2) * (1 - 1 / R), rel=1e-2)


def test_t2m_mean_interval_is_t2m_formula():
    mean, half = metrics.t2m_mean_interval([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5 and half == pytest.approx(1.96 * np.sqrt(1.25) / 2)
    m, h = metrics.t2m_mean_interval([[1.0, 0.0], [3.0, 0.0]])       # vectors (R-precision top-k) work too
    np.testing.assert_allclose(m, [2.0, 0.0])
    np.testing.assert_allclose(h, [1.96 / np.sqrt(2), 0.0])


def test_metrics_intervals_are_the_stats_module_formulas():
    v = np.random.default_rng(1).normal(size=(5, 3))
    assert metrics.mean_interval(v)[1].tolist() == stats.student_t_half(v).tolist()        # bit for bit
    assert metrics.t2m_mean_interval(v)[1].tolist() == stats.t2m_half(v).tolist()
    assert metrics.mean_interval(v[:, 0])[1] == stats.t_interval(v[:, 0]).half


def test_mean_interval_is_student_t():
    mean, half = metrics.mean_interval([1.0, 2.0, 3.0, 4.0])          # s = sqrt(5/3), t(0.975, 3) = 3.1824
    assert mean == 2.5 and half == pytest.approx(3.182446 * np.sqrt(5 / 3) / 2, rel=1e-6)
    _, h = metrics.mean_interval([[1.0, 0.0], [3.0, 0.0]])
    np.testing.assert_allclose(h, [12.706205 * np.sqrt(2) / np.sqrt(2), 0.0], rtol=1e-6)
    assert metrics.mean_interval([5.0]) == (5.0, 0.0)                    # one replication: no spread


def test_bad_inputs_give_clear_errors():
    x = np.random.default_rng(0).normal(size=(40, 4))
    nan = x.copy()
    nan[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        metrics.fid(nan, x)
    with pytest.raises(ValueError, match="NaN"):
        metrics.r_precision_and_mm_dist(nan, x, 32)
    with pytest.raises(ValueError, match="at least 2"):
        metrics.fid(x[:1], x)
    with pytest.raises(ValueError, match="at least 1"):
        metrics.euclidean_distance_matrix(np.zeros((0, 4)), x)
    with pytest.raises(ValueError, match="more samples than pairs"):
        metrics.diversity(x, 40)
    with pytest.raises(ValueError, match="more generations per text than pairs"):
        metrics.multimodality(np.zeros((3, 10, 4)), 10)
    with pytest.raises(ValueError, match="at least 32 pairs"):
        metrics.r_precision_and_mm_dist(x[:20], x[:20], 32)
    with pytest.raises(ValueError, match="pair up"):
        metrics.r_precision_and_mm_dist(x, x[:39], 32)
    with pytest.raises(ValueError, match="shapes"):
        metrics.frechet_distance(np.zeros(3), np.eye(3), np.zeros(4), np.eye(4))
    with pytest.raises(ValueError, match="replication"):
        metrics.mean_interval([])
