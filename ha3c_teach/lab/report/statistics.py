"""The intervals and scores over seeds: every confidence interval of the package is computed here.

Student's t interval of a mean over seeds (`mean_ci`, `t_interval`), Welch's interval of a
difference of means (`difference_ci`), the normalised score of a hidden-state task with
Fieller's interval (`normalised_score`, docs/decisions.md D39), and, from rliable (Agarwal et
al., 2021, "Deep RL at the Edge of the Statistical Precipice"), the IQM / mean with stratified
bootstrap intervals (`interval_estimates`), the probability of improvement P(X > Y)
(`probability_of_improvement`) and performance profiles (`performance_profiles`).
`bootstrap_coverage` measures how far a percentile bootstrap falls short of its level at few
seeds, the reason the course reads t and Welch intervals over seeds (D30).

rliable is the optional extra `stats` (``pip install 'ha3c_teach[stats]'``).
"""
from __future__ import annotations

import numpy as np

DEFAULT_REPS = 2000


# ------------------------------------------------- Student-t and Welch intervals
def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Mean over axis 0 and the half-width of its Student-t confidence interval."""
    from scipy import stats
    x = np.asarray(x, float)
    n = x.shape[0]
    mean = x.mean(0)
    if n < 2:
        return mean, np.zeros_like(mean)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * x.std(0, ddof=1) / np.sqrt(n)
    return mean, half


SMALL_N = 10          # below this many seeds a percentile bootstrap interval covers less than its level


def bootstrap_coverage(n: int, level: float = 0.95, sims: int = 2000, reps: int = 1000, seed: int = 0) -> float:
    """How often a percentile-bootstrap interval of the mean of n normal scores holds the true mean
    (simulated).  Its nominal level is `level`; with few seeds it is well below (the resamples of n
    values cannot spread as far as the sampling distribution does), which is why the course's
    intervals over seeds are Student's t (`mean_ci`) and Welch's (`difference_ci`)."""
    rng = np.random.default_rng(seed)
    hits = 0
    for start in range(0, sims, 100):                                       # in chunks: (100, reps, n) at a time
        x = rng.normal(size=(min(100, sims - start), n))                    # (c, n): samples whose true mean is 0
        idx = rng.integers(0, n, (x.shape[0], reps, n))                     # (c, reps, n) resample indices
        means = x[np.arange(x.shape[0])[:, None, None], idx].mean(2)        # (c, reps) resampled means
        lo, hi = np.percentile(means, [50 - level * 50, 50 + level * 50], axis=1)
        hits += int(((lo <= 0) & (0 <= hi)).sum())
    return hits / sims


def difference_ci(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean of a - b and its Welch confidence interval (independent seeds): (diff, low, high)."""
    from scipy import stats
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:                        # one seed has no spread: no interval, and no warning
        return float(a.mean() - b.mean()), float("nan"), float("nan")
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = stats.t.ppf(0.5 + level / 2, dof) * np.sqrt(va + vb)
    diff = a.mean() - b.mean()
    return float(diff), float(diff - half), float(diff + half)


def normalised_score(agent, memoryless, full, level: float = 0.95) -> dict:
    """The POMDP literature's normalised score (Char & Schneider, 2023, GPIDE), in percent:

        100 * (mean(agent) - mean(memoryless)) / (mean(full) - mean(memoryless))

    0 is the memoryless agent on the hidden-state task, 100 the agent given the full state.  Its interval
    is Fieller's for a ratio of two differences of independent means (the memoryless mean is in both,
    hence their covariance): every theta with (a - theta b)^2 <= t^2 Var(a - theta b), a and b the two
    differences, t Student's with Welch-Satterthwaite degrees of freedom for a - theta_hat b.  It keeps
    its level at 5 seeds, where a delta-method interval is too narrow.  When the denominator is not
    clearly away from 0 (the full-state run does not beat the memoryless one beyond its noise) the set
    is unbounded: "bounded" is False and low, high are nan (docs/decisions.md D39).  Where a - theta_hat b
    has no estimated variance (agent and full state, or agent and memoryless, scored the same on every
    seed), the degrees of freedom are their limit as theta -> theta_hat, those of the one group with
    spread; with one seed in a group, the point and no interval, "method" says so (D43)."""
    from scipy import stats
    groups = [np.asarray(x, float) for x in (agent, memoryless, full)]
    n = [len(x) for x in groups]                                 # (agent, memoryless, full)
    mA, mM, mF = [x.mean() for x in groups]
    a, b = mA - mM, mF - mM
    if min(n) < 2:                              # one seed has no spread: the point, and no interval (as mean_t's)
        return {"point": 100 * float(a / b) if b else float("nan"), "low": float("nan"), "high": float("nan"),
                "bounded": False, "dof": float("nan"), "n": n, "method": "no interval: 1 seed"}
    vA, vM, vF = [x.var(ddof=1) / len(x) for x in groups]
    if b == 0:
        point, dof = float("nan"), min(n) - 1
    elif vA + vM + vF == 0:                     # every seed of each group scored the same: no spread, no interval
        point = 100 * float(a / b)
        return {"point": point, "low": point, "high": point, "bounded": True, "dof": float("inf"), "n": n,
                "method": "no spread over seeds"}
    else:                                       # Welch-Satterthwaite for a - point*b = mA - point*mF - (1-point)*mM
        point = a / b
        terms = [vA, point**2 * vF, (1 - point) ** 2 * vM]
        if sum(terms) > 0:
            dof = sum(terms) ** 2 / sum(t**2 / (k - 1) for t, k in zip(terms, (n[0], n[2], n[1])))
        else:                                   # 0/0: one group alone has spread (point 1: memoryless, 0: full);
            dof = next(k - 1 for v, k in zip((vM, vF), (n[1], n[2])) if v > 0)    # the limit as theta -> point
    t2 = stats.t.ppf(0.5 + level / 2, dof) ** 2
    # (a - theta b)^2 <= t2 (Va - 2 theta Cab + theta^2 Vb):  A theta^2 - 2 B theta + C <= 0
    A, B, C = b**2 - t2 * (vF + vM), a * b - t2 * vM, a**2 - t2 * (vA + vM)
    out = {"point": 100 * float(point), "low": float("nan"), "high": float("nan"), "bounded": False,
           "dof": float(dof), "n": n, "method": "Fieller (Welch-Satterthwaite df)"}
    if A > 0:                                   # the denominator is away from 0 at this level: a bounded interval
        root = np.sqrt(max(B**2 - A * C, 0.0))
        out.update(low=100 * float((B - root) / A), high=100 * float((B + root) / A), bounded=True)
    return out


# --------------------------------------------------------------- rliable
def _rliable():
    import warnings
    try:
        from rliable import library, metrics
    except ImportError as e:
        raise RuntimeError(f"the statistics need rliable ({e}): pip install 'ha3c_teach[stats]'") from None
    # rliable hands arch a RandomState, which arch 7 still takes (with a FutureWarning).
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    return library, metrics


class _seeded:
    """rliable's stratified resampling draws its indices from NumPy's global generator (its
    random_state reaches arch only), so each estimate seeds that generator and restores it."""

    def __init__(self, seed: int):
        self.seed = seed

    def __enter__(self):
        self.state = np.random.get_state()
        np.random.seed(self.seed)
        return np.random.RandomState(self.seed)

    def __exit__(self, *exc):
        np.random.set_state(self.state)


def _matrix(x) -> np.ndarray:
    """Scores as rliable's (runs, tasks) matrix: a 1-D array is one task."""
    x = np.asarray(x, dtype=float)
    return x.reshape(-1, 1) if x.ndim == 1 else x


def interval_estimates(scores: dict, metrics=("iqm", "mean"), reps: int = DEFAULT_REPS, level: float = 0.95,
                       seed: int = 0) -> dict:
    """{name: {metric: {"point", "low", "high"}}} for each name's scores (1-D: runs of one
    task; 2-D: runs x tasks), with rliable's stratified bootstrap (percentile) CIs.  All
    metrics of one name share the bootstrap resamples; `seed` makes the CIs repeatable."""
    library, m = _rliable()
    funcs = {"iqm": m.aggregate_iqm, "mean": m.aggregate_mean, "median": m.aggregate_median}
    unknown = [k for k in metrics if k not in funcs]
    if unknown:
        raise ValueError(f"unknown metric {unknown[0]!r}; choose from {', '.join(funcs)}")
    chosen = [funcs[k] for k in metrics]
    out = {}
    for name, x in scores.items():
        with _seeded(seed) as rs:
            point, ci = library.get_interval_estimates({name: _matrix(x)}, lambda s: np.array([f(s) for f in chosen]),
                                                       reps=reps, confidence_interval_size=level, random_state=rs)
        out[name] = {k: {"point": float(point[name][i]), "low": float(ci[name][0, i]), "high": float(ci[name][1, i])}
                     for i, k in enumerate(metrics)}
    return out


def probability_of_improvement(x, y, reps: int = DEFAULT_REPS, level: float = 0.95, seed: int = 0) -> dict:
    """P(X > Y): the probability that a run of X scores above a run of Y (Mann-Whitney U
    over runs, averaged over tasks), with rliable's stratified bootstrap CI."""
    library, m = _rliable()
    x, y = _matrix(x), _matrix(y)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x has {x.shape[1]} tasks and y {y.shape[1]}: compare the same tasks")
    with _seeded(seed) as rs:
        point, ci = library.get_interval_estimates({"p": (x, y)},
                                                   lambda a, b: np.array([m.probability_of_improvement(a, b)]),
                                                   reps=reps, confidence_interval_size=level, random_state=rs)
    return {"point": float(point["p"][0]), "low": float(ci["p"][0, 0]), "high": float(ci["p"][1, 0])}


def performance_profiles(scores: dict, taus=None, reps: int = DEFAULT_REPS, level: float = 0.95, seed: int = 0) -> dict:
    """{"taus": [...], "profiles": {name: fraction of runs > tau}, "low": {...}, "high": {...}}
    (rliable's score distributions with stratified bootstrap CIs)."""
    library, _ = _rliable()
    mats = {k: _matrix(v) for k, v in scores.items()}
    if taus is None:
        allv = np.concatenate([v.ravel() for v in mats.values()])
        taus = np.linspace(allv.min(), allv.max(), 41)
    taus = np.asarray(taus, dtype=float)
    out = {"taus": taus.tolist(), "profiles": {}, "low": {}, "high": {}}
    for name, x in mats.items():
        with _seeded(seed) as rs:
            point, ci = library.get_interval_estimates({name: x}, lambda s: library.score_distributions(s, taus),
                                                       reps=reps, confidence_interval_size=level, random_state=rs)
        out["profiles"][name] = point[name].tolist()
        out["low"][name], out["high"][name] = ci[name][0].tolist(), ci[name][1].tolist()
    return out


def t_interval(x, level: float) -> dict:
    """The mean over seeds with its Student-t interval (n - 1 degrees of freedom), as a dict."""
    x = np.asarray(x, float)
    m, half = mean_ci(x, level)
    if len(x) < 2:                                       # one seed has no spread: no interval, not a zero-width one
        half = float("nan")
    return {"point": float(m), "low": float(m - half), "high": float(m + half), "method": "Student t"}
