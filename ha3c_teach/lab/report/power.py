"""What a comparison of two agents over few seeds can detect: the power of Welch's t-test.

Two agents A and B, n_a and n_b seeds, each seed's score normal with standard deviation sd_a or sd_b. Welch's
test of "no difference" at level alpha rejects when

    |mean_a - mean_b| / se_hat > t_{1-alpha/2, df_hat},    se_hat^2 = s_a^2 / n_a + s_b^2 / n_b,

with df_hat the Welch-Satterthwaite degrees of freedom of the *sample* variances s_a^2, s_b^2.  Its power at a true
difference d is the chance that it rejects.  At 3 seeds the textbook formula (a noncentral t with the degrees of
freedom of the true variances) overstates that chance (0.80 claimed, 0.74 true, for sd 106 and 60), because df_hat
and se_hat vary from sample to sample as much as the means do.  So the power here is computed by simulating the test
as it is applied:

    mean_a - mean_b = d + c_i,     c_i = sd_a * mean(z_a) - sd_b * mean(z_b)     (z: standard normal draws)
    reject_i(d)     = |d + c_i| > q_i,    q_i = t_{1-alpha/2, df_hat_i} * se_hat_i

where c_i, se_hat_i and df_hat_i do not depend on d.  One set of draws (seeded) serves every d, so power(d) is
monotone in d and the smallest detectable difference is found exactly on that sample.  The Monte Carlo error of a
power p from `sims` draws is sqrt(p (1 - p) / sims): 0.0009 at p = 0.8 and the default 200,000.
"""
from __future__ import annotations

import numpy as np
from scipy import stats


def _draws(sd_a: float, sd_b: float, n_a: int, n_b: int, alpha: float, sims: int, seed: int):
    """The d-free parts of `sims` simulated Welch tests: c_i (the mean difference less d) and q_i (its cut-off)."""
    if min(n_a, n_b) < 2:
        raise ValueError(f"Welch's test needs at least 2 seeds per agent (got {n_a} and {n_b})")
    if sd_a < 0 or sd_b < 0 or sd_a + sd_b == 0:
        raise ValueError(f"standard deviations must be >= 0 and not both 0 (got {sd_a} and {sd_b})")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1) (got {alpha})")
    rng = np.random.default_rng(seed)
    za, zb = rng.standard_normal((sims, n_a)), rng.standard_normal((sims, n_b))
    c = sd_a * za.mean(1) - sd_b * zb.mean(1)
    va = (sd_a ** 2) * za.var(1, ddof=1) / n_a                     # s_a^2 / n_a, per simulated experiment
    vb = (sd_b ** 2) * zb.var(1, ddof=1) / n_b
    se = np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / (n_a - 1) + vb ** 2 / (n_b - 1))   # one sd 0: the other's n - 1
    return c, stats.t.ppf(1 - alpha / 2, df) * se


def welch_power(diff: float, sd_a: float, sd_b: float, n_a: int, n_b: int, alpha: float = 0.05,
                sims: int = 200_000, seed: int = 0) -> float:
    """The chance that Welch's test at level alpha finds a true difference `diff` between the agents' means."""
    c, q = _draws(sd_a, sd_b, n_a, n_b, alpha, sims, seed)
    return float(np.mean(np.abs(diff + c) > q))


def detectable_difference(sd_a: float, sd_b: float, n_a: int, n_b: int, power: float = 0.8, alpha: float = 0.05,
                          sims: int = 200_000, seed: int = 0) -> float:
    """The smallest true difference that Welch's test at level alpha finds with probability `power`."""
    if not 0 < power < 1:
        raise ValueError(f"power must be in (0, 1) (got {power})")
    c, q = _draws(sd_a, sd_b, n_a, n_b, alpha, sims, seed)
    lo, hi = 0.0, float(np.max(q + np.abs(c)))                     # at hi every simulated test rejects
    for _ in range(60):                                             # bisection: power(d) is monotone on these draws
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if np.mean(np.abs(mid + c) > q) < power else (lo, mid)
    return hi


def seeds_needed(diff: float, sd_a: float, sd_b: float, power: float = 0.8, alpha: float = 0.05,
                 max_seeds: int = 200, sims: int = 200_000, seed: int = 0) -> int | None:
    """The fewest seeds per agent (the same for both) at which Welch's test finds `diff` with probability `power`;
    None when even `max_seeds` are not enough."""
    if diff <= 0:
        raise ValueError(f"the difference to detect must be > 0 (got {diff})")
    for n in range(2, max_seeds + 1):
        if welch_power(diff, sd_a, sd_b, n, n, alpha, sims, seed) >= power:
            return n
    return None


def expected_interval_half_width(sd_a: float, sd_b: float, n_a: int, n_b: int, alpha: float = 0.05) -> float:
    """The half-width of the 1 - alpha Welch interval of the difference when the sample sds come out exactly as
    sd_a and sd_b: a difference larger than this is 'shown' by such a sample (about half the time, not 80 %)."""
    va, vb = sd_a ** 2 / n_a, sd_b ** 2 / n_b
    df = (va + vb) ** 2 / (va ** 2 / (n_a - 1) + vb ** 2 / (n_b - 1))
    return float(stats.t.ppf(1 - alpha / 2, df) * np.sqrt(va + vb))


MAX_SEEDS = 30          # `what_seeds_detect` looks no further for the seeds a gap needs (None: more than this)


def what_seeds_detect(x, y, alpha: float = 0.05, paper_gap: float | None = None, power: float = 0.8) -> dict:
    """What a comparison of the scores x and y (one per seed) can detect, at their own sample spreads: the smallest
    true difference of means that Welch's test at level alpha finds with probability `power` at these numbers of
    seeds ("difference"), and the seeds per agent that `paper_gap` (another source's difference) would need at
    these spreads (None: more than MAX_SEEDS).  One seed, or no spread in either group: nothing to simulate."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    sx, sy = (float(v.std(ddof=1)) if len(v) > 1 else float("nan") for v in (x, y))
    out = {"power": power, "alpha": alpha, "sd": [sx, sy], "n": [len(x), len(y)], "difference": None,
           "paper_gap": None, "paper_gap_seeds_needed": None, "max_seeds": MAX_SEEDS}
    if min(len(x), len(y)) < 2 or sx + sy == 0:
        return out
    out["difference"] = detectable_difference(sx, sy, len(x), len(y), power=power, alpha=alpha)
    if paper_gap:
        out["paper_gap"] = float(paper_gap)
        out["paper_gap_seeds_needed"] = seeds_needed(abs(paper_gap), sx, sy, power=power, alpha=alpha,
                                                     max_seeds=MAX_SEEDS)
    return out
