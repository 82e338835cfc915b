"""Notebook 03b's exercise checkers (see common.py for what every checker does).

Hints are graded (common.graded): the first wrong try with a mistake gets a nudge (where to
look), the same mistake again a more specific hint (what is wrong); none prints the answer.
"""
from __future__ import annotations

from .common import NOT_ANSWERED, _call, _letter, _Raised, correct, graded, not_yet, unanswered


# ------------------------------------------------------------------ exercise A: give TD3 its velocity back
# A plain TD3 (the td3 preset, 64-wide networks, the small budget) trains on Pendulum-v1-P through the student's
# observation; its last evaluation (5 episodes) must beat TWO_FRAMES_THRESHOLD.  Measured with
# `python -m ha3c_teach.course.exercises.nb03b` (data/exercises/two_frames.json says how): the velocity recovered from
# two frames ends at -100 to -261 on each of 4 seeds; the current frame alone, two frames side by side, or the
# current frame with its change end below -730.
TWO_FRAMES_ENV, TWO_FRAMES_STEPS, TWO_FRAMES_SEED, TWO_FRAMES_THRESHOLD = "Pendulum-v1-P", 12_000, 0, -500.0
TWO_FRAMES_CONFIG = dict(hidden_dim=64, eval_freq=2_000, eval_episodes=5)


def _two_frames_env(fn):
    """Pendulum-v1-P whose observation is fn(previous observation, current observation): at a reset both are the
    first observation.  Returns a gymnasium env."""
    import gymnasium as gym
    import numpy as np
    from ...envs import make_env

    class TwoFrames(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            o, _ = env.reset(seed=0)
            n = len(np.asarray(fn(o, o), dtype=np.float32).ravel())
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
            self.prev = o

        def reset(self, *, seed=None, options=None):
            o, info = self.env.reset(seed=seed, options=options)
            self.prev = o
            return self.observation(o), info

        def observation(self, o):
            out = np.asarray(fn(self.prev.copy(), o.copy()), dtype=np.float32).ravel()
            self.prev = o
            return out
    return TwoFrames(make_env(TWO_FRAMES_ENV))


def train_on_two_frames(fn, steps: int = TWO_FRAMES_STEPS, seed: int = TWO_FRAMES_SEED) -> list[dict]:
    """Train the td3 preset on Pendulum-v1-P observed through fn(prev, obs); returns the run's evaluations
    (the last one is what exercise A grades).  About 40 s on 2 CPU cores."""
    import gymnasium as gym
    from ...config import make_config
    from ...loop import Trainer
    env_id = "HA3CExercise/PendulumTwoFrames-v0"
    if env_id in gym.registry:
        del gym.registry[env_id]
    gym.register(env_id, entry_point=lambda **_: _two_frames_env(fn))
    try:
        cfg = make_config("td3", env_id="Pendulum-v1", small=True, **TWO_FRAMES_CONFIG)
        return Trainer(env_id, cfg, steps=steps, seed=seed, progress=False, preset="td3").run()
    finally:
        del gym.registry[env_id]


def _frame_pairs(n: int = 64):
    """(prev, obs, theta_dot) of Pendulum-v1-P along a random rollout: obs and prev are (cos, sin) one step apart."""
    import numpy as np
    from ...envs import make_env
    env, rng, out = make_env(TWO_FRAMES_ENV), np.random.default_rng(3), []
    prev, _ = env.reset(seed=3)
    for _ in range(n):
        obs, *_ = env.step(rng.uniform(-2, 2, 1).astype(np.float32))
        out.append((prev.copy(), obs.copy(), float(env.unwrapped.state[1])))
        prev = obs
    return out


def _two_frames_kind(outs, pairs) -> str | None:
    """Which typical answer gave `outs`, a function's outputs on `pairs`: "obs", "prev", "concat", "diff" or None."""
    import numpy as np
    same = lambda ref: all(len(x) == len(r) and np.allclose(x, r, atol=1e-5) for x, r in zip(outs, ref))  # noqa: E731
    kinds = {"obs": [o for _, o, _ in pairs], "prev": [p for p, _, _ in pairs],
             "concat": [np.r_[p, o] for p, o, _ in pairs], "concat_rev": [np.r_[o, p] for p, o, _ in pairs],
             "diff": [np.r_[o, o - p] for p, o, _ in pairs], "diff_only": [o - p for p, o, _ in pairs]}
    for name, ref in kinds.items():
        if same(ref):
            return name.split("_")[0]
    return None


def check_two_frame_observation(fn) -> bool:
    """Notebook 03b, exercise A: fn(prev, obs) -> the observation a plain TD3 agent gets on Pendulum-v1-P, from
    its last two observations (each (cos theta, sin theta)).  The agent trains on it for TWO_FRAMES_STEPS steps
    (train_on_two_frames, about 40 s) and its last evaluation must beat TWO_FRAMES_THRESHOLD."""
    import numpy as np
    pairs = _frame_pairs()
    try:
        outs = [np.asarray(_call(fn, p.copy(), o.copy()), dtype=np.float64).ravel() for p, o, _ in pairs]
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("return a vector of numbers (a list or a NumPy array)")
    sizes = {len(x) for x in outs}
    if len(sizes) != 1 or not 1 <= sizes.pop() <= 32:
        return not_yet("return a vector of the same length (1 to 32 numbers) for every pair of observations")
    if not all(np.isfinite(x).all() for x in outs):
        return not_yet("your observation holds NaN or inf on some pairs of observations")
    kind = _two_frames_kind(outs, pairs)
    evaluations = train_on_two_frames(fn)
    final = evaluations[-1]["return_mean"]
    where = f"{final:.0f} after {TWO_FRAMES_STEPS:,d} steps, against {TWO_FRAMES_THRESHOLD:.0f} to pass"
    if final > TWO_FRAMES_THRESHOLD:
        return correct(f"a plain TD3 reading your observation ended at {where}")
    hints = {"obs": ("the agent sees the current frame alone: what does the same angle need at two velocities?",
                     "one frame is all no_aug sees; your function gets the previous frame too"),
             "prev": ("the agent sees only the frame before: the velocity is still hidden",
                      "a velocity is a change between the two frames"),
             "concat": ("both frames are there, yet at this budget TD3 does not learn to compute the velocity "
                        "from them: do the computation for it",
                        "from two angles one step apart, what is the angular velocity? The frames are cosines and "
                        "sines: turn them into an angle difference first, and mind its jump at +-pi"),
             "diff": ("the change of (cos, sin) depends on the angle as well as on the velocity: make it the velocity "
                      "itself", "the angle difference of two frames is what the velocity integrates to over one "
                      "step; cosines and sines give it through atan2")}
    first, second = hints.get(kind, ("your observation does not let TD3 learn the swing-up at this budget: "
                                     "what does the agent need besides the angle?",
                                     "Pendulum-v1's own state is (cos theta, sin theta, theta_dot): recover the "
                                     "third number from the two frames"))
    return graded(f"two_frames/{kind or 'other'}", f"{where}. {first}", f"{where}. {second}")


def two_frames_calibration(seeds=range(4)) -> dict:
    """The measurement behind TWO_FRAMES_THRESHOLD: the last evaluation of train_on_two_frames for the full state
    (the velocity recovered exactly), the current frame alone, two frames side by side and the frame with its change,
    over `seeds`.  {name: [final return per seed]}."""
    import numpy as np

    def velocity(prev, obs):
        dtheta = np.arctan2(prev[0] * obs[1] - prev[1] * obs[0], prev[0] * obs[0] + prev[1] * obs[1])
        return np.r_[obs, dtheta / 0.05]                     # Pendulum's dt: theta_t - theta_(t-1) = dt * theta_dot_t
    variants = {"velocity from two frames": velocity, "current frame": lambda p, o: o,
                "two frames side by side": lambda p, o: np.r_[p, o], "frame and its change": lambda p, o: np.r_[o, o - p]}
    return {name: [round(train_on_two_frames(fn, seed=s)[-1]["return_mean"], 1) for s in seeds]
            for name, fn in variants.items()}


# ------------------------------------------------------------------ exercise B: who fails when the velocity is hidden
PRESETS_B = ("ha3c", "no_aug", "copy_aug")
PARTIAL_ENV, FULL_ENV = "Pendulum-v1-P", "Pendulum-v1"
REASONS = {
    "A": "the hidden velocity is a function of the current observation (cos theta, sin theta), so a bigger network finds it",
    "B": "the same observation (cos theta, sin theta) comes with different velocities, which need different actions; "
         "only a window of past observations tells them apart",
    "C": "copy_aug's CNN gives it the past states, so it behaves like ha3c",
    "D": "the -P task pays a different reward, so every agent scores lower",
}
ANSWER_B = "B"


HURT, NO_CHANGE = "clearly hurt", "no detectable change"


def partial_outcome(runs) -> dict:
    """{preset: True if hiding the velocity clearly hurts it}: the Welch 95% interval of its mean final return on
    Pendulum-v1 minus on Pendulum-v1-P (the same preset, the shipped runs or `runs`) lies above 0.  False says
    only that no change was detected: an interval that holds 0 does not show that there is none."""
    import numpy as np
    from ...lab.report import reading, statistics
    groups = reading.collect(runs)
    out = {}
    for preset in PRESETS_B:
        full, part = groups.get((FULL_ENV, preset)), groups.get((PARTIAL_ENV, preset))
        if full is None or part is None:
            raise ValueError(f"the runs hold no {preset} runs on both {FULL_ENV} and {PARTIAL_ENV}")
        diff, low, _ = statistics.difference_ci(full["final"], part["final"])
        out[preset] = bool(low > 0) if np.isfinite(low) else bool(diff > 0)     # no spread at all: the means decide
    return out


def _shipped_runs():
    from ...lab.plots import DATA_DIR
    from ...results import find_runs
    return find_runs(DATA_DIR / "sweeps" / "pendulum_partial")


def check_partial_prediction(predicted, reason, outcome=None) -> bool:
    """Notebook 03b, exercise B: predicted = {preset: "clearly hurt" or "no detectable change"} for ha3c, no_aug
    and copy_aug (does hiding the velocity lower its final return, beyond what 5 seeds leave open?), reason = the
    letter of REASONS that explains it.
    Verified against the measured outcome (`partial_outcome` of the shipped runs, or `outcome`)."""
    if unanswered(predicted) or unanswered(reason):
        return not_yet(NOT_ANSWERED)
    if not isinstance(predicted, dict) or set(predicted) != set(PRESETS_B):
        return not_yet(f"predicted is a dict with one entry per agent: {', '.join(PRESETS_B)}")
    words = {k: str(v).strip().lower() for k, v in predicted.items()}
    if any(w not in (HURT, NO_CHANGE) for w in words.values()):
        return not_yet(f'each prediction is "{HURT}" or "{NO_CHANGE}"')
    if unanswered(words.get(next(iter(words)))) or any(w == "?" for w in words.values()):
        return not_yet(NOT_ANSWERED)
    outcome = partial_outcome(_shipped_runs()) if outcome is None else outcome
    wrong = [p for p in PRESETS_B if (words[p] == HURT) != outcome[p]]
    letter = _letter(reason, REASONS)
    if letter is None:
        return not_yet(f"reason is one letter, alone: {', '.join(REASONS)}")
    if not wrong and letter == ANSWER_B:
        return correct("the measured runs agree with your prediction, and the reason is the one that explains it")
    if wrong:
        memoryless = [p for p in wrong if p in ("no_aug", "copy_aug")]
        specific = (f"look at {', '.join(memoryless)}: what does its actor see at time t, and does copying s_t k-1 "
                    "times add anything?" if memoryless else
                    f"look at {', '.join(wrong)}: its CNN reads s_(t-5), ..., s_(t-1); what can a difference of two "
                    "angles give?")
        return graded("partial_prediction/" + ",".join(wrong),
                      f"the measured runs disagree with your prediction for {len(wrong)} of the 3 agents: compare "
                      "each agent's curves on the two tasks above", specific)
    hints = {"A": "is theta_dot a function of theta? Two swings pass the same angle at opposite velocities",
             "C": "copy_aug's CNN sees s_t copied k-1 times, not the past: it gets no more than s_t",
             "D": "the -P task has the same dynamics and reward; only the observation differs"}
    return graded(f"partial_prediction/reason{letter}", "your predictions match the runs; now check the reason "
                  "against what each agent observes", hints[letter])


# ------------------------------------------------------------------ exercise C: predict the probe of other encoders
# Each encoder is untrained (seed 0, the small budget) and reads the notebook's windows: its last k rows.
PROBE_ENCODERS = {
    "copy_aug": dict(preset="copy_aug"),
    "concat_aug, k = 2": dict(preset="concat_aug", k=2),
    "ha3c_lstm": dict(preset="ha3c_lstm"),
}
READS, DOES_NOT = "reads it", "does not"
READS_ABOVE, DOES_NOT_BELOW = 0.9, 0.5


def probe_r2(features, velocity, episodes, lam: float = 1.0) -> float:
    """The probe of Part 4: ridge regression (penalty lam, intercept unpenalised) on standardised features,
    fitted on the even episodes, R^2 on the odd ones.  features (n, m), velocity (n,), episodes (n,)."""
    import numpy as np
    X, y, ep = np.asarray(features, np.float64), np.asarray(velocity, np.float64), np.asarray(episodes)
    fit, held = ep % 2 == 0, ep % 2 == 1
    X = (X - X[fit].mean(0)) / (X[fit].std(0) + 1e-8)
    X = np.c_[X, np.ones(len(X))]                                 # (n, m + 1): the intercept's column
    reg = lam * np.eye(X.shape[1])
    reg[-1, -1] = 0
    w = np.linalg.solve(X[fit].T @ X[fit] + reg, X[fit].T @ y[fit])
    pred = X[held] @ w
    return float(1 - ((y[held] - pred) ** 2).sum() / ((y[held] - y[held].mean()) ** 2).sum())


def probe_rollout(agent=None, env_id: str = "Pendulum-v1-P", episodes: int = 20, noise: float = 0.5, seed: int = 0):
    """The probe's data (Part 4): `episodes` episodes of agent's policy plus Gaussian noise (an untrained ha3c agent
    when None), each state's window of the agent's k observations (full windows only, t >= k) with the simulator's
    hidden theta_dot and theta.  Returns (windows (n, k, d), theta_dot (n,), episode (n,), theta (n,), in [-pi, pi))."""
    import numpy as np
    import torch
    from ...config import make_config
    from ...envs import ActionScaler, make_env
    from ...families import build_agent
    from ...history import RollingWindow
    env = make_env(env_id)
    if agent is None:
        agent = build_agent(env.observation_space.shape[0], 1, make_config("ha3c", env_id=env_id, small=True), seed=0)
    k, scaler = agent.cfg.window, ActionScaler(env.action_space)
    win, rng = RollingWindow(k, env.observation_space.shape[0]), np.random.default_rng(seed)
    W, V, TH, EP = [], [], [], []
    for ep in range(episodes):
        o, _ = env.reset(seed=1000 + ep)
        w = win.reset(o)
        for t in range(200):
            theta, theta_dot = env.unwrapped.state                  # the simulator's state: theta_dot is hidden
            if t >= k:
                W.append(w.clone()); V.append(theta_dot); TH.append(theta); EP.append(ep)    # noqa: E702
            a = np.clip(agent.act(w) + rng.normal(0, noise, agent.action_dim), -1, 1)
            o, *_ = env.step(scaler.to_env(a))
            w = win.push(o)
    theta = (np.array(TH) + np.pi) % (2 * np.pi) - np.pi
    return torch.stack(W), np.array(V), np.array(EP), theta          # windows: (n, k, d)


def probe_other_encoders(windows, velocity, episodes, env_id: str = "Pendulum-v1-P") -> dict:
    """{name: R^2} of the probe on each PROBE_ENCODERS encoder, untrained; windows (n, k, d) as in Part 4."""
    import torch
    from ...config import make_config
    from ...families import build_agent
    out = {}
    for name, spec in PROBE_ENCODERS.items():
        spec = dict(spec)
        cfg = make_config(spec.pop("preset"), env_id=env_id, small=True, **spec)
        agent = build_agent(windows.shape[-1], 1, cfg, seed=0)
        with torch.no_grad():
            out[name] = probe_r2(agent.fixed_encoder.zs(windows[:, -cfg.window:]), velocity, episodes)
    return out


def check_probe_prediction(predicted, windows, velocity, episodes) -> bool:
    """Notebook 03b, exercise C: predicted = {encoder: "reads it" or "does not"} for each of PROBE_ENCODERS: will
    a linear read-out of its untrained z^s give the hidden velocity on held-out episodes (R^2 above READS_ABOVE), or
    not (below DOES_NOT_BELOW)?  Verified by running the probe on the notebook's windows."""
    if unanswered(predicted):
        return not_yet(NOT_ANSWERED)
    if not isinstance(predicted, dict) or set(predicted) != set(PROBE_ENCODERS):
        return not_yet(f"predicted is a dict with the keys {', '.join(repr(k) for k in PROBE_ENCODERS)}")
    words = {k: str(v).strip().lower() for k, v in predicted.items()}
    if any(unanswered(w) for w in words.values()):
        return not_yet(NOT_ANSWERED)
    if any(w not in (READS, DOES_NOT) for w in words.values()):
        return not_yet(f'each prediction is "{READS}" or "{DOES_NOT}"')
    r2 = probe_other_encoders(windows, velocity, episodes)
    # An R^2 between the two cut-offs answers neither way: either word is accepted for that encoder.
    measured = {k: READS if v > READS_ABOVE else DOES_NOT if v < DOES_NOT_BELOW else None for k, v in r2.items()}
    wrong = [k for k in PROBE_ENCODERS if measured[k] is not None and words[k] != measured[k]]
    if not wrong:
        shown = ", ".join(f"{k} {v:.2f}" + ("" if measured[k] else " (between the cut-offs: either answer)")
                          for k, v in r2.items())
        return correct(f"the probe measured R^2: {shown}")
    hints = {"copy_aug": ("which rows of the window reach copy_aug's CNN?",
                          "copy_aug's branch gets s_t copied k - 1 times: is its z^s a function of more than "
                          "(cos theta, sin theta)?"),
             "concat_aug, k = 2": ("how many frames does a velocity need?",
                                   "two frames hold the angle difference of one step; do random features of them "
                                   "make it linearly decodable, as the CNN's did for HA3C before training?"),
             "ha3c_lstm": ("the LSTM reads the same k - 1 past states as HA3C's CNN",
                           "an untrained CNN already gave a read-out near 1: what does an untrained LSTM over the "
                           "same past states lack, if anything?")}
    # Never the measured R^2 before the answer is right: with the cut-offs stated, those numbers are the answer.
    k = wrong[0]
    return graded(f"probe_prediction/{k}", f"the probe disagrees with {len(wrong)} of your "
                  f"{len(PROBE_ENCODERS)} predictions; start with {k}: {hints[k][0]}",
                  f"the probe disagrees with {len(wrong)} of your {len(PROBE_ENCODERS)} predictions; {k}: "
                  f"{hints[k][1]}")


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_two_frame_observation, check_partial_prediction, check_probe_prediction)


if __name__ == "__main__":
    # The measurement behind exercise A's threshold: data/exercises/two_frames.json is this command's output.
    import json
    import sys
    import time
    from ...results import git_commit, machine, package_versions
    t0 = time.perf_counter()
    finals = two_frames_calibration()
    out = {"command": "python -m ha3c_teach.course.exercises.nb03b", "env": TWO_FRAMES_ENV, "preset": "td3",
           "steps": TWO_FRAMES_STEPS, "config": TWO_FRAMES_CONFIG, "threshold": TWO_FRAMES_THRESHOLD,
           "final_return_per_seed": finals, "wall_s": round(time.perf_counter() - t0, 1), "commit": git_commit(),
           "machine": machine(), "versions": package_versions()}
    json.dump(out, sys.stdout, indent=1)
    print()
