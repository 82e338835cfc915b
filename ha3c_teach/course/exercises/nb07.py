"""Notebook 07's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations

import math

from .common import _call, _loops, _names, _Raised, correct, graded, not_yet, unanswered, NOT_ANSWERED


# Exercise A: three transitions from the suites' episode ends, and the target critic's (clipped) min_i Q^T_i(s', a').
EPISODE_ENDS = {
    "BipedalWalkerHardcore fall": dict(reward=-100.0, terminated=True, truncated=False),
    "walker-run step 1000": dict(reward=0.8, terminated=False, truncated=True),
    "BipedalWalkerHardcore step 2000": dict(reward=0.3, terminated=False, truncated=True),
    "walker-run step 500": dict(reward=0.6, terminated=False, truncated=False),
}
Q_NEXT = 12.0


def episode_end_targets(gamma: float) -> dict:
    """The eq. 3 target of each EPISODE_ENDS transition, as the package computes it: the replay stores
    not_done = 1 - terminated (a truncation keeps it 1), and y = r + gamma * not_done * Q'."""
    import torch
    from ...config import make_config
    from ...families import build_agent
    agent = build_agent(3, 1, make_config("td3", hidden_dim=8, gamma=gamma), seed=0)
    out = {}
    for name, t in EPISODE_ENDS.items():
        not_done = torch.tensor([[1.0 - float(t["terminated"])]])
        q = torch.full((1, 1), Q_NEXT)
        out[name] = float(torch.tensor([[t["reward"]]]) + not_done * agent.cfg.gamma * q)
    return out


def check_episode_end_targets(answer: dict, gamma: float = 0.99) -> bool:
    """Notebook 07, exercise A: {transition: y} for the transitions of EPISODE_ENDS, with discount
    gamma and min_i Q^T_i(s', a') = Q_NEXT (already clipped)."""
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answer, dict) or set(answer) != set(EPISODE_ENDS):
        return not_yet(f"the answer should be a dict with one target per transition: {list(EPISODE_ENDS)}")
    missing = [k for k, v in answer.items() if unanswered(v)]
    if missing:
        return not_yet(f"still to fill in: {', '.join(missing)}")
    try:
        got = {k: float(v) for k, v in answer.items()}
    except (TypeError, ValueError):
        return not_yet("each target should be a number")
    truth = episode_end_targets(gamma)
    wrong = [k for k in truth if not math.isclose(got[k], truth[k], rel_tol=1e-6, abs_tol=1e-6)]
    if not wrong:
        return correct(f"all {len(truth)} targets")
    boot = {k: EPISODE_ENDS[k]["reward"] + gamma * Q_NEXT for k in truth}
    stop = {k: EPISODE_ENDS[k]["reward"] for k in truth}
    trunc = [k for k in wrong if EPISODE_ENDS[k]["truncated"]]
    term = [k for k in wrong if EPISODE_ENDS[k]["terminated"]]
    if trunc and all(math.isclose(got[k], stop[k], abs_tol=1e-6) for k in trunc):
        return graded("episode_ends/truncation", f"{', '.join(trunc)}: did the future really end there?",
                      "a time limit cuts the episode, not the task: the state after it has a value like any other, "
                      "and the replay's not_done records terminations only")
    if term and all(math.isclose(got[k], boot[k], abs_tol=1e-6) for k in term):
        return graded("episode_ends/termination", f"{', '.join(term)}: what is there to bootstrap from after a fall?",
                      "after a termination no state follows: the mask not_done is 0 there")
    return graded("episode_ends/other", f"not yet right: {', '.join(wrong)}; write eq. 3's target with the mask "
                  "not_done for each transition",
                  "for each transition decide first whether not_done is 0 or 1, then compute reward plus the "
                  "discounted, masked Q'")


def check_running_hours(fn) -> bool:
    """Notebook 07, exercise B: fn(t_update, t_act, t_eval, t_env, start_steps, eval_freq,
    eval_episodes, T) -> hours of 1M steps, compared with running_time.hours on made-up parts.
    Calling running_time.hours itself is refused."""
    from ...lab.running_time import hours
    if _names(fn) & {"hours", "running_time"}:
        return not_yet("write the sum yourself, without calling running_time.hours")
    cases = [(0.02, 0.001, 0.0005, 0.0004, 25_000, 5_000, 10, 1000),
             (0.005, 0.002, 0.001, 0.003, 10_000, 10_000, 5, 500),
             (0.1, 0.0, 0.0, 0.0, 500_000, 1_000_000, 1, 1000),         # updates alone, after a long warm-up
             (0.0, 0.0, 0.001, 0.0, 10_000, 250_000, 3, 100),           # evaluation's acting alone
             (0.0, 0.0, 0.0, 0.001, 10_000, 250_000, 3, 100)]           # env steps alone: training's and evaluation's
    try:
        got = [float(_call(fn, *c)) for c in cases]
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("the function should return a number of hours")
    truth = [hours(*c) for c in cases]
    if all(math.isclose(g, t, rel_tol=1e-6) for g, t in zip(got, truth)):
        return correct(f"all {len(cases)} made-up cases")
    if all(math.isclose(g, t * 3600, rel_tol=1e-6) for g, t in zip(got, truth)):
        return graded("hours/seconds", "check your units", "the parts are seconds per step or per update; "
                      "the answer is in hours")
    if not math.isclose(got[2], truth[2], rel_tol=1e-6):
        return graded("hours/updates", "try a case where acting, evaluation and env steps are free: your updates "
                      "are not counted right", "the agent does not train during its random start steps")
    if not math.isclose(got[3], truth[3], rel_tol=1e-6):
        return graded("hours/eval", "your total misses part of the evaluations",
                      "count the evaluations of a run (is there one before any training?), the episodes of each, "
                      "and the steps of each episode; each evaluation step costs an env step too")
    if not math.isclose(got[4], truth[4], rel_tol=1e-6):
        return graded("hours/env", "try a case where only the environment costs time: your total misses some "
                      "of its steps", "the env steps are the run's own steps and every step of every evaluation "
                      "episode")
    return graded("hours/other", "updates, evaluations and env steps are right; check what every step of the "
                  "run costs besides", "each of the run's steps is an env step and an action of the exploring policy")


def check_stacked_linear(fn) -> bool:
    """Notebook 07, exercise C: fn(x (S, B, i), weight (S, o, i), bias (S, o)) -> (S, B, o), seed s
    computing F.linear(x[s], weight[s], bias[s]); compared with that loop."""
    import torch
    import torch.nn.functional as F
    g = torch.Generator().manual_seed(7)
    S, B, i, o = 3, 5, 4, 2
    x, w, b = torch.randn(S, B, i, generator=g), torch.randn(S, o, i, generator=g), torch.randn(S, o, generator=g)
    truth = torch.stack([F.linear(x[s], w[s], b[s]) for s in range(S)])
    if _loops(fn):
        return not_yet("no Python loop over the seeds: the point is one call for all of them")
    try:
        got = _call(fn, x, w, b)
        no_bias = _call(fn, x, w, torch.zeros_like(b))
    except _Raised as e:
        return not_yet(str(e))
    if not isinstance(got, torch.Tensor) or tuple(got.shape) != (S, B, o):
        shape = tuple(got.shape) if isinstance(got, torch.Tensor) else type(got).__name__
        return not_yet(f"the output should have shape (S, B, out) = {(S, B, o)}, got {shape}")
    if torch.allclose(got, truth, atol=1e-5):
        return correct("each seed's layer, all seeds in one call")
    if torch.allclose(no_bias, truth - b[:, None, :], atol=1e-5):
        return graded("stacked_linear/bias", "the weights are right; one ingredient of a linear layer is missing",
                      "each seed's bias, bias[s] of shape (out,), must reach every row of that seed's output")
    if torch.allclose(got[1:], torch.stack([F.linear(x[s], w[0], b[0]) for s in range(1, S)]), atol=1e-5):
        return graded("stacked_linear/seed0", "every seed got seed 0's layer", "seed s must use its own weight[s] "
                      "and bias[s]: keep the seed axis in the batched product")
    return graded("stacked_linear/other", "not yet each seed's linear layer; compare your slice s with "
                  "F.linear(x[s], weight[s], bias[s]) for one s",
                  "F.linear multiplies by the transposed weight; weight[s] is (out, in): check which axes your "
                  "batched product contracts")


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_episode_end_targets, check_running_hours, check_stacked_linear,)
