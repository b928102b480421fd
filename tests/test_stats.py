"""Intervals over replications and seeds, paired differences and effect sizes against known values."""
import math

import numpy as np
import pytest
from scipy import stats as st

from motionduet_lite.eval import stats

# Student t quantiles t(0.975, df), as printed in every t table
T975 = {1: 12.7062, 2: 4.3027, 3: 3.1824, 4: 2.7764, 9: 2.2622, 19: 2.0930, 30: 2.0423}


@pytest.mark.parametrize("df,q", sorted(T975.items()))
def test_t_quantiles_match_the_table(df, q):
    assert stats.t_quantile(df) == pytest.approx(q, abs=1e-4)


def test_t_quantile_rejects_bad_input():
    with pytest.raises(ValueError, match="degrees of freedom"):
        stats.t_quantile(0)
    with pytest.raises(ValueError, match="level"):
        stats.t_quantile(3, 1.5)


def test_t_interval_known_value():
    iv = stats.t_interval([1.0, 2.0, 3.0])          # mean 2, s = 1, n = 3
    assert iv.mean == 2.0 and iv.n == 3 and iv.df == 2
    assert iv.half == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    assert (iv.low, iv.high) == pytest.approx((2 - iv.half, 2 + iv.half))
    lo, hi = st.t.interval(0.95, 2, loc=2.0, scale=st.sem([1.0, 2.0, 3.0]))
    assert (iv.low, iv.high) == pytest.approx((lo, hi))


def test_t_interval_is_about_2_7_times_the_t2m_interval_for_three_replications():
    v = [4.93, 4.10, 5.03]
    ratio = stats.sampling_interval(v).half / stats.t2m_interval(v)
    assert ratio == pytest.approx(4.302653 / 1.96 * math.sqrt(3 / 2), rel=1e-6)
    assert 2.68 < ratio < 2.70


def test_t2m_interval_matches_the_metrics_module_formula():
    v = np.array([0.1, 0.4, 0.35, 0.2])
    assert stats.t2m_interval(v) == pytest.approx(1.96 * v.std() / 2)
    # a printed T2M ± turns back into the t half-width
    assert stats.t_from_t2m(stats.t2m_interval(v), 4) == pytest.approx(stats.t_interval(v).half)


def test_the_two_formulas_along_an_axis():
    x = np.array([[1.0, 0.0, 2.0], [2.0, 0.0, 4.0], [3.0, 0.0, 9.0]])     # 3 replications of 3 metrics
    np.testing.assert_allclose(stats.student_t_half(x), 4.302653 * x.std(axis=0, ddof=1) / math.sqrt(3), rtol=1e-6)
    np.testing.assert_allclose(stats.t2m_half(x), 1.96 * x.std(axis=0) / math.sqrt(3))
    np.testing.assert_array_equal(stats.student_t_half(x.T, axis=1), stats.student_t_half(x))
    np.testing.assert_array_equal(stats.t2m_half(x.T, axis=1), stats.t2m_half(x))
    assert stats.student_t_half([1.0, 2.0, 3.0]) == stats.t_interval([1.0, 2.0, 3.0]).half
    assert stats.T2M_Z == 1.96
    with pytest.raises(ValueError, match="at least 2 replications"):
        stats.student_t_half([1.0])
    with pytest.raises(ValueError, match="at least one replication"):
        stats.t2m_half([])


def test_single_value_has_no_interval():
    iv = stats.t_interval([3.0])
    assert iv.half is None and iv.n == 1 and not iv.excludes_zero()
    assert "no interval" in iv.text()


def test_bad_values_are_rejected():
    with pytest.raises(ValueError, match="non-empty"):
        stats.t_interval([])
    with pytest.raises(ValueError, match="NaN"):
        stats.t_interval([1.0, float("nan")])


def test_paired_difference_matches_scipy_ttest_rel():
    a = {0: 4.2, 1: 5.0, 2: 4.9, 3: 4.6, 7: 9.9}      # seed 7 has no partner: ignored
    b = {0: 3.8, 1: 4.4, 2: 4.1, 3: 4.3, 5: 0.0}
    d = stats.paired_difference(a, b)
    ci = st.ttest_rel([4.2, 5.0, 4.9, 4.6], [3.8, 4.4, 4.1, 4.3]).confidence_interval(0.95)
    assert d.n == 4 and (d.low, d.high) == pytest.approx((ci.low, ci.high))
    assert d.excludes_zero()
    with pytest.raises(ValueError, match="no shared seeds"):
        stats.paired_difference({1: 1.0}, {2: 1.0})


def test_pairing_removes_the_shared_seed_effect():
    rng = np.random.default_rng(0)
    seed_effect = rng.normal(0, 1.0, 6)                       # what the seed does to both arms
    a = {s: 5.0 + seed_effect[s] + rng.normal(0, 0.05) for s in range(6)}
    b = {s: 5.3 + seed_effect[s] + rng.normal(0, 0.05) for s in range(6)}
    paired = stats.paired_difference(a, b)
    unpaired = stats.welch_difference(list(a.values()), list(b.values()))
    assert paired.excludes_zero() and not unpaired.excludes_zero()
    assert paired.half < unpaired.half / 5


def test_welch_difference_matches_scipy():
    a, b = [5.1, 4.9, 5.6, 5.3], [4.0, 4.8, 4.4, 3.9, 4.6]
    d = stats.welch_difference(a, b)
    res = st.ttest_ind(a, b, equal_var=False)
    ci = res.confidence_interval(0.95)
    assert (d.low, d.high) == pytest.approx((ci.low, ci.high))
    assert d.df == pytest.approx(res.df)
    assert stats.welch_difference([1.0], [2.0, 3.0]).half is None


def test_summary_difference_adds_halves_in_quadrature():
    d = stats.summary_difference(0.084, 0.012, 0.133, 0.023, 20)
    assert d.mean == pytest.approx(-0.049) and d.half == pytest.approx(math.hypot(0.012, 0.023))
    assert d.excludes_zero()




def test_paired_effect_size_interval_inverts_the_noncentral_t():
    a = {0: 1.0, 1: 2.0, 2: 2.5, 3: 3.5, 4: 2.0}
    b = {s: 0.0 for s in a}
    e = stats.effect_size_paired(a, b)
    d = np.array(list(a.values()))
    assert e.value == pytest.approx(d.mean() / d.std(ddof=1))
    n, t_obs = 5, e.value * math.sqrt(5)
    assert st.nct.sf(t_obs, n - 1, e.low * math.sqrt(n)) == pytest.approx(0.025, abs=1e-8)
    assert st.nct.sf(t_obs, n - 1, e.high * math.sqrt(n)) == pytest.approx(0.975, abs=1e-8)
    assert e.low < e.value < e.high


def test_group_effect_size_known_value_and_large_sample_approximation():
    a, b = [5.1, 4.9, 5.6, 5.3], [4.0, 4.8, 4.4, 3.9, 4.6]
    e = stats.effect_size_welch(a, b)
    sp = math.sqrt((3 * np.var(a, ddof=1) + 4 * np.var(b, ddof=1)) / 7)
    d = (np.mean(a) - np.mean(b)) / sp
    assert e.value == pytest.approx(d * (1 - 3 / 27))
    # many samples: the exact interval approaches d ± 1.96 * sqrt(1/n1 + 1/n2 + d^2 / (2 (n1 + n2)))
    rng = np.random.default_rng(1)
    x, y = rng.normal(0.5, 1, 400), rng.normal(0, 1, 400)
    big = stats.effect_size_welch(x, y)
    se = math.sqrt(2 / 400 + big.value ** 2 / 1600)
    assert (big.high - big.low) / 2 == pytest.approx(1.96 * se, rel=0.02)


def test_effect_size_needs_spread():
    assert stats.effect_size_paired({0: 1.0}, {0: 0.0}).value is None
    assert stats.effect_size_paired({0: 1.0, 1: 2.0}, {0: 0.0, 1: 1.0}).value is None   # zero spread
    assert "n/a" in stats.effect_size_welch([1.0], [2.0, 3.0]).text()


def test_seed_intervals_are_wider_than_sampling_intervals_when_training_moves_the_model():
    rng = np.random.default_rng(2)
    seeds = {s: 4.5 + rng.normal(0, 0.6) for s in range(5)}           # each seed's trained model
    reps = {s: [m + rng.normal(0, 0.05) for _ in range(3)] for s, m in seeds.items()}
    per_seed = {s: float(np.mean(v)) for s, v in reps.items()}
    assert stats.seed_summary(per_seed).half > 3 * stats.sampling_interval(reps[0]).half
