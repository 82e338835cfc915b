"""Notebook 05's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations

import math

import numpy as np

from .common import _call, _names, _Raised, correct, graded, not_yet, unanswered, NOT_ANSWERED


def _bootstrap_share(rewards, threshold, n_boot=20000, seed=12345):
    x = (np.asarray(rewards) > threshold).astype(np.float64)
    rng = np.random.default_rng(seed)
    shares = x[rng.integers(0, len(x), (n_boot, len(x)))].mean(1)
    return np.percentile(shares, [2.5, 97.5]), x.mean(), x.std(ddof=1) / np.sqrt(len(x))


def check_bootstrap_ci(fn, rewards=None, threshold=None) -> bool:
    """Notebook 05, exercise A: fn(rewards, threshold, n_boot=2000, seed=0) = (low, high), a 95%
    bootstrap interval for the share of states whose reward is above `threshold`, resampling
    the states with replacement.  Compared, within Monte-Carlo error, with the checker's own."""
    rng = np.random.default_rng(5)
    # The last case is small and lopsided (2 of 20 states above the threshold): there the normal
    # approximation share +- 1.96 se reaches below 0, and the percentile bootstrap does not.
    cases = [(rng.gamma(2.0, 1.0, 800), 3.0), (rng.normal(0, 1, 300), 1.0), (np.r_[np.full(18, -1.0), 1.0, 2.0], 0.0)]
    if rewards is not None:
        cases.insert(0, (np.asarray(rewards), float(threshold)))
    hints = {}
    try:
        for r, thr in cases:
            out = _call(fn, r.copy(), thr, n_boot=2000, seed=0)
            try:
                lo, hi = (float(v) for v in out)
            except (TypeError, ValueError):
                return not_yet("return two numbers, (low, high)")
            (t_lo, t_hi), share, se = _bootstrap_share(r, thr)
            tol = 0.3 * se
            if abs(lo - t_lo) <= tol and abs(hi - t_hi) <= tol:
                continue
            if abs(lo - (share - 1.96 * se)) <= 0.05 * se and abs(hi - (share + 1.96 * se)) <= 0.05 * se:
                hints["normal"] = ("that is the normal approximation, share +- 1.96 standard errors, not a bootstrap",
                                   "resample the states with replacement many times and take the 2.5th and 97.5th "
                                   "percentiles of the resampled shares; on few states the two differ")
            elif hi - lo < 1e-12:
                hints["flat"] = ("your interval has no width: do your bootstrap samples differ from each other?",
                                 "each bootstrap sample draws states at random, with replacement, as many as there "
                                 "are states; the shares of the samples then spread")
            elif not lo <= share <= hi:
                hints["miss"] = ("your interval does not contain the share measured on the data",
                                 "the bootstrap resamples the states above the threshold, as the data's own share "
                                 "counts them: check the comparison's direction")
            elif hi - lo < 0.8 * (t_hi - t_lo):
                hints["narrow"] = ("too narrow for a 95% interval",
                                   "which percentiles of the bootstrap shares leave 5% outside, half at each end?")
            elif hi - lo > 1.25 * (t_hi - t_lo):
                hints["wide"] = ("too wide for a 95% interval",
                                 "check the size of each bootstrap sample and the percentiles you cut")
            else:
                hints["close"] = ("close, but not within Monte-Carlo error of a percentile bootstrap",
                                  "check the percentiles, and that each sample has as many draws as there are states")
    except _Raised as e:
        return not_yet(str(e))
    if hints:
        key, tiers = next(iter(hints.items()))
        return graded(f"bootstrap/{key}", *tiers)
    return correct(f"within Monte-Carlo error on {len(cases)} data sets")


def check_welch_ci(fn, a=None, b=None) -> bool:
    """Notebook 05, exercise B: fn(a, b) = (diff, low, high), the mean of a - b and its 95%
    Welch interval for two independent samples (per-seed values of two policies)."""
    from scipy import stats
    from ...lab.plots import difference_ci
    rng = np.random.default_rng(6)
    cases = [(rng.normal(0.1, 0.02, 3), rng.normal(0.12, 0.03, 3)), (rng.normal(5, 1, 5), rng.normal(4, 3, 8))]
    if a is not None:
        cases.insert(0, (np.asarray(a, float), np.asarray(b, float)))
    if _names(fn) & {"difference_ci", "ttest_ind"}:
        return not_yet("write the interval yourself, without plots.difference_ci or scipy's t-test")
    hints = []
    try:
        for x, y in cases:
            out = _call(fn, x.copy(), y.copy())
            try:
                d, lo, hi = (float(v) for v in out)
            except (TypeError, ValueError):
                return not_yet("return three numbers, (difference, low, high)")
            t_d, t_lo, t_hi = difference_ci(x, y)
            if all(math.isclose(u, v, rel_tol=1e-6, abs_tol=1e-9) for u, v in ((d, t_d), (lo, t_lo), (hi, t_hi))):
                continue
            if not math.isclose(d, t_d, rel_tol=1e-6, abs_tol=1e-9):
                hints.append(("sign", "check the difference itself first: which mean comes first?",
                              "the difference is the first sample's mean minus the second's"))
                break
            half, t_half = (hi - lo) / 2, (t_hi - t_lo) / 2
            se = math.sqrt(x.var(ddof=1) / len(x) + y.var(ddof=1) / len(y))
            se0 = math.sqrt(x.var() / len(x) + y.var() / len(y))
            if math.isclose(half, 1.959964 * se, rel_tol=1e-3):
                hints.append(("normal", "with a handful of seeds the normal quantile is too small",
                              "use Student's t quantile, with the degrees of freedom of Welch's interval"))
            elif math.isclose(half, stats.t.ppf(0.975, len(x) + len(y) - 2) * se, rel_tol=1e-4):
                hints.append(("pooled_dof", "those degrees of freedom are the pooled t-test's, which assumes equal "
                              "variances", "Welch's degrees of freedom are computed from the two samples' "
                              "variances and sizes (the Welch-Satterthwaite formula above the exercise)"))
            elif math.isclose(half / se0, t_half / se, rel_tol=1e-4):
                hints.append(("ddof", "check how you estimate each variance",
                              "an unbiased sample variance divides by one less than the number of values"))
            else:
                hints.append(("other", "check the standard error of the difference and the quantile",
                              "the standard error combines var/n of both samples; the quantile is t's 97.5th "
                              "percentile at Welch's degrees of freedom"))
            break
    except _Raised as e:
        return not_yet(str(e))
    if hints:
        key, *tiers = hints[0]
        return graded(f"welch/{key}", *tiers)
    return correct(f"equal to Welch's interval on {len(cases)} pairs of samples")


# Exercise C: why one joint map and not two separate ones.
JOINT_MAP_STATEMENTS = {
    "A": "Two separate UMAP fits would put the same state at different places, so the two panels could not be "
         "compared point by point; one fit on the union gives both policies' states the same coordinates.",
    "B": "Separate fits would be fine if each used the same random_state: the seed fixes the layout.",
    "C": "A joint fit is needed because UMAP keeps global distances, and those must be measured across both sets.",
    "D": "A joint fit is only faster; the two separate maps would show the same picture.",
}


def check_joint_map(answer) -> bool:
    """Notebook 05, exercise C: the letter of the true statement of JOINT_MAP_STATEMENTS."""
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    letter = str(answer).strip().upper()
    if letter not in JOINT_MAP_STATEMENTS:
        return not_yet(f"answer with one letter of {sorted(JOINT_MAP_STATEMENTS)}")
    if letter == "A":
        return correct("one fit, one set of coordinates")
    tips = {"B": ("a seed fixes the random start; does it fix what the fit is given?",
                  "each fit places the points it is given relative to each other; two fits given different states "
                  "build two unrelated layouts, whatever their seeds"),
            "C": ("reread what UMAP keeps and what it does not (the top of this notebook)",
                  "UMAP keeps neighbourhoods, not global distances; the reason for one fit is elsewhere"),
            "D": ("would a state sit at the same place in two separate maps?",
                  "each fit chooses its own coordinates: the same state can land anywhere in the other map")}
    return graded(f"joint_map/{letter}", *tips[letter])


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_bootstrap_ci, check_welch_ci, check_joint_map,)
