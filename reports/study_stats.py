"""The statistics of the study report (reports/study_report.py), as small pure functions.

Every test and interval here is distribution-free or exact where the sample is small, and each
function states its method, so that a reader (and tests/study_stats_test.py, which checks every one
against values computed independently) can redo it by hand:

  - wilson(k, n): 95% Wilson score interval of a proportion.
  - median_interval(values): the sample median and its distribution-free 95% interval from order
    statistics (binomial; no bootstrap), or None below MIN_N_FOR_INTERVAL values.
  - signed_rank_test(diffs): Wilcoxon's signed-rank test of paired differences, zeros dropped
    (Wilcoxon's method) and ties given midranks; the exact permutation distribution of the
    statistic over the actual midranks up to EXACT_MAX_NONZERO nonzero differences, the normal
    approximation with tie and continuity corrections above.
  - hodges_lehmann(diffs): the Hodges-Lehmann estimate of a paired shift (median of the Walsh
    averages) with its distribution-free interval (order statistics of the Walsh averages at the
    signed-rank critical values).
  - mcnemar_exact(b, c): the exact McNemar test (two-sided binomial test of the discordant pairs).
  - paired_rate_difference(a, b, c, d): the difference of two paired success rates with Newcombe's
    interval for paired proportions (his method 10, 1998).
  - sign_test(k_plus, k_minus): the exact two-sided sign test (the same binomial as McNemar's).
  - holm(pvalues): Holm's step-down adjustment over one family.

Needs numpy only (and Python's math and statistics modules).

Why MIN_N_FOR_INTERVAL = 6: a distribution-free 95% interval for a median (or for a paired shift)
needs at least 6 values. With n values the widest interval, from the smallest to the largest, misses
the median with probability 2 / 2^n; for n <= 5 that is >= 1/16 = 6.25% > 5%, so no 95% interval
exists, whatever the data. For the same reason no two-sided signed-rank, sign or McNemar test on
fewer than 6 informative pairs (nonzero differences, discordant pairs) can give p < 0.05: its
smallest possible p-value is 2 / 2^n >= 0.0625.
"""

import functools
import math
from statistics import NormalDist

import numpy as np

Z95 = NormalDist().inv_cdf(0.975)  # 1.959963984540054
ALPHA = 0.05
MIN_N_FOR_INTERVAL = 6
# Exact signed-rank distributions up to this many nonzero differences (every built-in study has at
# most 200 seeds per setting; the exact distribution of 500 takes 0.1-0.3 s on this project's 2-core
# machine). Above it the normal approximation with tie and continuity corrections is used: at 500
# tied nonzero differences it was within 2.6e-4 of the exact p-value (3.4% relative where p > 1e-4)
# over 30 random tied samples (profiles/STUDIES.md; tests/study_stats_test.py checks 3e-4).
EXACT_MAX_NONZERO = 500


# ---------------------------------------------------------------- proportions

def wilson(successes, n, z=Z95):
    """95% Wilson score interval (lo, hi) of successes / n; (nan, nan) for n = 0."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def binomial_half_cdf(k, n):
    """P(X <= k) for X ~ Binomial(n, 1/2), computed exactly in integers."""
    if k < 0:
        return 0.0
    if k >= n:
        return 1.0
    # Integer numerator and denominator: Python's int / int rounds correctly, whatever n.
    return sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n


def sign_test(k_plus, k_minus):
    """Exact two-sided sign test: k_plus and k_minus informative pairs (ties dropped) under
    Binomial(k_plus + k_minus, 1/2); p = min(1, 2 P(X <= min(k_plus, k_minus))). 1.0 when there is
    no informative pair."""
    n = k_plus + k_minus
    if n == 0:
        return 1.0
    return min(1.0, 2.0 * binomial_half_cdf(min(k_plus, k_minus), n))


def mcnemar_exact(b, c):
    """Exact McNemar test of paired successes: b pairs where only the first succeeded, c where only
    the second did; the two-sided binomial test of b out of b + c at 1/2 (the concordant pairs carry
    no information on the difference)."""
    return sign_test(b, c)


def paired_rate_difference(both, only_a, only_b, neither, z=Z95):
    """Difference of paired success rates p_a - p_b = (only_a - only_b) / n with Newcombe's 95%
    interval for paired proportions (Newcombe 1998, Stat. Med. 17:2635, method 10: the Wilson
    intervals of the two marginal rates combined by "square and add" with the phi correlation of the
    2x2 table, phi's numerator ad - bc reduced by n/2 when it exceeds n/2 and set to 0 between 0 and
    n/2; phi = 0 when a margin is empty). Returns (difference, lo, hi); (nan, nan, nan) for n = 0."""
    a, b, c, d = both, only_a, only_b, neither
    n = a + b + c + d
    if n == 0:
        return (float("nan"), float("nan"), float("nan"))
    p1, p2 = (a + b) / n, (a + c) / n
    l1, u1 = wilson(a + b, n, z)
    l2, u2 = wilson(a + c, n, z)
    margins = (a + b) * (c + d) * (a + c) * (b + d)
    phi = 0.0
    if margins > 0:
        num = a * d - b * c
        if num > n / 2:
            num -= n / 2
        elif num >= 0:
            num = 0.0
        phi = num / math.sqrt(margins)
    diff = p1 - p2
    dl = math.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    du = math.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return (diff, max(-1.0, diff - dl), min(1.0, diff + du))


# ---------------------------------------------------------------- medians

def order_statistic_rank(n, alpha=ALPHA):
    """The 1-based rank k of the lower end of the distribution-free (1 - alpha) interval of a median
    of n values, [x(k), x(n + 1 - k)]: the largest k with P(Binomial(n, 1/2) <= k - 1) <= alpha / 2.
    0 when no such interval exists (n < 6 at 95%)."""
    k = 0
    while k + 1 <= n and binomial_half_cdf(k, n) <= alpha / 2:
        k += 1
    return k


def median_interval(values, alpha=ALPHA):
    """(median, lo, hi, level) of the values with the order-statistic interval [x(k), x(n + 1 - k)]
    (level = its exact coverage for a continuous distribution, >= 1 - alpha), or None with fewer
    than MIN_N_FOR_INTERVAL values (the report then says "too few trials")."""
    v = np.sort(np.asarray([x for x in values if x is not None], dtype=float))
    n = v.size
    if n < MIN_N_FOR_INTERVAL:
        return None
    k = order_statistic_rank(n, alpha)
    level = 1.0 - 2.0 * binomial_half_cdf(k - 1, n)
    return (float(np.median(v)), float(v[k - 1]), float(v[n - k]), level)


# ---------------------------------------------------------------- signed ranks

def midranks(values):
    """Ranks 1..n of the values, tied values given the mean of the ranks they span."""
    v = np.asarray(values, dtype=float)
    order = np.argsort(v, kind="mergesort")
    ranks = np.empty(v.size, dtype=float)
    sv = v[order]
    i = 0
    while i < v.size:
        j = i
        while j + 1 < v.size and sv[j + 1] == sv[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def signed_rank_null(doubled_ranks):
    """The exact null distribution of 2 T+ (T+ = the sum of the ranks of the positive differences)
    when each rank's sign is + or - with probability 1/2 independently: probabilities indexed by
    2 T+ = 0 .. sum(doubled_ranks). Doubled so that midranks (multiples of 1/2) are integers."""
    total = int(sum(doubled_ranks))
    prob = np.zeros(total + 1)
    prob[0] = 1.0
    top = 0
    for r in doubled_ranks:
        r = int(r)
        # numpy evaluates overlapping operands as if the right-hand side were copied first.
        prob[r:top + r + 1] += prob[:top + 1]
        top += r
        prob[:top + 1] *= 0.5
    return prob


class SignedRank:
    """The result of signed_rank_test: n pairs, zeros dropped, T+ over the nonzero ones, the
    two-sided p-value and how it was computed ("exact", "normal", or "none" without a nonzero
    difference)."""

    def __init__(self, n, n_zero, t_plus, p, method):
        self.n, self.n_zero, self.t_plus, self.p, self.method = n, n_zero, t_plus, p, method

    @property
    def n_nonzero(self):
        return self.n - self.n_zero

    def __repr__(self):
        return (f"SignedRank(n={self.n}, n_zero={self.n_zero}, t_plus={self.t_plus}, p={self.p}, "
                f"method={self.method!r})")


def signed_rank_test(diffs, exact_max_nonzero=EXACT_MAX_NONZERO):
    """Wilcoxon's signed-rank test of H0: the paired differences are symmetric about 0.

    Zeros are dropped (Wilcoxon's method: a zero says nothing about the sign) and the test is
    conditional on them; the nonzero |d| get midranks, and T+ is the sum of the ranks of the positive
    differences. Up to exact_max_nonzero nonzero differences the p-value is exact: under H0 each
    sign is + or - with probability 1/2 given the |d|, so the null distribution of T+ is that of the
    2^n sign flips over these very midranks (computed by convolution, not by enumeration), and
    p = P(|T+ - mu| >= |t - mu|), mu = sum(ranks) / 2 (the distribution is symmetric about mu).
    Above, z = (|t - mu| - 1/2) / sigma with sigma^2 = sum(rank^2) / 4 (which is
    n(n+1)(2n+1)/24 less sum(t^3 - t)/48 over the tie groups) and p = 2 (1 - Phi(z)), at most 1."""
    d = np.asarray([x for x in diffs], dtype=float)
    nz = d[d != 0]
    n_zero = int(d.size - nz.size)
    if nz.size == 0:
        return SignedRank(int(d.size), n_zero, 0.0, 1.0, "none")
    ranks = midranks(np.abs(nz))
    t_plus = float(ranks[nz > 0].sum())
    total = float(ranks.sum())
    if nz.size <= exact_max_nonzero:
        doubled = np.rint(2 * ranks).astype(np.int64)
        prob = signed_rank_null(doubled)
        t2 = int(round(2 * t_plus))
        s2 = int(doubled.sum())
        # |2 t - s| in doubled units: integers, so the comparison has no rounding.
        dist = np.abs(2 * np.arange(prob.size) - s2)
        p = float(prob[dist >= abs(2 * t2 - s2)].sum())
        return SignedRank(int(d.size), n_zero, t_plus, min(1.0, p), "exact")
    mu = total / 2
    sigma = math.sqrt(float((ranks ** 2).sum()) / 4)
    z = (abs(t_plus - mu) - 0.5) / sigma
    p = 1.0 if z <= 0 else math.erfc(z / math.sqrt(2))
    return SignedRank(int(d.size), n_zero, t_plus, min(1.0, p), "normal")


@functools.lru_cache(maxsize=None)  # a report asks for the same few n again and again
def signed_rank_critical(n, alpha=ALPHA, exact_max=EXACT_MAX_NONZERO):
    """The 1-based rank k of the lower end of the distribution-free (1 - alpha) interval of a shift
    from the n(n+1)/2 Walsh averages, [W(k), W(M + 1 - k)]: the largest k with P(T+ <= k - 1) <=
    alpha / 2 under the untied signed-rank distribution of n (ranks 1..n), and the interval's exact
    level 1 - 2 P(T+ <= k - 1). Exact up to exact_max, the normal approximation with continuity
    correction above (k = floor(mu + 1/2 - z sigma)). k = 0 when no interval exists (n < 6)."""
    m = n * (n + 1) // 2
    if n <= exact_max:
        prob = signed_rank_null(2 * np.arange(1, n + 1))[::2]  # T+ = 0..M (doubled ranks are even)
        cdf = np.cumsum(prob)
        # k - 1 = the largest t with cdf[t] <= alpha / 2; k = 0 when even t = 0 is too likely.
        ok = np.nonzero(cdf <= alpha / 2 + 1e-15)[0]
        if ok.size == 0:
            return 0, float("nan")
        k = int(ok[-1]) + 1
        return k, 1.0 - 2.0 * float(cdf[k - 1])
    mu = m / 2
    sigma = math.sqrt(n * (n + 1) * (2 * n + 1) / 24)
    z = NormalDist().inv_cdf(1 - alpha / 2)
    k = int(math.floor(mu + 0.5 - z * sigma))
    level = 1.0 - 2.0 * NormalDist().cdf((k - 1 + 0.5 - mu) / sigma)
    return max(k, 0), level


def walsh_averages(diffs):
    """The n(n+1)/2 averages (d_i + d_j) / 2 over i <= j, sorted."""
    d = np.asarray(diffs, dtype=float)
    i, j = np.triu_indices(d.size)
    return np.sort((d[i] + d[j]) / 2)


def hodges_lehmann(diffs, alpha=ALPHA):
    """(estimate, lo, hi, level) of the paired shift: the Hodges-Lehmann estimate (the median of the
    Walsh averages of every difference, zeros included) and its distribution-free interval
    [W(k), W(M + 1 - k)] (signed_rank_critical; level = its exact coverage for continuous symmetric
    differences; closed, so that with tied data it covers at least as often). None with fewer than
    MIN_N_FOR_INTERVAL differences."""
    d = [x for x in diffs]
    n = len(d)
    if n < MIN_N_FOR_INTERVAL:
        return None
    w = walsh_averages(d)
    k, level = signed_rank_critical(n, alpha)
    return (float(np.median(w)), float(w[k - 1]), float(w[w.size - k]), level)


# ---------------------------------------------------------------- multiplicity

def holm(pvalues):
    """Holm's step-down adjusted p-values of one family, in the input's order: sort the m p-values
    ascending, multiply the i-th smallest (1-based) by m - i + 1, make them non-decreasing
    (running maximum) and cap them at 1. A comparison is significant at familywise level alpha when
    its adjusted p-value is below alpha. None entries (comparisons outside the family) stay None."""
    idx = [i for i, p in enumerate(pvalues) if p is not None]
    m = len(idx)
    out = [None] * len(pvalues)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda i: (pvalues[i], i))):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out
