"""Where each policy goes: visited states, one joint UMAP, and the paper's Fig. 5 / 19 picture.

The paper collects the states visited by HA3C and by No-Aug during learning, maps
them *together* into 2-D with UMAP, colours each state by the reward of reaching
it, and adds a histogram of those rewards.  Fitting one UMAP on the union matters:
two separate fits would give two unrelated coordinate systems.

UMAP keeps neighbourhoods: states that are close in the 11-D (Hopper) state space
stay close on the map.  It does not keep global distances or densities: the size
of a cluster and the gap between two clusters carry little meaning.

Choices (umap-learn 0.6): `compatibility_layout=True` keeps the 0.5.x pipeline
(and silences its warning); `random_state` makes the map reproducible but forces
UMAP onto one thread -- for a few thousand points that costs seconds, and we
prefer a picture that is the same on every run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def load_visited(run_dir: str | Path, n: int | None = None, seed: int = 0) -> dict:
    """{"states": (n, d), "rewards": (n,)} from a run folder's visited_states.npz,
    subsampled to n points if given."""
    path = Path(run_dir) / "visited_states.npz"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: train with --save-states N to record visited states")
    d = np.load(path)
    states, rewards = d["states"], d["rewards"]
    if n is not None and n < len(states):
        idx = np.sort(np.random.default_rng(seed).choice(len(states), n, replace=False))
        states, rewards = states[idx], rewards[idx]
    return {"states": states, "rewards": rewards}


def rollout_states(agent, env_id: str, episodes: int = 5, seed: int = 0, use_checkpoint: bool = True) -> dict:
    """States reached by a (saved) policy without exploration noise, with the rewards of reaching them
    (use_checkpoint: the checkpoint policy where the agent keeps one, as evaluation does)."""
    from ..envs import ActionScaler, make_env
    from ..history import RollingWindow
    from ..rollout import run_episode
    env = make_env(env_id)
    scaler = ActionScaler(env.action_space)
    window = RollingWindow(agent.cfg.window, env.observation_space.shape[0])
    eps = [run_episode(agent, env, window, scaler, use_checkpoint=None if use_checkpoint else False,
                       seed=seed + e, record=True) for e in range(episodes)]
    return {"states": np.concatenate([e["states"] for e in eps]), "rewards": np.concatenate([e["rewards"] for e in eps])}


def joint_umap(sets: dict, n_neighbors: int = 15, min_dist: float = 0.1, random_state: int | None = 0) -> dict:
    """Fit ONE UMAP on the union of all sets (standardised together) and split the
    embedding back: {name: (n_i, 2)}.  sets: {name: {"states": (n_i, d), ...}}."""
    import umap
    names = list(sets)
    X = np.concatenate([sets[n]["states"] for n in names]).astype(np.float32)
    X = (X - X.mean(0)) / (X.std(0) + 1e-8)
    reducer = umap.UMAP(n_components=2, n_neighbors=n_neighbors, min_dist=min_dist, random_state=random_state,
                        n_jobs=1 if random_state is not None else -1, compatibility_layout=True)
    Y = reducer.fit_transform(X)
    out, start = {}, 0
    for n in names:
        m = len(sets[n]["states"])
        out[n] = Y[start: start + m]
        start += m
    return out


def plot_state_maps(embeddings: dict, sets: dict, title: str = "", reward_label: str = "reward of reaching the state",
                    threshold: float | None = None):
    """Side-by-side UMAP panels (axis-free) coloured by reward on one shared colour
    scale, clipped at the 1st and 99th percentiles of all rewards (the colour bar says so),
    and a histogram of each set's rewards; `threshold`, when given, is marked on the
    colour bar and the histogram.  Returns the figure."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize
    names = list(embeddings)
    all_r = np.concatenate([sets[n]["rewards"] for n in names])
    norm = Normalize(vmin=np.percentile(all_r, 1), vmax=np.percentile(all_r, 99))
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 4),
                             gridspec_kw={"width_ratios": [1] * len(names) + [1.1]})
    for ax, n in zip(axes, names):
        order = np.argsort(sets[n]["rewards"])                  # high rewards drawn on top
        sc = ax.scatter(*embeddings[n][order].T, c=sets[n]["rewards"][order], cmap="viridis", norm=norm, s=3)
        ax.set_title(f"{n} ({len(order)} states)")
        ax.set_xticks([]), ax.set_yticks([])
        for side in ax.spines.values():
            side.set_visible(False)
    bar = fig.colorbar(sc, ax=list(axes[: len(names)]), label=reward_label + "\n(colours clipped at the 1st and 99th "
                       "percentiles)", shrink=0.8, extend="both")
    bins = np.linspace(all_r.min(), all_r.max(), 40)
    for n in names:
        axes[-1].hist(sets[n]["rewards"], bins=bins, alpha=0.5, label=n, density=True)
    if threshold is not None:
        bar.ax.axhline(threshold, color="red", lw=2)
        axes[-1].axvline(threshold, color="red", lw=1.5, ls="--", label=f"high-reward threshold {threshold:.2f}")
    axes[-1].set_xlabel(reward_label)
    axes[-1].set_ylabel("density")
    axes[-1].legend(fontsize=8)
    axes[-1].set_title("reward histogram")
    if title:
        fig.suptitle(title, y=1.0, va="bottom")          # above the panels' own titles (save with bbox_inches="tight")
    return fig


def high_reward_share(sets: dict, threshold: float) -> dict:
    """Fraction of each set's states reached with a reward above `threshold`."""
    return {n: float((s["rewards"] > threshold).mean()) for n, s in sets.items()}


def warmup_rows(env_id: str, seed: int, start_steps: int) -> tuple[int, np.ndarray]:
    """Replay the training loop's warm-up and say where it ends in the replay buffer.

    During the warm-up (`loop.Trainer`, docs/decisions.md D9) the actions are uniformly
    random from NumPy's generator seeded with the run's seed, in an env reset with that
    seed; it ends at the first episode end after `start_steps` steps.  None of this
    depends on the preset, so runs with one seed share their warm-up.  Returns
    (R, states): transitions stored at replay rows < R (the `rows` of
    visited_states.npz) came from uniform random actions, and states[r] is the state
    the buffer holds at row r < R + 1 (each episode's states, one extra row per episode)."""
    from ..envs import ActionScaler, make_env
    env = make_env(env_id)
    scaler = ActionScaler(env.action_space)
    rng = np.random.default_rng(seed)
    A = env.action_space.shape[0]
    obs, _ = env.reset(seed=seed)
    states, t = [obs], 0
    while True:
        t += 1
        a = rng.uniform(-1.0, 1.0, A).astype(np.float32)
        obs, _, term, trunc, _ = env.step(scaler.to_env(a))
        states.append(obs)
        if term or trunc:
            if t > start_steps:
                return len(states), np.asarray(states, dtype=np.float32)
            obs, _ = env.reset()
            states.append(obs)


def warm_up() -> None:
    """Compile UMAP's numba kernels once, on a few random points (umap-learn and pynndescent cache most of them
    on disk, beside their sources): a first `joint_umap` then spends seconds, not a minute or two, compiling.
    scripts/setup.sh runs it in the background while the extras install."""
    rng = np.random.default_rng(0)
    joint_umap({"a": {"states": rng.normal(size=(150, 5))}, "b": {"states": rng.normal(size=(100, 5))}},
               n_neighbors=10)
