"""The physical MDP (paper App. C.2): the previous velocity is the "prompt" for the acceleration.

An object of mass m moves in a force field set by per-episode parameters Omega.
State s_t = [m, v_t (2), Omega (4)], 7 numbers.  The force F(Omega) is constant in an
episode but a tangled function of Omega (products of sines and cosines), so
    v_{t+1} = v_t + F(Omega) / m * dt
is hard to learn from s_t alone.  The action predicts v_{t+1}; the reward is
-|a_t - v_{t+1}|.  The action does not change the motion, so the best policy is the
best predictor.  With the window (s_{t-1}, s_t) the prediction becomes linear:
v_{t+1} = 2 v_t - v_{t-1} for t >= 1.  (At t = 0 the window is zero-padded and the
history carries nothing.)
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

from .window import rollout_windows, two_state_window

DT = 0.05
HORIZON = 20


def force(omega: np.ndarray) -> np.ndarray:
    """F(Omega): a deliberately hard-to-learn force, shape (..., 2)."""
    o1, o2, o3, o4 = np.moveaxis(omega, -1, 0)
    fx = np.sin(6 * o1) * np.cos(6 * o2) + o3 * o4
    fy = np.cos(6 * o3) * np.sin(6 * o4) - o1 * o2
    return 20.0 * np.stack([fx, fy], -1)


class NewtonEnv(gym.Env):
    """App. C.2's Newton MDP with the package's own force field: the state is (m, v, Omega), mass, velocity and the
    field's parameters; the action predicts the next velocity."""
    metadata = {"render_modes": []}

    def __init__(self, horizon: int = HORIZON, dt: float = DT):
        self.horizon, self.dt = horizon, dt
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(7,), dtype=np.float64)
        self.action_space = gym.spaces.Box(-100.0, 100.0, shape=(2,), dtype=np.float64)

    def _obs(self):
        return np.concatenate([[self.m], self.v, self.omega])

    def reset(self, *, seed=None, options=None):
        """A random mass, force field Omega and velocity."""
        super().reset(seed=seed)
        rng = self.np_random
        self.m = rng.uniform(0.5, 2.0)
        self.omega = rng.uniform(-1.0, 1.0, 4)
        self.v = rng.normal(0.0, 1.0, 2)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        """One time step of v under the field; the reward is minus the distance of the action from the new
        velocity."""
        self.v = self.v + force(self.omega) / self.m * self.dt
        reward = -float(np.linalg.norm(np.asarray(action, dtype=np.float64) - self.v))
        self.t += 1
        return self._obs(), reward, False, self.t >= self.horizon, {}


def collect(n_transitions: int, seed: int) -> dict:
    """n transitions, each from its own episode at a random time t in [1, horizon).

    One transition per episode, so that a learner cannot memorise each episode's
    constant acceleration from its (m, Omega): it has to find the rule.  t >= 1
    means a real previous state exists (at t = 0 the zero-padded window would carry
    no history).  Returns s_t, s_{t-1}, v_{t+1} and t (the window is built from
    s_{t-1} and s_t by `toys.window`)."""
    env = NewtonEnv()
    rng = np.random.default_rng(seed)
    rows = []
    for e in range(n_transitions):
        t_pick = int(rng.integers(1, env.horizon))
        for t, prev, s, nxt in rollout_windows(env, seed * 1_000_003 + e, t_pick + 1, np.zeros(2)):
            if t == t_pick:
                rows.append((s, prev, nxt[1:3], t))
    s, prev, y, t = map(np.array, zip(*rows))
    return {"s": s, "s_prev": prev, "v_next": y, "t": t}


def _inputs(data: dict, history: bool) -> torch.Tensor:
    """x = s_t, or the window (s_{t-1}, s_t): 14 numbers, s_t's 7 last."""
    x = two_state_window(data["s_prev"], data["s"]) if history else data["s"]
    return torch.as_tensor(x, dtype=torch.float32)


class VelocityPredictor(nn.Module):
    """The policy a_t = v_t + MLP((x - mean) / std): it predicts the change of
    velocity, on standardised inputs x = s_t or (s_{t-1}, s_t)."""

    def __init__(self, x_train: torch.Tensor, hidden: int = 64):
        super().__init__()
        self.register_buffer("mean", x_train.mean(0))
        self.register_buffer("std", x_train.std(0) + 1e-6)
        self.mlp = nn.Sequential(nn.Linear(x_train.shape[1], hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The predicted next velocity, (B, 2): the current one plus a learnt correction."""
        v_t = x[:, -6:-4]                 # the current velocity s_t[1:3] (s_t is last in the window)
        return v_t + self.mlp((x - self.mean) / self.std)


def train_predictor(data: dict, history: bool, seed: int, epochs: int = 800, hidden: int = 64) -> nn.Module:
    """Fit the policy to v_{t+1} by full-batch Adam: gradient ascent on the reward
    -|a_t - v_{t+1}|^2 (the action does not move the state, so this is the whole
    RL problem)."""
    torch.manual_seed(seed)
    X, y = _inputs(data, history), torch.as_tensor(data["v_next"], dtype=torch.float32)
    net = VelocityPredictor(X, hidden)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(epochs):
        loss = ((net(X) - y) ** 2).sum(1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return net


@torch.no_grad()
def prediction_error(net: nn.Module, data: dict, history: bool) -> float:
    """Mean |a_t - v_{t+1}| (minus the mean reward) over the transitions in data."""
    err = (net(_inputs(data, history)) - torch.as_tensor(data["v_next"], dtype=torch.float32)).norm(dim=1)
    return float(err.mean())


def sample_efficiency(sizes=(100, 300, 1000, 3000), seeds=range(3), n_test: int = 2000, epochs: int = 800) -> dict:
    """Held-out prediction error against the number of training transitions.

    Returns {"sizes", "seeds", "no_history": (len(sizes), len(seeds)), "history": ...,
    mean |a_t - v_{t+1}| on held-out transitions}."""
    test = collect(n_test, seed=10_000)
    out = {"sizes": list(sizes), "seeds": list(seeds)}
    for name, history in (("no_history", False), ("history", True)):
        err = np.zeros((len(sizes), len(out["seeds"])))
        for i, n in enumerate(sizes):
            for j, seed in enumerate(out["seeds"]):
                net = train_predictor(collect(n, seed=seed), history, seed=seed, epochs=epochs)
                err[i, j] = prediction_error(net, test, history)
        out[name] = err
    return out
