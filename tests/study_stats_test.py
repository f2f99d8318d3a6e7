"""Known answers for every statistic of the study report (reports/study_stats.py).

Each expected value is computed here independently of the function under test: by brute-force
enumeration of sign flips or subsets, by hand (the arithmetic is in the comments), from closed forms,
or taken from published examples. Run by CTest (tests/CMakeLists.txt: study_stats_test) as
`/usr/bin/python3 -B -m pytest tests/study_stats_test.py`.
"""

import itertools
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reports"))
import study_stats as st  # noqa: E402

Z = 1.959963984540054


# ---------------------------------------------------------------- independent references

def ref_midranks(values):
    """Midranks by counting: rank(x) = #(< x) + (#(== x) + 1) / 2."""
    return [sum(1 for y in values if y < x) + (sum(1 for y in values if y == x) + 1) / 2 for x in values]


def ref_signed_rank_p(diffs):
    """Two-sided exact signed-rank p by enumerating all 2^n sign flips of the nonzero |d| midranks."""
    nz = [d for d in diffs if d != 0]
    if not nz:
        return 1.0
    ranks = ref_midranks([abs(d) for d in nz])
    mu = sum(ranks) / 2
    t = sum(r for r, d in zip(ranks, nz) if d > 0)
    hits = 0
    for signs in itertools.product((0, 1), repeat=len(nz)):
        tp = sum(r for r, s in zip(ranks, signs) if s)
        if abs(tp - mu) >= abs(t - mu) - 1e-9:
            hits += 1
    return hits / 2 ** len(nz)


def ref_walsh(diffs):
    return sorted((diffs[i] + diffs[j]) / 2 for i in range(len(diffs)) for j in range(i, len(diffs)))


def ref_untied_cdf(n, t):
    """P(T+ <= t) for ranks 1..n, by enumerating the 2^n subsets."""
    return sum(1 for signs in itertools.product((0, 1), repeat=n)
               if sum(r for r, s in zip(range(1, n + 1), signs) if s) <= t) / 2 ** n


# ---------------------------------------------------------------- Wilson

@pytest.mark.parametrize("k,n,lo,hi", [
    # Newcombe (1998), Stat. Med. 17:857, Table II, method 3 (Wilson score), to 4 decimals.
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0000, 0.1611), (1, 29, 0.0061, 0.1718)])
def test_wilson_matches_newcombes_published_examples(k, n, lo, hi):
    got = st.wilson(k, n)
    assert got[0] == pytest.approx(lo, abs=5e-5) and got[1] == pytest.approx(hi, abs=5e-5)


def test_wilson_all_successes_has_the_closed_form_lower_bound():
    # p = 1: centre - half = 1 / (1 + z^2 / n) = n / (n + z^2).
    assert st.wilson(10, 10) == pytest.approx((10 / (10 + Z * Z), 1.0), rel=1e-12)
    assert all(math.isnan(x) for x in st.wilson(0, 0))


# ---------------------------------------------------------------- medians

def test_median_interval_needs_six_values():
    assert st.median_interval([]) is None
    assert st.median_interval([3.0]) is None            # n = 1
    assert st.median_interval([1, 2, 3, 4, 5]) is None  # 2 / 2^5 = 6.25% > 5%: no 95% interval
    # n = 6: [x(1), x(6)], coverage 1 - 2 / 64.
    assert st.median_interval([6, 1, 5, 2, 4, 3]) == (3.5, 1.0, 6.0, 1 - 2 / 64)


def test_median_interval_of_twenty_uses_the_sixth_and_fifteenth_values():
    # P(Bin(20, 1/2) <= 5) = (1 + 20 + 190 + 1140 + 4845 + 15504) / 2^20 = 21700 / 1048576 = 0.0207 <= 0.025,
    # P(<= 6) = (21700 + 38760) / 2^20 = 0.0577 > 0.025: k = 6, interval [x(6), x(15)].
    values = [10 * i for i in range(20, 0, -1)]  # 10..200, unsorted
    assert st.median_interval(values) == (105.0, 60.0, 150.0, 1 - 2 * 21700 / 1048576)


def test_median_interval_all_equal():
    assert st.median_interval([7.5] * 9) == (7.5, 7.5, 7.5, pytest.approx(1 - 2 * 10 / 512))


def test_order_statistic_rank_by_enumeration():
    for n in range(1, 30):
        cdf = [sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n for k in range(n + 1)]
        expected = max([k + 1 for k in range(n) if cdf[k] <= 0.025], default=0)
        assert st.order_statistic_rank(n) == expected, n


# ---------------------------------------------------------------- signed ranks

def test_midranks():
    assert list(st.midranks([3, 1, 4, 1, 5, 9, 2, 6, 5, 3])) == ref_midranks([3, 1, 4, 1, 5, 9, 2, 6, 5, 3])
    assert list(st.midranks([2, 2, 2])) == [2.0, 2.0, 2.0]


def test_signed_rank_textbook_example():
    # Hollander & Wolfe, Nonparametric Statistical Methods, the Hamilton depression scale data
    # (first minus second visit): T+ = 40 over n = 9 untied; P(T+ >= 40) = P(T+ <= 5) = 10 / 512 (the
    # subsets of 1..9 summing to at most 5: {}, 1, 2, 3, 4, 5, 12, 13, 14, 23), two-sided 20 / 512.
    d = [0.952, -0.147, 1.022, 0.430, 0.620, 0.590, 0.490, -0.080, 0.010]
    r = st.signed_rank_test(d)
    assert (r.t_plus, r.method, r.n_zero) == (40.0, "exact", 0)
    assert r.p == 20 / 512


def test_signed_rank_ties_by_hand():
    # [1, 1, 2]: midranks 1.5, 1.5, 3; T+ = 6 = the maximum; only all + and all - are as extreme: 2 / 8.
    assert st.signed_rank_test([1, 1, 2]).p == 0.25
    # Seven equal positive differences: all midranks 4, T+ = 28: 2 / 2^7.
    r = st.signed_rank_test([3] * 7)
    assert (r.t_plus, r.p) == (28.0, 2 / 128)


@pytest.mark.parametrize("diffs", [
    [1, 1, 2, 2, 2, -3, 4, 4, -5],                       # ties of 2 and 3, two negatives
    [0, 0, 1, -2, 3, 3, -3, 4, 6, 6, 6, -1],             # zeros and ties across signs
    [-5, -5, -5, -5, 2, 2, 7, 7, 7, 0, 9, -9, 1],        # heavy ties
    [12, -7, 3, 3, 8, 15, -2, 11, 4, 9, 6, 13, 10, -1],  # n = 14 with one tie
    [0.5, 0.5, -0.25, 1.5, 1.5, 1.5, 2.0, -2.0],         # non-integer midrank sums
])
def test_signed_rank_equals_brute_force_sign_flips(diffs):
    r = st.signed_rank_test(diffs)
    assert r.method == "exact"
    assert r.p == pytest.approx(ref_signed_rank_p(diffs), rel=1e-12, abs=1e-15)
    assert r.n_zero == sum(1 for d in diffs if d == 0)


def test_signed_rank_zeros_are_dropped():
    # Wilcoxon's method: the p-value with zeros is the p-value without them.
    with_zeros = st.signed_rank_test([0, 0, 0, 4, 5, -1, 6, 7, 8])
    assert with_zeros.p == st.signed_rank_test([4, 5, -1, 6, 7, 8]).p == 4 / 64  # T- = 1: {} and {1}, twice
    assert (with_zeros.n, with_zeros.n_zero, with_zeros.n_nonzero) == (9, 3, 6)


def test_signed_rank_degenerate_cases():
    assert st.signed_rank_test([]).p == 1.0
    r = st.signed_rank_test([0, 0, 0, 0])  # all equal pairs: no evidence either way
    assert (r.p, r.method, r.n_zero) == (1.0, "none", 4)
    assert st.signed_rank_test([5]).p == 1.0   # n = 1: T+ is 0 or 1, each with 1/2
    assert st.signed_rank_test([-2.5]).p == 1.0


def test_signed_rank_untied_matches_scipy_exact():
    # scipy's exact method is right when nothing ties (its flaw is only with ties: issue 17).
    scipy_stats = pytest.importorskip("scipy.stats")
    d = [1.3, -0.4, 2.2, 3.1, 0.7, -1.9, 4.4, 2.8, 0.2, 5.5, -3.6, 1.1, 6.0, 0.9, 2.5]
    assert st.signed_rank_test(d).p == pytest.approx(scipy_stats.wilcoxon(d, method="exact").pvalue, rel=1e-12)


def test_signed_rank_normal_approximation_above_the_exact_limit():
    # 600 tied integer differences with zeros, from a fixed pattern. The reference: midranks by
    # counting, sigma^2 = n(n+1)(2n+1)/24 - sum(t^3 - t)/48 over the tie groups (the textbook form,
    # not the sum of squared ranks the function uses), z = (|T+ - n(n+1)/4| - 1/2) / sigma,
    # p = erfc(z / sqrt(2)).
    d = [((7 * i) % 13) - 5 for i in range(600)]
    r = st.signed_rank_test(d)
    assert r.method == "normal" and st.EXACT_MAX_NONZERO < 600 - r.n_zero
    nz = [x for x in d if x != 0]
    n = len(nz)
    absd = [abs(x) for x in nz]
    ranks = {}
    for v in set(absd):
        ranks[v] = sum(1 for y in absd if y < v) + (absd.count(v) + 1) / 2
    t_plus = sum(ranks[abs(x)] for x in nz if x > 0)
    ties = sum(c ** 3 - c for c in (absd.count(v) for v in set(absd)))
    sigma = math.sqrt(n * (n + 1) * (2 * n + 1) / 24 - ties / 48)
    z = (abs(t_plus - n * (n + 1) / 4) - 0.5) / sigma
    assert r.t_plus == t_plus
    assert r.p == pytest.approx(math.erfc(z / math.sqrt(2)), rel=1e-10)


def test_normal_approximation_is_close_to_exact_at_the_limit():
    # The claim in study_stats (EXACT_MAX_NONZERO): at 500 nonzero tied differences the corrected
    # normal approximation is within 3e-4 of the exact p-value.
    rng = np.random.default_rng(17)
    for shift in (0.0, 0.8, 1.6):
        d = rng.integers(-20, 20, size=500) + np.round(rng.normal(shift, 1, size=500)).astype(int)
        exact = st.signed_rank_test(d, exact_max_nonzero=10 ** 6)
        normal = st.signed_rank_test(d, exact_max_nonzero=0)
        assert (exact.method, normal.method) == ("exact", "normal")
        assert abs(exact.p - normal.p) < 3e-4, (shift, exact.p, normal.p)


def test_exact_null_distribution_is_a_distribution():
    prob = st.signed_rank_null([2, 3, 3, 5, 8])  # doubled midranks 1, 1.5, 1.5, 2.5, 4
    assert prob.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.allclose(prob, prob[::-1])  # symmetric about the mean
    # P(2 T+ = 3) = the subsets {3} (two of them) over 32.
    assert prob[3] == 2 / 32


# ---------------------------------------------------------------- Hodges-Lehmann

def test_hodges_lehmann_textbook_example():
    # Hollander & Wolfe's depression data again: the estimate is the median of the 45 Walsh
    # averages, 0.46. The 95% interval: the largest k with P(T+ <= k - 1) <= 0.025 for n = 9 is 6
    # (P(T+ <= 5) = 10/512 = 0.0195, P(T+ <= 6) = 14/512 = 0.0273), so [W(6), W(40)]: the sixth
    # smallest Walsh average is 0.010 (after -0.147, -0.1135, -0.080, -0.0685, -0.035) and the sixth
    # largest is 0.786 (after 1.022, 0.987, 0.952, 0.821, 0.806); level 1 - 20/512.
    d = [0.952, -0.147, 1.022, 0.430, 0.620, 0.590, 0.490, -0.080, 0.010]
    est, lo, hi, level = st.hodges_lehmann(d)
    assert est == pytest.approx(0.46, abs=1e-12)
    assert (lo, hi) == (pytest.approx(0.010, abs=1e-12), pytest.approx(0.786, abs=1e-12))
    assert level == 1 - 20 / 512
    w = ref_walsh(d)
    assert (lo, hi) == (w[5], w[39])


def test_hodges_lehmann_brute_force_with_ties_and_zeros():
    d = [0, 0, 3, 3, -1, 4, 4, 4, 7, -2, 0, 5]
    n = len(d)
    w = ref_walsh(d)
    k = max(t + 1 for t in range(n * (n + 1) // 2) if ref_untied_cdf(n, t) <= 0.025)
    est, lo, hi, level = st.hodges_lehmann(d)
    m = len(w)
    assert est == (w[m // 2] if m % 2 else (w[m // 2 - 1] + w[m // 2]) / 2)
    assert (lo, hi) == (w[k - 1], w[m - k])
    assert level == pytest.approx(1 - 2 * ref_untied_cdf(n, k - 1), rel=1e-12)


def test_hodges_lehmann_small_and_degenerate():
    assert st.hodges_lehmann([1, 2, 3, 4, 5]) is None  # too few trials
    assert st.hodges_lehmann([]) is None
    # n = 6: k = 1 (P(T+ <= 0) = 1/64), the interval is [min, max] of the differences.
    assert st.hodges_lehmann([4, -1, 2, 9, 3, 0])[1:] == (-1.0, 9.0, 1 - 2 / 64)
    assert st.hodges_lehmann([2.0] * 8)[:3] == (2.0, 2.0, 2.0)  # all equal
    assert st.hodges_lehmann([0] * 10)[:3] == (0.0, 0.0, 0.0)


def test_signed_rank_critical_values_by_enumeration():
    for n in range(1, 15):
        expected = max([t + 1 for t in range(n * (n + 1) // 2 + 1) if ref_untied_cdf(n, t) <= 0.025], default=0)
        assert st.signed_rank_critical(n)[0] == expected, n


def test_signed_rank_critical_large_n_normal_is_close_to_exact():
    k_normal, level = st.signed_rank_critical(800, exact_max=0)
    k_exact, _ = st.signed_rank_critical(800, exact_max=10 ** 6)
    # mu = 800 * 801 / 4 = 160200, sigma^2 = 800 * 801 * 1601 / 24 = 42746700: k = floor(mu + 1/2 - z sigma).
    assert k_normal == math.floor(160200 + 0.5 - Z * math.sqrt(42746700))
    # Out of M = 320400 Walsh averages the two ranks differ by 2 (measured): the same interval to
    # within a few of the order statistics.
    assert abs(k_normal - k_exact) <= 3
    assert level == pytest.approx(0.95, abs=1e-3)


def test_hodges_lehmann_large_n():
    d = [((11 * i) % 17) - 6 for i in range(700)]
    est, lo, hi, _ = st.hodges_lehmann(d)
    w = np.sort(np.add.outer(np.array(d, float), np.array(d, float))[np.triu_indices(700)] / 2)
    k, _ = st.signed_rank_critical(700)
    assert est == float(np.median(w)) and (lo, hi) == (w[k - 1], w[w.size - k])
    assert lo <= est <= hi


# ---------------------------------------------------------------- McNemar, sign test, Newcombe

@pytest.mark.parametrize("b,c,p", [
    (0, 6, 2 / 64),                   # all six discordant pairs one way
    (1, 9, 2 * (1 + 10) / 1024),      # P(X <= 1), X ~ Bin(10, 1/2), doubled
    (3, 3, 1.0),                      # balanced: 2 P(X <= 3) > 1, capped
    (0, 0, 1.0),                      # no discordant pair
    (5, 0, 2 / 32),                   # n = 5 can never reach 0.05
    (1, 0, 1.0),                      # n = 1
    (2, 7, 2 * (1 + 9 + 36) / 512),
])
def test_mcnemar_exact_by_hand(b, c, p):
    assert st.mcnemar_exact(b, c) == p
    assert st.sign_test(b, c) == p


def test_mcnemar_large_n_matches_scipy_binomtest():
    scipy_stats = pytest.importorskip("scipy.stats")
    for b, c in ((40, 60), (250, 310), (1000, 1100)):
        assert st.mcnemar_exact(b, c) == pytest.approx(scipy_stats.binomtest(b, b + c, 0.5).pvalue, rel=1e-9)


def test_newcombe_paired_difference_published_example():
    # Fagerland, Lydersen & Laake, Statistical Analysis of Contingency Tables (2017), chapter 8:
    # complete response before and after consolidation therapy (Cavo et al. 2012),
    # [[59, 6], [16, 80]]: Newcombe square-and-add estimate -0.0621, 95% CI -0.1186 to -0.0046.
    diff, lo, hi = st.paired_rate_difference(59, 6, 16, 80)
    assert diff == pytest.approx(-10 / 161, rel=1e-12)
    assert round(diff, 4) == -0.0621 and round(lo, 4) == -0.1186 and round(hi, 4) == -0.0046


def test_newcombe_degenerate_tables():
    # Every pair both succeeded (n = 10): both margins are 10/10, phi = 0 (an empty margin), and
    # the half-widths are 1 - n / (n + z^2) (the Wilson lower bound at p = 1) on either side.
    half = 1 - 10 / (10 + Z * Z)
    assert st.paired_rate_difference(10, 0, 0, 0) == pytest.approx((0.0, -half, half), rel=1e-12)
    # Every pair a alone (n = 8): p_a = 1, p_b = 0; the Wilson half-widths towards the middle are both
    # half8 = 1 - 8 / (8 + z^2) = z^2 / (8 + z^2) and phi = 0 (an empty margin): [1 - sqrt(2) half8, 1].
    half8 = 1 - 8 / (8 + Z * Z)
    diff, lo, hi = st.paired_rate_difference(0, 8, 0, 0)
    assert (diff, hi) == (1.0, 1.0) and lo == pytest.approx(1 - math.sqrt(2) * half8, rel=1e-12)
    assert all(math.isnan(x) for x in st.paired_rate_difference(0, 0, 0, 0))
    # n = 1, one pair, both succeeded.
    d1, l1, h1 = st.paired_rate_difference(1, 0, 0, 0)
    assert d1 == 0.0 and l1 == pytest.approx(-(1 - 1 / (1 + Z * Z))) and h1 == pytest.approx(1 - 1 / (1 + Z * Z))


def test_newcombe_interval_contains_the_estimate_and_is_antisymmetric():
    for a, b, c, d in ((3, 9, 0, 0), (5, 2, 7, 1), (0, 1, 0, 0), (20, 4, 1, 15), (1, 3, 3, 1)):
        diff, lo, hi = st.paired_rate_difference(a, b, c, d)
        assert lo <= diff <= hi
        # Swapping the planners mirrors the interval.
        diff2, lo2, hi2 = st.paired_rate_difference(a, c, b, d)
        assert (diff2, lo2, hi2) == pytest.approx((-diff, -hi, -lo), abs=1e-12)


# ---------------------------------------------------------------- Holm

def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04; running max 0.02, 0.03,
    # 0.06, 0.06; back in input order.
    assert st.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], rel=1e-12)


def test_holm_skips_comparisons_outside_the_family_and_caps_at_one():
    assert st.holm([0.2, None, 0.5, None]) == [0.4, None, 0.5, None]
    assert st.holm([0.6, 0.7]) == [1.0, 1.0]
    assert st.holm([]) == []
    assert st.holm([0.03]) == [0.03]       # a family of one
    assert st.holm([0.01, 0.01, 0.01]) == pytest.approx([0.03, 0.03, 0.03])  # ties share the largest factor's


def test_intervals_cover_at_least_their_level_with_tied_data():
    # The closed intervals are conservative for discrete data (step counts tie): simulated coverage of
    # the true centre 0 of symmetric integer differences, 1000 samples each (Monte Carlo error about
    # 0.007), against the stated level (measured 0.97-0.999 for levels 0.95-0.97).
    rng = np.random.default_rng(3)
    for n, support in ((6, [-1, 0, 1]), (10, [-3, -1, 1, 3]), (25, [-2, -1, 0, 1, 2])):
        hl_hits = med_hits = 0
        for _ in range(1000):
            d = rng.choice(support, size=n)
            _, lo, hi, level = st.hodges_lehmann(d)
            hl_hits += lo <= 0 <= hi
            _, mlo, mhi, mlevel = st.median_interval(d)
            med_hits += mlo <= 0 <= mhi
        assert hl_hits / 1000 >= level - 0.01, (n, support, hl_hits)
        assert med_hits / 1000 >= mlevel - 0.01, (n, support, med_hits)
