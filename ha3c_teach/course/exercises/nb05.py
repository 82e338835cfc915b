"""Notebook 05's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations

import math

import numpy as np

from .common import _as_int, _call, _invoke, _names, _Raised, correct, graded, not_yet, unanswered, NOT_ANSWERED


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


SEEDS_CAP = 10_000


def seeds_needed_truth(a, b, quantile: str = "welch", ddof: int = 1, cap: int = SEEDS_CAP):
    """The smallest n >= 2 at which two samples of n values each, with the means and standard deviations of a and
    b, would give a 95% interval of the difference that excludes 0; None when no n up to cap does.  quantile:
    "welch" (Student's t at the Welch-Satterthwaite degrees of freedom), "normal" (1.96), "pooled" (t at 2n - 2)
    or "n-1" (t at n - 1): the last three are the typical mistakes the checker recognises."""
    from scipy import stats
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = abs(a.mean() - b.mean())
    va, vb = a.var(ddof=ddof), b.var(ddof=ddof)
    n = np.arange(2, cap + 1)
    se = np.sqrt((va + vb) / n)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = (va / n + vb / n) ** 2 / ((va / n) ** 2 / (n - 1) + (vb / n) ** 2 / (n - 1))
    q = {"welch": lambda: stats.t.ppf(0.975, np.nan_to_num(nu, nan=1e9)), "normal": lambda: np.full(len(n), 1.959964),
         "pooled": lambda: stats.t.ppf(0.975, 2 * n - 2), "n-1": lambda: stats.t.ppf(0.975, n - 1)}[quantile]()
    ok = np.nonzero(d > q * se)[0]
    return int(n[ok[0]]) if len(ok) else None


def check_seeds_needed(fn, a=None, b=None) -> bool:
    """Notebook 05, exercise B: fn(a, b) = the smallest number of seeds per policy, n >= 2, at which two samples of
    n values with the means and standard deviations of a and b give a 95% Welch interval of the difference that
    excludes 0 (None if no n up to SEEDS_CAP does).  Compared with seeds_needed_truth on the notebook's shares and
    on made-up samples."""
    rng = np.random.default_rng(8)
    cases = [(rng.normal(0.10, 0.02, 3), rng.normal(0.12, 0.03, 3)), (rng.normal(5, 1, 5), rng.normal(4, 3, 8)),
             (np.array([1.0, 1.2, 0.9]), np.array([3.0, 3.5, 2.8])),            # already clear at n = 2 or 3
             (np.array([0.3, 0.5, 0.4]), np.array([0.5, 0.3, 0.4]))]             # equal means: no n will do
    if a is not None:
        cases.insert(0, (np.asarray(a, float), np.asarray(b, float)))
    if _names(fn) & {"difference_ci", "ttest_ind", "seeds_needed_truth"}:
        return not_yet("count it yourself, without plots.difference_ci, scipy's t-test or the checker's function")
    def call(x, y):                              # None is an answer here (no n will do): only ... is unanswered
        out = _invoke(fn, x.copy(), y.copy())
        if out is Ellipsis:
            raise _Raised(NOT_ANSWERED)
        return out
    try:
        got = [call(x, y) for x, y in cases]
    except _Raised as e:
        return not_yet(str(e))
    if all(g is None for g in got):
        return not_yet("your function returns None for every case: return the number of seeds where one exists")
    if any(g is not None and _as_int(g) is None for g in got):
        return not_yet("return a whole number of seeds (or None when no number up to 10,000 would do)")
    got = [None if g is None else _as_int(g) for g in got]
    truth = [seeds_needed_truth(x, y) for x, y in cases]
    if got == truth:
        detail = f"n = {truth[0]} seeds per policy for the shares above" if a is not None else f"{len(cases)} cases"
        if a is not None and truth[0] is not None:
            detail += f"; the normal quantile would have said {seeds_needed_truth(*cases[0], quantile='normal')}"
        return correct(detail)
    if truth[-1] is None and got[-1] is not None:
        return graded("seeds/equal_means", "one case has two equal means: what should your function return there?",
                      "with no difference at all, no number of seeds makes the interval exclude 0")
    alts = {"normal": ("with few seeds the normal quantile 1.96 is too small, so you stop too early",
                       "use Student's t quantile at Welch's degrees of freedom, computed for each n you try"),
            "pooled": ("those degrees of freedom are the pooled test's, which assumes equal variances",
                       "Welch's degrees of freedom come from the two variances divided by n (the formula above)"),
            "n-1": ("the degrees of freedom of one sample are not Welch's for the difference",
                    "Welch's degrees of freedom come from both variances and both sizes (the formula above)")}
    for q, tiers in alts.items():
        if got == [seeds_needed_truth(x, y, quantile=q) for x, y in cases]:
            return graded(f"seeds/{q}", *tiers)
    if got == [seeds_needed_truth(x, y, ddof=0) for x, y in cases]:
        return graded("seeds/ddof", "check how you estimate each variance",
                      "an unbiased sample variance divides by one less than the number of values")
    if all(g is not None and t is not None and g == 2 * t for g, t in zip(got, truth) if t is not None):
        return graded("seeds/total", "count the seeds of one policy, not of both",
                      "n is the size of each of the two samples")
    if all(g is not None and t is not None and g == t - 1 for g, t in zip(got, truth) if t is not None):
        return graded("seeds/off_by_one", "off by one: the answer is the first n whose interval excludes 0",
                      "check the interval at the n you return, and at the one before it")
    return graded("seeds/other", "for each n from 2 up, build the interval that n values per policy would give, "
                  "keeping the observed means and standard deviations",
                  "the standard error at n is sqrt(var_a / n + var_b / n); the quantile is t's at Welch's degrees "
                  "of freedom for that n; stop at the first n where the half-width is below the difference")


# Exercise C: what a map keeps of each state's neighbourhood.
NEIGHBOURS_K = 15


def neighbours_kept_truth(X, Y, k: int = NEIGHBOURS_K, with_self: bool = False) -> float:
    """The mean, over the points, of the share of each point's k nearest neighbours in X (Euclidean, the point
    itself left out) that are also among its k nearest neighbours in Y.  with_self=True counts each point among its
    own neighbours, k + 1 of them (a mistake the checker recognises)."""
    from sklearn.neighbors import NearestNeighbors
    def knn(Z):                                  # (n, k + 1): each point itself first, then its k nearest others
        near = NearestNeighbors(n_neighbors=k + 1).fit(Z).kneighbors(Z, return_distance=False)
        return near if with_self else near[:, 1:]
    nx, ny = knn(np.asarray(X, float)), knn(np.asarray(Y, float))
    return float(np.mean([len(set(u) & set(v)) / len(u) for u, v in zip(nx, ny)]))


def pca_map(X) -> np.ndarray:
    """The best linear map of X to 2-D: its first two principal components.  (n, 2)."""
    X = np.asarray(X, float) - np.asarray(X, float).mean(0)
    return X @ np.linalg.svd(X, full_matrices=False)[2][:2].T


def check_neighbours_kept(fn, prediction, X=None, Y=None) -> bool:
    """Notebook 05, exercise C: fn(X, Y, k=15) = neighbours_kept_truth(X, Y, k), and prediction = "umap" or "pca":
    which 2-D map of the states X keeps the larger share, the UMAP map Y or PCA's first two components?"""
    if unanswered(prediction):
        return not_yet(NOT_ANSWERED)
    pred = str(prediction).strip().lower()
    if pred not in ("umap", "pca"):
        return not_yet('prediction is "umap" or "pca"')
    if _names(fn) & {"neighbours_kept_truth"}:
        return not_yet("write the measure yourself, without the checker's function")
    rng = np.random.default_rng(9)
    line = rng.normal(size=(300, 1)) * np.array([[3.0, 1.0, 0.5]]) + rng.normal(scale=0.05, size=(300, 3))
    cases = [(line, line[:, :2], 5), (rng.normal(size=(200, 4)), rng.normal(size=(200, 2)), 10)]
    if X is not None:
        cases.insert(0, (np.asarray(X, float), np.asarray(Y, float), NEIGHBOURS_K))
    try:
        got = [_call(fn, x.copy(), y.copy(), k=k) for x, y, k in cases]
        got = [float(g) for g in got]
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("return one number, the mean share (between 0 and 1)")
    truth = [neighbours_kept_truth(x, y, k) for x, y, k in cases]
    if not all(abs(g - t) <= 2e-3 for g, t in zip(got, truth)):
        with_self = [neighbours_kept_truth(x, y, k, with_self=True) for x, y, k in cases[-2:]]
        if all(abs(g - t) <= 2e-3 for g, t in zip(got[-2:], with_self)):
            return graded("neighbours/self", "check whether each point counts as its own neighbour",
                          "a point is always its own nearest neighbour, in X and in Y alike: leave it out")
        if any(g > 1 or g < 0 for g in got):
            return graded("neighbours/range", "a share lies between 0 and 1: divide by the number of neighbours",
                          "for each point, count the common neighbours and divide by k; then average over points")
        return graded("neighbours/other", "try a tiny case by hand: 5 points on a line, kept in order by the map, "
                      "must give 1", "for each point: the indices of its k nearest others in X, the same in Y, "
                      "the size of their intersection over k; then the mean over all points")
    if X is None:
        return correct(f"{len(cases)} made-up cases")
    umap_kept, pca_kept = truth[0], neighbours_kept_truth(cases[0][0], pca_map(cases[0][0]), NEIGHBOURS_K)
    measured = "umap" if umap_kept > pca_kept else "pca"
    where = f"UMAP keeps {umap_kept:.0%} of each state's {NEIGHBOURS_K} nearest neighbours, PCA {pca_kept:.0%}"
    if pred == measured:
        return correct(f"{where}; your function agrees with the checker's")
    return graded("neighbours/prediction", f"your function is right, but the measurement disagrees with your "
                  f"prediction: {where}", f"{where}: a linear map keeps the directions of largest spread; UMAP is "
                  "built from each state's nearest neighbours")


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_bootstrap_ci, check_seeds_needed, check_neighbours_kept,)
