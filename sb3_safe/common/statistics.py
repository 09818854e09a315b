"""The statistics of the package's result tables: mean, sample std, Student-t intervals, Welch's t-test and the
feasibility verdict (``docs/tools/benchmark.rst``, "The statistics").

The tables summarise a few seeds (3 or 5), so every spread is the **sample** standard deviation (ddof 1), every
interval a Student-t interval, and a comparison of two configurations Welch's two-sided t-test (unequal
variances, Welch-Satterthwaite degrees of freedom). The t distribution is computed here (its CDF from the
regularised incomplete beta function, its quantile by bisection on the CDF) so that the package needs no SciPy;
tests compare it with tabulated values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

#: the confidence of every interval of the tables
CONFIDENCE = 0.95
#: a verdict is "within noise" when the mean is less than this many standard errors from the limit
NOISE_SE = 2.0

Verdict = Literal["within", "within noise", "above"]
VERDICTS: tuple[Verdict, ...] = ("within", "within noise", "above")


def _betacf(a: float, b: float, x: float) -> float:
    """The continued fraction of the incomplete beta function (modified Lentz's method)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            return h
    raise ArithmeticError(f"incomplete beta: no convergence for a={a}, b={b}, x={x}")


def betainc(a: float, b: float, x: float) -> float:
    """The regularised incomplete beta function ``I_x(a, b)`` for ``a, b > 0`` and ``0 <= x <= 1``."""
    if not (a > 0 and b > 0):
        raise ValueError(f"betainc needs a > 0 and b > 0, got a={a}, b={b}")
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"betainc needs 0 <= x <= 1, got {x}")
    if x in (0.0, 1.0):
        return x
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(log_front) * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """``P(T <= t)`` for Student's t distribution with ``df`` (> 0, not necessarily integer) degrees of freedom."""
    if not df > 0:
        raise ValueError(f"the t distribution needs df > 0, got {df}")
    if math.isnan(t):
        return math.nan
    if math.isinf(t):
        return 1.0 if t > 0 else 0.0
    tail = 0.5 * betainc(df / 2.0, 0.5, df / (df + t * t))  # P(T > |t|)
    return 1.0 - tail if t >= 0 else tail


def t_sf_two_sided(t: float, df: float) -> float:
    """The two-sided p-value ``P(|T| >= |t|)``."""
    if math.isnan(t):
        return math.nan
    if math.isinf(t):
        return 0.0
    return betainc(df / 2.0, 0.5, df / (df + t * t))


def t_ppf(p: float, df: float) -> float:
    """The ``p``-quantile of Student's t distribution with ``df`` degrees of freedom (bisection on :func:`t_cdf`,
    to the float precision of the CDF)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"t_ppf needs 0 < p < 1, got {p}")
    if p < 0.5:
        return -t_ppf(1.0 - p, df)
    if p == 0.5:
        return 0.0
    low, high = 0.0, 1.0
    while t_cdf(high, df) < p:
        low, high = high, high * 2.0
        if high > 1e300:
            return math.inf
    for _ in range(200):
        middle = 0.5 * (low + high)
        if middle in (low, high):
            break
        if t_cdf(middle, df) < p:
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)


@dataclass(frozen=True)
class Summary:
    """Mean, sample std (ddof 1), standard error of the mean and the Student-t interval of a few values (seeds).

    With one value the std, the standard error and the interval are NaN; with none, everything is NaN."""

    n: int
    mean: float
    std: float
    se: float
    ci_low: float
    ci_high: float


def summarize(values: np.ndarray | list[float], confidence: float = CONFIDENCE) -> Summary:
    """:class:`Summary` of the finite ``values``: ``mean ± t_{(1+confidence)/2, n-1} · std / sqrt(n)``."""
    array = np.asarray(values, dtype=float)
    array = array[np.isfinite(array)]
    n = len(array)
    nan = math.nan
    if n == 0:
        return Summary(0, nan, nan, nan, nan, nan)
    mean = float(array.mean())
    if n == 1:
        return Summary(1, mean, nan, nan, nan, nan)
    std = float(array.std(ddof=1))
    se = std / math.sqrt(n)
    half = t_ppf(0.5 + confidence / 2.0, n - 1) * se
    return Summary(n, mean, std, se, mean - half, mean + half)


@dataclass(frozen=True)
class WelchTest:
    """Welch's two-sided t-test of ``mean(a) − mean(b)`` (unequal variances).

    ``diff`` the difference of the means, ``se`` its standard error ``sqrt(s_a²/n_a + s_b²/n_b)``, ``df`` the
    Welch-Satterthwaite degrees of freedom, ``t = diff / se``, ``p`` the two-sided p-value and
    ``[ci_low, ci_high]`` the ``confidence`` interval of the difference, ``diff ± t_{df} · se``. With fewer than
    two values on a side everything but ``diff`` is NaN; when both sides have no spread (``se = 0``), ``p`` is 1
    for equal means and 0 otherwise, and the interval is the point ``diff``.
    """

    n_a: int
    n_b: int
    diff: float
    se: float
    df: float
    t: float
    p: float
    ci_low: float
    ci_high: float

    @property
    def significant(self) -> bool:
        """``p < 1 − confidence`` (the interval excludes 0); False when the test could not be made."""
        return bool(np.isfinite(self.p) and self.p < 1.0 - CONFIDENCE)


def welch_test(a: np.ndarray | list[float], b: np.ndarray | list[float], confidence: float = CONFIDENCE) -> WelchTest:
    """:class:`WelchTest` of the finite values of ``a`` against those of ``b``."""
    first, second = summarize(a, confidence), summarize(b, confidence)
    diff = first.mean - second.mean
    nan = math.nan
    if first.n < 2 or second.n < 2:
        return WelchTest(first.n, second.n, diff, nan, nan, nan, nan, nan, nan)
    va, vb = first.std**2 / first.n, second.std**2 / second.n
    se = math.sqrt(va + vb)
    if se == 0.0:
        p = 1.0 if diff == 0 else 0.0
        return WelchTest(first.n, second.n, diff, 0.0, nan, math.copysign(math.inf, diff) if diff else 0.0, p, diff, diff)
    df = (va + vb) ** 2 / (va**2 / (first.n - 1) + vb**2 / (second.n - 1))
    t = diff / se
    half = t_ppf(0.5 + confidence / 2.0, df) * se
    return WelchTest(first.n, second.n, diff, se, df, t, t_sf_two_sided(t, df), diff - half, diff + half)


def verdict(mean: float, se: float, limit: float) -> Verdict | None:
    """Feasibility of a mean cost against the limit ``d``: ``"within noise"`` when ``|mean − d| < 2·se`` (the
    evaluation cannot tell it from the limit), else ``"within"`` (below) or ``"above"``. A NaN standard error
    (one value) judges the mean alone; None when there is no mean cost."""
    if not np.isfinite(mean):
        return None
    if np.isfinite(se) and abs(mean - limit) < NOISE_SE * se:
        return "within noise"
    return "within" if mean <= limit else "above"
