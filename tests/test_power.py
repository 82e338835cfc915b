"""Welch's power by simulation (lab/report/power.py), against scipy's Welch test run on fresh samples and against the
noncentral-t formula where that formula holds (many seeds)."""
import numpy as np
import pytest
from scipy import stats

from ha3c_teach.lab.report import power

SD_HA3C, SD_TD7 = 106.0, 60.0           # paper Table 1, Hopper at 300K: the spreads over seeds


def rejection_rate(diff, sd_a, sd_b, n, sims=20_000, seed=123):
    """Welch's test as scipy runs it, on `sims` fresh experiments with a true difference `diff`."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(diff, sd_a, (sims, n)), rng.normal(0.0, sd_b, (sims, n))
    return float(np.mean(stats.ttest_ind(a, b, axis=1, equal_var=False).pvalue < 0.05))


def noncentral_t_power(diff, sd_a, sd_b, n):
    """The textbook formula: a noncentral t with the degrees of freedom of the true variances."""
    va, vb = sd_a ** 2 / n, sd_b ** 2 / n
    df = (va + vb) ** 2 / (va ** 2 / (n - 1) + vb ** 2 / (n - 1))
    tc, nc = stats.t.ppf(0.975, df), diff / np.sqrt(va + vb)
    return stats.nct.sf(tc, df, nc) + stats.nct.cdf(-tc, df, nc)


def test_the_detectable_difference_at_three_seeds_is_found_80_percent_of_the_time_by_scipys_welch_test():
    d = power.detectable_difference(SD_HA3C, SD_TD7, 3, 3)
    assert rejection_rate(d, SD_HA3C, SD_TD7, 3) == pytest.approx(0.80, abs=0.012)     # 4 standard errors


def test_the_noncentral_t_formula_overstates_power_at_three_seeds_and_agrees_at_thirty():
    d3 = power.detectable_difference(SD_HA3C, SD_TD7, 3, 3)
    assert noncentral_t_power(d3, SD_HA3C, SD_TD7, 3) > 0.84                   # what the formula would claim
    d30 = 60.0
    assert power.welch_power(d30, SD_HA3C, SD_TD7, 30, 30) == pytest.approx(
        noncentral_t_power(d30, SD_HA3C, SD_TD7, 30), abs=0.01)


def test_seeds_needed_is_the_first_count_with_enough_power():
    n = power.seeds_needed(150.0, SD_HA3C, SD_TD7)
    assert power.welch_power(150.0, SD_HA3C, SD_TD7, n, n) >= 0.8 > power.welch_power(150.0, SD_HA3C, SD_TD7, n - 1, n - 1)
    assert rejection_rate(150.0, SD_HA3C, SD_TD7, n) >= 0.8 - 0.012
    assert power.seeds_needed(1.0, SD_HA3C, SD_TD7, max_seeds=5) is None


def test_power_rises_with_the_difference_and_is_the_tests_size_at_none():
    p = [power.welch_power(d, SD_HA3C, SD_TD7, 3, 3) for d in (0, 100, 200, 400)]
    assert p == sorted(p) and 0.03 < p[0] < 0.05 and p[-1] > 0.9      # at 3 seeds Welch's test is conservative
    assert rejection_rate(0.0, SD_HA3C, SD_TD7, 3) == pytest.approx(p[0], abs=0.01)


def test_the_expected_half_width_is_scipys_interval_for_a_sample_with_those_spreads():
    a = np.array([1000.0 - SD_HA3C, 1000.0, 1000.0 + SD_HA3C])     # sd exactly 106
    b = np.array([700.0 - SD_TD7, 700.0, 700.0 + SD_TD7])
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert power.expected_interval_half_width(SD_HA3C, SD_TD7, 3, 3) == pytest.approx((ci.high - ci.low) / 2, rel=1e-9)


@pytest.mark.parametrize("call, match", [
    (lambda: power.welch_power(10, 1, 1, 1, 3), "at least 2 seeds"),
    (lambda: power.welch_power(10, 0, 0, 3, 3), "not both 0"),
    (lambda: power.detectable_difference(1, 1, 3, 3, power=1.5), "power must be in"),
    (lambda: power.seeds_needed(-5, 1, 1), "must be > 0"),
])
def test_bad_inputs_are_one_line(call, match):
    with pytest.raises(ValueError, match=match):
        call()
