"""Solutions to notebook 05's exercises."""
import numpy as np
from scipy import stats

from ha3c_teach.course.exercises import nb05 as exercises


# Exercise A.  The share of states above the threshold is the mean of the indicator (reward > threshold).  A
# percentile bootstrap draws as many states as there are, with replacement, n_boot times, and takes the 2.5th and
# 97.5th percentiles of the shares of those samples.
def bootstrap_share_ci(rewards, threshold, n_boot=2000, seed=0):
    above = (np.asarray(rewards) > threshold).astype(float)
    rng = np.random.default_rng(seed)
    shares = above[rng.integers(0, len(above), size=(n_boot, len(above)))].mean(axis=1)
    return tuple(np.percentile(shares, [2.5, 97.5]))


# Exercise B.  Keep the observed means and standard deviations (ddof=1) and let n grow: at n values per policy the
# standard error is sqrt(var_a / n + var_b / n), and the Welch-Satterthwaite degrees of freedom are recomputed for
# that n (they grow with n, so the t quantile falls towards 1.96).  The first n whose half-width is below the
# observed difference is the answer; equal means never get there.
def seeds_needed(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d, va, vb = abs(a.mean() - b.mean()), a.var(ddof=1), b.var(ddof=1)
    for n in range(2, 10_001):
        se2a, se2b = va / n, vb / n
        dof = (se2a + se2b) ** 2 / (se2a ** 2 / (n - 1) + se2b ** 2 / (n - 1)) if se2a + se2b > 0 else np.inf
        if d > stats.t.ppf(0.975, dof) * np.sqrt(se2a + se2b):
            return n
    return None


# Exercise C.  For each state: its k nearest other states in X and on the map Y (a query of k + 1 neighbours, the
# first being the state itself), the share of the first set found in the second; the mean over states.  UMAP builds
# its map from each state's 15 nearest neighbours, and keeps many more of them than PCA's plane, which keeps the two
# directions of largest spread and folds the other nine dimensions onto them.
def neighbours_kept(X, Y, k=15):
    from sklearn.neighbors import NearestNeighbors
    near = [NearestNeighbors(n_neighbors=k + 1).fit(Z).kneighbors(Z, return_distance=False)[:, 1:] for Z in (X, Y)]
    return float(np.mean([len(set(u) & set(v)) / k for u, v in zip(*near)]))


prediction_c = "umap"


def check():
    return [exercises.check_bootstrap_ci(bootstrap_share_ci), exercises.check_seeds_needed(seeds_needed),
            exercises.check_neighbours_kept(neighbours_kept, prediction_c)]


if __name__ == "__main__":
    check()
