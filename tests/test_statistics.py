"""The statistics of the result tables (sb3_safe.common.statistics; docs/tools/benchmark.rst, "The statistics"):
the Student-t distribution against tabulated values and an independent high-precision integration (mpmath, a
dependency of torch's sympy), the sample std and the t-interval, Welch's test, and the feasibility verdict."""

import math

import mpmath
import numpy as np
import pytest

from sb3_safe.common.statistics import betainc, summarize, t_cdf, t_ppf, t_sf_two_sided, verdict, welch_test


def _t_cdf_reference(t, df):
    """P(T ≤ t) by integrating the t density at 30 digits."""
    mpmath.mp.dps = 30
    nu = mpmath.mpf(df)
    front = mpmath.gamma((nu + 1) / 2) / (mpmath.sqrt(nu * mpmath.pi) * mpmath.gamma(nu / 2))

    def density(x):
        return front * (1 + x * x / nu) ** (-(nu + 1) / 2)

    return float(mpmath.mpf("0.5") + mpmath.quad(density, [0, t]))


def test_t_quantiles_are_the_tables():
    """t(0.975, df) of the printed tables, and the closed forms of df = 1 (Cauchy) and df = 2."""
    tabulated = {1: 12.706205, 2: 4.302653, 3: 3.182446, 4: 2.776445, 5: 2.570582, 10: 2.228139, 30: 2.042272}
    for df, value in tabulated.items():
        assert t_ppf(0.975, df) == pytest.approx(value, abs=1e-6), df
    assert t_ppf(0.975, 1) == pytest.approx(math.tan(math.pi * 0.475), rel=1e-12)
    assert t_ppf(0.975, 2) == pytest.approx(0.95 * math.sqrt(2 / (4 * 0.975 * 0.025)), rel=1e-12)
    assert t_ppf(0.025, 3) == pytest.approx(-t_ppf(0.975, 3)) and t_ppf(0.5, 7) == 0.0
    assert t_ppf(0.975, 1e7) == pytest.approx(1.959964, abs=1e-5)  # the normal's quantile as df → ∞


@pytest.mark.parametrize("df", [1, 2, 3, 4.7, 10, 57.3])
def test_t_cdf_against_an_independent_integration(df):
    for t in (-6.0, -1.3, 0.0, 0.4, 2.0, 4.303):
        assert t_cdf(t, df) == pytest.approx(_t_cdf_reference(t, df), abs=1e-12), (t, df)
        assert t_sf_two_sided(t, df) == pytest.approx(2 * (1 - _t_cdf_reference(abs(t), df)), abs=1e-12)
    for p in (0.6, 0.9, 0.975, 0.995):
        assert t_cdf(t_ppf(p, df), df) == pytest.approx(p, abs=1e-13)


def test_incomplete_beta():
    assert betainc(2.0, 3.0, 0.4) == pytest.approx(float(mpmath.betainc(2, 3, 0, 0.4, regularized=True)), rel=1e-13)
    assert betainc(0.5, 0.5, 0.5) == pytest.approx(0.5, rel=1e-13) and betainc(1, 1, 0.3) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        betainc(1.0, 1.0, 1.5)


def test_summary_is_the_sample_std_and_the_t_interval():
    summary = summarize([1.0, 2.0, 4.0, float("nan")])  # NaN dropped
    assert (summary.n, summary.mean) == (3, pytest.approx(7 / 3))
    assert summary.std == pytest.approx(np.std([1, 2, 4], ddof=1)) and summary.std != pytest.approx(np.std([1, 2, 4]))
    half = t_ppf(0.975, 2) * summary.std / math.sqrt(3)
    assert (summary.ci_low, summary.ci_high) == (pytest.approx(7 / 3 - half), pytest.approx(7 / 3 + half))
    one = summarize([5.0])
    assert one.mean == 5.0 and all(math.isnan(v) for v in (one.std, one.se, one.ci_low, one.ci_high))
    assert summarize([]).n == 0


def test_welch_test_by_hand():
    """a = (1, 2, 3), b = (4, 5, 6): diff −3, se = √(2/3), t = −3.674, Welch df = 4 (equal variances and sizes)."""
    test = welch_test([1, 2, 3], [4, 5, 6])
    assert test.diff == -3 and test.se == pytest.approx(math.sqrt(2 / 3)) and test.df == pytest.approx(4.0)
    assert test.t == pytest.approx(-3 / math.sqrt(2 / 3))
    assert test.p == pytest.approx(2 * (1 - _t_cdf_reference(3 / math.sqrt(2 / 3), 4)), rel=1e-10)
    assert test.ci_low == pytest.approx(-3 - 2.776445 * math.sqrt(2 / 3), abs=1e-5) and test.significant
    unequal = welch_test([1.0, 2.0, 4.0, 8.0], [3.0, 3.5])  # Welch-Satterthwaite df for unequal variances
    va, vb = np.var([1, 2, 4, 8], ddof=1) / 4, np.var([3, 3.5], ddof=1) / 2
    assert unequal.df == pytest.approx((va + vb) ** 2 / (va**2 / 3 + vb**2 / 1))
    assert not welch_test([1.0, 2.0, 3.0], [1.5, 2.5, 3.5]).significant
    assert math.isnan(welch_test([1.0], [2.0, 3.0]).p)  # one seed: no test
    constant = welch_test([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert (constant.diff, constant.p, constant.significant) == (0.0, 1.0, False)
    assert welch_test([1.0, 1.0], [0.0, 0.0]).p == 0.0


def test_verdict():
    """Within noise when |mean − d| < 2 SE, else within or above."""
    assert verdict(22.1, 4.4, 25.0) == "within noise" and verdict(27.0, 1.0, 25.0) == "above"
    assert verdict(10.9, 2.0, 25.0) == "within" and verdict(25.0, 0.0, 25.0) == "within"
    assert verdict(30.0, float("nan"), 25.0) == "above" and verdict(float("nan"), 1.0, 25.0) is None
