"""The polynomial MDP (paper App. C.1): a linear policy needs the previous state.

Sequence beta_{t+1} = beta_t^2, state s_t = [beta_t, beta_{t+2}] = [beta_t, beta_t^4],
transition s_{t+1} = s_t ⊙ s_t (eq. 7), and reward (eq. 6)
    r_t = -| a_t - (beta_t + sqrt(beta_{t+2}) + beta_{t+2}) |,
whose target is beta_t + beta_t^2 + beta_t^4.  No linear map of s_t = [beta, beta^4]
produces the beta^2 term.  The previous state's second entry is beta_{t+1} = beta_t^2,
so on the window s_{2,t} = (s_{t-1}, s_t) (oldest first, `toys.window`) the paper's
closed form
    f(s_{2,t}) = w_prev . s_{t-1} + w_now . s_t + b,  w_prev = [0, 1], w_now = [1, 1], b = 0
has zero error for every t >= 1.  The paper writes it w0 . s_t + w1 . s_{t-1} + b: its
w0 is w_now, its w1 is w_prev.  As one weight vector on the window (s_{t-1}, s_t) it
is w = [w_prev, w_now] = [0, 1, 1, 1].  (At t = 0 the window is zero-padded,
s_{-1} = 0, so no policy on s_{2,0} knows beta_1 linearly; the experiments use t >= 1.)

Choice of beta_0 and horizon.  The values are beta_0^(2^t): for |beta_0| > 1 they
overflow float64 once 2^(t+2) log|beta_0| > 709 (at t = 9 already for beta_0 =
1.2), and they span many orders of magnitude before that.  We draw beta_0 from
U(0.7, 0.99) per episode and stop after 5 steps: every value stays in (0, 1), no
overflow, and beta_{t+2} >= 0.7^128 ~ 1e-20 stays a normal float64.
Actions are real numbers in [-10, 10]; they do not change the transition, so the
return is maximised by maximising each reward: a regression on the target.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from .window import rollout_windows, two_state_window

BETA_RANGE = (0.7, 0.99)
HORIZON = 5
# The paper's closed form, named by the state each weight multiplies (paper: w1 = w_prev, w0 = w_now).
CLOSED_FORM = {"w_prev": np.array([0.0, 1.0]), "w_now": np.array([1.0, 1.0]), "b": 0.0}


class PolynomialEnv(gym.Env):
    """App. C.1's polynomial MDP: s_t = [beta_t, beta_{t+2}], squared at each step (eq. 7); the action that earns 0
    is target(s_t) (eq. 6)."""
    metadata = {"render_modes": []}

    def __init__(self, horizon: int = HORIZON, beta_range: tuple[float, float] = BETA_RANGE):
        lo, hi = beta_range
        if not (0 < lo < hi < 1):
            raise ValueError(f"beta_range={beta_range} must lie inside (0, 1); |beta_0| > 1 overflows within a few steps")
        self.horizon, self.beta_range = horizon, beta_range
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64)
        self.action_space = gym.spaces.Box(-10.0, 10.0, shape=(1,), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        """s_0 = [beta_0, beta_0^4] = [beta_0, beta_2], beta_0 drawn in beta_range."""
        super().reset(seed=seed)
        b0 = self.np_random.uniform(*self.beta_range)
        self.s = np.array([b0, b0**4], dtype=np.float64)    # s_0 = [beta_0, beta_2]
        self.t = 0
        return self.s.copy(), {}

    @staticmethod
    def target(s: np.ndarray) -> np.ndarray:
        """beta_t + sqrt(beta_{t+2}) + beta_{t+2}, the action that earns reward 0 (eq. 6)."""
        return s[..., 0] + np.sqrt(s[..., 1]) + s[..., 1]

    def step(self, action):
        """Reward minus |action - target(s_t)| (eq. 6), then s_{t+1} = s_t * s_t (eq. 7)."""
        r = -abs(float(np.asarray(action).reshape(-1)[0]) - float(self.target(self.s)))   # eq. 6
        self.s = self.s * self.s                                                           # eq. 7
        self.t += 1
        return self.s.copy(), r, False, self.t >= self.horizon, {}


def collect(n_episodes: int, seed: int = 0, horizon: int = HORIZON) -> dict:
    """States from n episodes: s_t, s_{t-1} (zero-padded at t = 0), target y_t, time t."""
    env = PolynomialEnv(horizon)
    rows = []
    for e in range(n_episodes):
        for t, prev, s, _ in rollout_windows(env, seed * 100_003 + e, horizon, [0.0]):
            rows.append((s, prev, PolynomialEnv.target(s), t))
    s, prev, y, t = map(np.array, zip(*rows))
    return {"s": s, "s_prev": prev, "y": y, "t": t}


def features(data: dict, history: bool) -> np.ndarray:
    """Inputs of the linear policy: s_t = [beta_t, beta_t^4], or the window
    s_{2,t} = (s_{t-1}, s_t) = [beta_t^(1/2), beta_t^2, beta_t, beta_t^4] (t >= 1)."""
    return two_state_window(data["s_prev"], data["s"]) if history else data["s"]


def least_squares(data: dict, history: bool, t_min: int = 1) -> dict:
    """The best linear policy (with bias) in closed form, and its errors (t >= t_min)."""
    keep = data["t"] >= t_min
    X, y = features(data, history)[keep], data["y"][keep]
    X1 = np.concatenate([X, np.ones((len(X), 1))], 1)
    coef, *_ = np.linalg.lstsq(X1, y, rcond=None)
    err = X1 @ coef - y
    return {"w": coef[:-1], "b": coef[-1], "rmse": float(np.sqrt(np.mean(err**2))), "max_abs": float(np.abs(err).max())}


def closed_form_weights() -> np.ndarray:
    """The paper's closed form as one weight vector on the window (s_{t-1}, s_t): [w_prev, w_now] = [0, 1, 1, 1]."""
    return two_state_window(CLOSED_FORM["w_prev"], CLOSED_FORM["w_now"])


def closed_form_error(data: dict, t_min: int = 1) -> float:
    """Largest |f(s_{2,t}) - target| of the paper's w_prev = [0, 1], w_now = [1, 1], b = 0,
    applied to the policy's own inputs `features(data, history=True)`."""
    keep = data["t"] >= t_min
    pred = features(data, history=True)[keep] @ closed_form_weights() + CLOSED_FORM["b"]
    return float(np.abs(pred - data["y"][keep]).max())


def fit_gd(data: dict, history: bool, iterations: int = 5, seed: int = 0, t_min: int = 1) -> dict:
    """Learn the linear policy by gradient-based descent on the squared error of eq. 8.

    The paper's eq. 8 writes the target's first term as beta_t^2 on its right-hand
    side, a typo against eq. 6 and its own left-hand side; we use eq. 6's target
    beta_t + sqrt(beta_{t+2}) + beta_{t+2}.
    Since actions do not move the state, this is the policy gradient with a perfect
    critic: d r_t / d a_t.  The window's features (sqrt(beta), beta^2, beta, beta^4) are
    nearly collinear on (0.7, 0.99), so plain gradient descent crawls along the valley;
    L-BFGS follows the same gradients with a curvature estimate and reaches the
    minimum in a few hundred gradient evaluations.  Returns the weights (in the order
    of `features`: on the window, w[:2] multiplies s_{t-1} and w[2:] multiplies s_t),
    the bias and the RMSE after each outer iteration."""
    keep = data["t"] >= t_min
    X = torch.as_tensor(features(data, history)[keep], dtype=torch.float64)
    y = torch.as_tensor(data["y"][keep], dtype=torch.float64)
    g = torch.Generator().manual_seed(seed)
    w = (0.1 * torch.randn(X.shape[1], generator=g, dtype=torch.float64)).requires_grad_()
    b = torch.zeros((), dtype=torch.float64, requires_grad=True)
    opt = torch.optim.LBFGS([w, b], lr=1.0, max_iter=200, history_size=50, tolerance_grad=1e-15,
                            tolerance_change=1e-20, line_search_fn="strong_wolfe")

    def mse():
        opt.zero_grad()
        loss = ((X @ w + b - y) ** 2).mean()
        loss.backward()
        return loss

    curve = []
    for _ in range(iterations):
        opt.step(mse)
        curve.append(float(mse().detach().sqrt()))
    return {"w": w.detach().numpy().copy(), "b": float(b.detach()), "rmse": curve[-1], "curve": curve}
