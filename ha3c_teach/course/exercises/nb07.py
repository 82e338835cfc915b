"""Notebook 07's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations

import math

from .common import _number, _call, _kernel_calls, _loops, _names, _Raised, correct, graded, not_yet, unanswered, NOT_ANSWERED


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
        got = {k: _number(v) for k, v in answer.items()}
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


def steps_within_truth(budget_h, t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes, T,
                       acting: bool = True) -> int:
    """The largest number of environment steps S whose run, as running_time.hours adds it up, fits in budget_h
    hours (0 when not even step 0's evaluation fits): a bisection on the sum, which grows with S.  acting=False
    leaves out the run's own env steps and exploring actions (a mistake the checker recognises)."""
    from ...lab.bench.running_time import hours

    def cost(S):
        own = 0.0 if acting else S * (t_env + t_act) / 3600
        return hours(t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes, T, steps=S) - own
    if cost(0) > budget_h:
        return 0
    lo, hi = 0, 1
    while cost(hi) <= budget_h:
        lo, hi = hi, hi * 2
    while hi - lo > 1:                                   # cost(lo) <= budget < cost(hi)
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if cost(mid) <= budget_h else (lo, mid)
    return lo


_STEPS_ARGS = ("budget_h", "t_update", "t_act", "t_eval", "t_env", "start_steps", "eval_freq", "eval_episodes", "T")
# (budget in hours, t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes, T): each part matters in
# at least one case, as far as 1% of the answer
STEPS_CASES = [(24.0, 0.0484, 0.00073, 0.00031, 0.00007, 25_000, 5_000, 10, 1000),    # ha3c's parts on this CPU
               (24.0, 0.0056, 0.0002, 0.00016, 0.00007, 25_000, 5_000, 10, 1000),     # td3's
               (1.0, 0.02, 0.001, 0.0005, 0.0004, 100_000, 5_000, 10, 1000),          # the budget ends in the warm-up
               (2.0, 0.005, 0.0, 0.004, 0.001, 10_000, 1_000, 10, 1000),              # evaluations dominate
               (5.0, 0.01, 0.003, 0.0, 0.003, 1_000, 5_000, 5, 500)]                   # acting and env steps


def check_steps_within(fn, measured=None) -> bool:
    """Notebook 07, exercise B: fn(budget_h, t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes,
    T) -> the number of environment steps a run can take within budget_h hours, the inverse of the bench's sum
    (steps_within_truth); within 1%.  measured: the shipped running-time measurement (its JSON), for what 24 h buy
    each preset at its measured parts."""
    try:
        got = [_call(fn, *c) for c in STEPS_CASES]
        got = [float(g) for g in got]
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("the function should return a number of steps")
    def near(answers):                   # within 1% (and a step) of each case's answer
        return all(abs(g - t) <= 0.01 * t + 1 for g, t in zip(got, answers))
    truth = [steps_within_truth(*c) for c in STEPS_CASES]
    if near(truth):
        detail = f"{len(truth)} made-up cases"
        if measured:
            t_env, T = measured["t_env"], measured["time_limit"]
            bought = {r["algo"]: steps_within_truth(24.0, r["t_update"], r["t_act"], r.get("t_eval", 0.0), t_env,
                                                    r["start_steps"], r["eval_freq"], r["eval_episodes"], T)
                      for r in measured["rows"] if r.get("t_update") is not None and r.get("t_act") is not None}
            detail += "; 24 h on this CPU buy " + ", ".join(f"{a} {s / 1e6:.2f}M" for a, s in bought.items())
        return correct(detail)
    def matches(**changed):          # the answer the sum would give with some of its parts left out
        acting = changed.pop("acting", True)
        return near([steps_within_truth(*(changed.get(n, v) for n, v in zip(_STEPS_ARGS, c)), acting=acting)
                     for c in STEPS_CASES])
    if matches(eval_episodes=0):
        return graded("steps/eval", "your runs take more steps than the budget allows: something costs time that "
                      "your sum leaves out", "count the evaluations too: the one at step 0 and one every eval_freq "
                      "steps, each of eval_episodes episodes of T steps, each step an env step and an action")
    if matches(start_steps=0):
        return graded("steps/warmup", "try a budget that ends before the random start steps are over",
                      "during the start steps there are no updates: a step costs an env step and an action only")
    if matches(t_act=0.0) or matches(acting=False):
        return graded("steps/acting", "try a case where updates and evaluation actions are free",
                      "every step of the run costs an env step and an exploring action")
    return graded("steps/other", "check one case by hand: put your S into the sum of the section above and compare "
                  "with the budget", "the cost grows with S; the answer is the largest S whose cost is within the "
                  "budget (a bisection on the sum, or the sum solved for S piece by piece)")


def check_stacked_linear(fn) -> bool:
    """Notebook 07, exercise C: fn(x (S, B, i), weight (S, o, i), bias (S, o)) -> (S, B, o), seed s
    computing F.linear(x[s], weight[s], bias[s]); compared with that loop."""
    import torch
    import torch.nn.functional as F
    g = torch.Generator().manual_seed(7)
    S, B, i, o = 3, 5, 4, 2
    x, w, b = torch.randn(S, B, i, generator=g), torch.randn(S, o, i, generator=g), torch.randn(S, o, generator=g)
    truth = torch.stack([F.linear(x[s], w[s], b[s]) for s in range(S)])
    try:
        got = _call(fn, x, w, b)
        no_bias = _call(fn, x, w, torch.zeros_like(b))
        # What a loop over the seeds does, wherever it hides (a for, map, a comprehension, a function it calls):
        # its number of kernel calls grows with S.  One batched call runs as many at S = 2 as at S = 16.
        calls = [_kernel_calls(fn, *(torch.randn(n, B, i), torch.randn(n, o, i), torch.randn(n, o))) for n in (2, 16)]
    except _Raised as e:
        return not_yet(str(e))
    if _loops(fn) or calls[1] > calls[0]:
        return not_yet("no Python loop over the seeds: the point is one call for all of them "
                       f"(your function runs {calls[0]} kernel calls for 2 seeds and {calls[1]} for 16)")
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
CHECKERS = (check_episode_end_targets, check_steps_within, check_stacked_linear,)
