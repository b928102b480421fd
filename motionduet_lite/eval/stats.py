"""Intervals for the tables and the claims: within a trained model (sampling) and over training seeds.

Two sources of spread move a number in our tables:

    sampling   the protocol's replications of ONE trained model (new noise, new R-precision batches, new
               Diversity pairs); n = exp/eval replications (3 in lite, 20 in the paper)
    training   retraining the same row with another seed (another initialisation and batch order); n = seeds

    iv = t_interval([4.93, 4.10, 5.03])        # Interval(mean, half, n): mean ± half is a 95% Student-t interval
    iv = sampling_interval(result_values)       # the same, named for replications of one model
    h = student_t_half(values, axis=0)          # the Student-t half-width alone, along an axis (arrays too)
    h = t2m_half(values, axis=0)                # T2M's printed ±: 1.96 * population std / sqrt(n)
    d = paired_difference({0: 4.2, 1: 5.0, 2: 4.9}, {0: 3.8, 1: 4.4, 2: 4.1})   # arms sharing seeds: A - B
    d = welch_difference(a_values, b_values)    # arms without shared seeds (Welch-Satterthwaite df)
    e = effect_size_paired(...) / effect_size_welch(...)   # standardised difference with its 95% interval

Student-t, not 1.96: T2M's code (and so the paper's tables) prints 1.96 * std / sqrt(n) with the population
std. For n = 20 that is close to a 95% interval; for n = 3 the 95% interval is t(0.975, 2) * s / sqrt(n) with
the sample std s, about 2.7 times wider (`t2m_interval` keeps T2M's formula for comparison). Our tables print
the Student-t interval; the paper's rows keep the paper's ± as printed. These two formulas live here only:
eval/metrics.py (`mean_interval`, `t2m_mean_interval`), studies/quality.py (`mean_ci`), the tables, the claims
and the results reader all call them.

Effect sizes: Cohen's d for two groups (difference of means / pooled std, Hedges-corrected) and d_z for
paired seeds (mean difference / std of the differences), each with an exact 95% interval from the noncentral t
distribution. Walkthrough: notebooks/09_metrics.ipynb.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize
from scipy import stats as st

LEVEL = 0.95
T2M_Z = 1.96        # the normal quantile T2M's get_metric_statistics multiplies by (its "95%" interval)


@dataclass(frozen=True)
class Interval:
    """mean ± half (a `level` interval) from n values; half is None when n < 2 (no spread to measure)."""
    mean: float
    half: float | None
    n: int
    df: float | None = None
    level: float = LEVEL

    @property
    def low(self) -> float | None:
        return None if self.half is None else self.mean - self.half

    @property
    def high(self) -> float | None:
        return None if self.half is None else self.mean + self.half

    def excludes_zero(self) -> bool:
        return self.half is not None and abs(self.mean) > self.half

    def text(self, digits: int = 3) -> str:
        if self.half is None:
            return f"{self.mean:.{digits}f} (n={self.n}, no interval)"
        return f"{self.mean:+.{digits}f} [{self.low:+.{digits}f}, {self.high:+.{digits}f}] (n={self.n})"

    def to_dict(self) -> dict:
        return {**asdict(self), "low": self.low, "high": self.high}


def t_quantile(df: float, level: float = LEVEL) -> float:
    """The two-sided `level` quantile of Student's t with `df` degrees of freedom (t(0.975, 2) = 4.303)."""
    if not df > 0:
        raise ValueError(f"t_quantile: degrees of freedom must be > 0, got {df}")
    if not 0 < level < 1:
        raise ValueError(f"t_quantile: level must be in (0, 1), got {level}")
    return float(st.t.ppf(0.5 + level / 2, df))


def _values(values, name: str) -> np.ndarray:
    v = np.asarray(list(values), dtype=np.float64)
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"{name}: expected a non-empty list of numbers, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise ValueError(f"{name}: values contain NaN or inf: {v.tolist()}")
    return v


def _replications(values, name: str, axis: int) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0 or v.shape[axis] == 0:
        raise ValueError(f"{name}: expected at least one replication, got shape {v.shape}")
    return v


def student_t_half(values, level: float = LEVEL, axis: int = 0):
    """The Student-t `level` half-width over replications (or seeds) along `axis`: t(n-1) * s / sqrt(n), s the
    sample std (ddof = 1). Needs n >= 2; a float for 1-D values, an array otherwise."""
    v = _replications(values, "student_t_half", axis)
    n = v.shape[axis]
    if n < 2:
        raise ValueError(f"student_t_half: needs at least 2 replications for a spread, got {n}")
    half = t_quantile(n - 1, level) * v.std(axis=axis, ddof=1) / math.sqrt(n)
    return float(half) if v.ndim == 1 else half


def t2m_half(values, axis: int = 0):
    """T2M's printed ± (get_metric_statistics) along `axis`: 1.96 * population std (ddof = 0) / sqrt(n).
    A normal-approximation interval, close to 95% for the paper's 20 replications, too narrow for 3."""
    v = _replications(values, "t2m_half", axis)
    half = T2M_Z * v.std(axis=axis) / math.sqrt(v.shape[axis])
    return float(half) if v.ndim == 1 else half


def t_interval(values, level: float = LEVEL) -> Interval:
    """Mean and Student-t half-width t(df = n-1) * s / sqrt(n), s the sample std (ddof = 1)."""
    v = _values(values, "t_interval")
    n = v.size
    if n < 2:
        return Interval(float(v[0]), None, 1, None, level)
    return Interval(float(v.mean()), student_t_half(v, level), n, float(n - 1), level)


def sampling_interval(replications, level: float = LEVEL) -> Interval:
    """The interval within one trained model: Student-t over the protocol's replications."""
    return t_interval(replications, level)


def t2m_interval(replications) -> float:
    """T2M's printed ± (get_metric_statistics): 1.96 * population std / sqrt(n). Kept to compare with the paper."""
    return t2m_half(_values(replications, "t2m_interval"))


def t_from_t2m(half: float, n: int, level: float = LEVEL) -> float:
    """Turn a printed T2M ± (1.96 * population std / sqrt(n)) into the Student-t half-width for the same n."""
    if n < 2:
        raise ValueError(f"t_from_t2m: n must be >= 2, got {n}")
    return half / T2M_Z * math.sqrt(n / (n - 1)) * t_quantile(n - 1, level)


def paired_difference(a: Mapping, b: Mapping, level: float = LEVEL) -> Interval:
    """Interval of A - B over the seeds both arms have ({seed: value}); t with n-1 df on the differences."""
    common = sorted(set(a) & set(b))
    if not common:
        raise ValueError(f"paired_difference: no shared seeds (A has {sorted(a)}, B has {sorted(b)})")
    return t_interval([a[s] - b[s] for s in common], level)


def welch_difference(a, b, level: float = LEVEL) -> Interval:
    """Interval of mean(A) - mean(B) for independent groups, Welch-Satterthwaite degrees of freedom."""
    a, b = _values(a, "welch_difference A"), _values(b, "welch_difference B")
    diff = float(a.mean() - b.mean())
    if a.size < 2 or b.size < 2:
        return Interval(diff, None, min(a.size, b.size), None, level)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0:
        return Interval(diff, 0.0, min(a.size, b.size), float(a.size + b.size - 2), level)
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    return Interval(diff, t_quantile(df, level) * se, min(a.size, b.size), float(df), level)


def summary_difference(mean_a: float, half_a: float, mean_b: float, half_b: float, n: int,
                       level: float = LEVEL) -> Interval:
    """A - B from printed "mean ± half" (normal-approximation halves of n replications each, as the paper's):
    half of the difference = sqrt(half_a^2 + half_b^2) (independent arms). Used where only summaries exist."""
    return Interval(mean_a - mean_b, math.hypot(half_a, half_b), n, None, level)


# ---- effect sizes ----------------------------------------------------------------------------------------------
def _nct_interval(t_obs: float, df: float, level: float) -> tuple[float, float]:
    """Interval of the noncentrality parameter of a noncentral t with df, given the observed t (by inversion)."""
    alpha = (1 - level) / 2
    span = abs(t_obs) + 10 * (1 + abs(t_obs))

    def solve(p):        # nc with P(T >= t_obs | nc) = p  (increasing in nc)
        f = lambda nc: st.nct.sf(t_obs, df, nc) - p                          # noqa: E731
        lo, hi = t_obs - span, t_obs + span
        while f(lo) > 0:
            lo -= span
        while f(hi) < 0:
            hi += span
        return optimize.brentq(f, lo, hi, xtol=1e-10)
    return solve(alpha), solve(1 - alpha)


@dataclass(frozen=True)
class Effect:
    """A standardised effect size with its `level` interval (None when it cannot be computed)."""
    kind: str                # "d_z" (paired seeds) | "g" (Hedges' g, two groups)
    value: float | None
    low: float | None
    high: float | None
    n: int
    level: float = LEVEL

    def text(self, digits: int = 2) -> str:
        if self.value is None:
            return f"{self.kind} n/a (n={self.n})"
        if self.low is None:
            return f"{self.kind} {self.value:+.{digits}f}"
        return f"{self.kind} {self.value:+.{digits}f} [{self.low:+.{digits}f}, {self.high:+.{digits}f}]"

    def to_dict(self) -> dict:
        return asdict(self)


def effect_size_paired(a: Mapping, b: Mapping, level: float = LEVEL) -> Effect:
    """d_z = mean(A - B) / std(A - B) over shared seeds, with the exact noncentral-t interval."""
    common = sorted(set(a) & set(b))
    d = np.array([a[s] - b[s] for s in common], dtype=np.float64)
    n = d.size
    if n < 2 or d.std(ddof=1) == 0:
        return Effect("d_z", None, None, None, n, level)
    dz = float(d.mean() / d.std(ddof=1))
    lo, hi = _nct_interval(dz * math.sqrt(n), n - 1, level)
    return Effect("d_z", dz, lo / math.sqrt(n), hi / math.sqrt(n), n, level)


def effect_size_welch(a, b, level: float = LEVEL) -> Effect:
    """Hedges' g (pooled-std Cohen's d times the small-sample correction) for two groups, exact interval on d."""
    a, b = _values(a, "effect A"), _values(b, "effect B")
    n1, n2 = a.size, b.size
    if n1 < 2 or n2 < 2:
        return Effect("g", None, None, None, min(n1, n2), level)
    df = n1 + n2 - 2
    sp = math.sqrt(((n1 - 1) * a.var(ddof=1) + (n2 - 1) * b.var(ddof=1)) / df)
    if sp == 0:
        return Effect("g", None, None, None, min(n1, n2), level)
    d = (a.mean() - b.mean()) / sp
    scale = math.sqrt(1 / n1 + 1 / n2)
    lo, hi = _nct_interval(d / scale, df, level)
    j = 1 - 3 / (4 * df - 1)                                              # Hedges' correction
    return Effect("g", float(j * d), float(j * lo * scale), float(j * hi * scale), min(n1, n2), level)


def seed_summary(by_seed: Mapping, level: float = LEVEL) -> Interval:
    """Mean over training seeds ({seed: value of that seed's model}) with its Student-t interval."""
    return t_interval([by_seed[s] for s in sorted(by_seed)], level)
