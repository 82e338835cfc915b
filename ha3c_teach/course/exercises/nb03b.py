"""Notebook 03b's exercise checkers (see common.py for what every checker does).

Hints are graded (common.graded): the first wrong try with a mistake gets a nudge (where to
look), the same mistake again a more specific hint (what is wrong); none prints the answer.
"""
from __future__ import annotations

from .common import NOT_ANSWERED, _call, _Raised, correct, graded, not_yet, unanswered


# ------------------------------------------------------------------ exercise A: TD3's target from its parts
TARGET_NUDGE = ("compare your target with y = r + gamma * not_done * min_i Q'_i(s', clip(mu'(s') + noise, -1, 1)) "
                "term by term, on a batch where not_done has zeros")


def _td3_agent(agent=None):
    """A private td3 agent whose target networks differ from the networks being trained."""
    import copy
    import torch
    if agent is None:
        from ...config import make_config
        from ...families import build_agent
        agent = build_agent(3, 1, make_config("td3", env_id="Pendulum-v1", hidden_dim=64), seed=7)
    agent = copy.deepcopy(agent)
    g = torch.Generator().manual_seed(11)
    with torch.no_grad():                     # move the trained networks away from their targets
        for net in (agent.actor, agent.critic):
            for p in net.parameters():
                p.add_(0.3 * torch.randn(p.shape, generator=g))
        for p in agent.actor_target.parameters():  # and the target actor near its bounds, so that mu'(s') plus
            p.add_(0.5 * torch.randn(p.shape, generator=g))    # the clipped noise leaves [-1, 1] and clamping matters
    return agent


def _target_batches(agent, batch=None):
    """(reward, next_window, not_done, noise, through_td_target) cases: the notebook's batch (when given)
    and made-up ones; the first noise of each is the agent's own draw, so that agent.td_target gives the truth."""
    import torch
    g = torch.Generator().manual_seed(5)
    d, A = agent.state_dim, agent.action_dim
    cases = []
    if batch is not None:
        _, _, reward, next_window, not_done = batch
        cases.append((reward.float(), next_window.float(), not_done.float()))
    for B in (64, 9):
        reward = torch.randn(B, 1, generator=g) * 3
        next_window = torch.randn(B, 1, d, generator=g)
        not_done = (torch.rand(B, 1, generator=g) > 0.3).float()
        not_done[0] = 0.0
        cases.append((reward, next_window, not_done))
    out = []
    for reward, next_window, not_done in cases:
        out.append((reward, next_window, not_done, None))                         # the agent's own noise
        c = agent.cfg.noise_clip                                                  # clipped, as the exercise promises
        big = (torch.randn(reward.shape[0], A, generator=g) * 3 * c).clamp(-c, c)  # still pushes a' past the bounds
        out.append((reward, next_window, not_done, big))
    return out


def _variants(agent, reward, next_window, not_done, noise) -> dict:
    """The typical wrong targets, built from the parts."""
    import torch
    s = next_window[:, -1]
    gamma = agent.cfg.gamma
    with torch.no_grad():
        def q(actor, critic, smooth=True, clamp=True):
            a = actor(s, None) + (noise if smooth else 0)
            return critic(s, a.clamp(-1, 1) if clamp else a, None, None)             # (B, 2)
        qt = q(agent.actor_target, agent.critic_target)
        return {
            "online": reward + not_done * gamma * q(agent.actor, agent.critic).min(-1, keepdim=True)[0],
            "online_actor": reward + not_done * gamma * q(agent.actor, agent.critic_target).min(-1, keepdim=True)[0],
            "online_critic": reward + not_done * gamma * q(agent.actor_target, agent.critic).min(-1, keepdim=True)[0],
            "done_flipped": reward + (1 - not_done) * gamma * qt.min(-1, keepdim=True)[0],
            "q1": reward + not_done * gamma * qt[:, :1],
            "mean": reward + not_done * gamma * qt.mean(-1, keepdim=True),
            "max": reward + not_done * gamma * qt.max(-1, keepdim=True)[0],
            "no_not_done": reward + gamma * qt.min(-1, keepdim=True)[0],
            "no_noise": reward + not_done * gamma * q(agent.actor_target, agent.critic_target, smooth=False).min(-1, keepdim=True)[0],
            "no_clamp": reward + not_done * gamma * q(agent.actor_target, agent.critic_target, clamp=False).min(-1, keepdim=True)[0],
            "no_gamma": reward + not_done * qt.min(-1, keepdim=True)[0],
        }


TARGET_HINTS = {
    "online": "the target reads the target networks (agent.actor_target, agent.critic_target), not the ones being trained",
    "online_actor": "the next action comes from the target actor (agent.actor_target), not the actor being trained",
    "online_critic": "the next value comes from the target critic (agent.critic_target), not the critic being trained",
    "done_flipped": "not_done is 1 while the episode goes on and 0 where it ended: it multiplies the next value as it is",
    "q1": "TD3 has two critic heads (critic_target returns (B, 2)); the target takes the smaller of the two",
    "mean": "the twin critics are combined by their minimum, not their mean: that is what curbs overestimation",
    "max": "the twin critics are combined by their minimum: the larger one is the overestimating one",
    "no_not_done": "where the episode ended (not_done = 0) there is no next value: multiply it by not_done",
    "no_noise": "target policy smoothing: the next action is mu'(s') plus the given noise",
    "no_clamp": "the smoothed next action must stay in the agent's action range: clamp it to [-1, 1]",
    "no_gamma": "the next value is discounted by gamma (agent.cfg.gamma)",
}


def check_td3_target(fn, agent=None, batch=None) -> bool:
    """Notebook 03b, exercise A: fn(agent, reward, next_window, not_done, noise) = TD3's target
    y = r + gamma * not_done * min_i Q'_i(s', clip(mu'(s') + noise, -1, 1)), shape (B, 1), for a
    td3-preset agent (no encoder, no value clipping), built from the agent's target networks.
    Compared with agent.td_target (its noise drawn from the agent's generator, handed to fn too)
    and with agent.clipped_target for noise that pushes actions past the bounds, on the
    notebook's batch (when given) and on made-up ones.  agent.td_target and
    agent.clipped_target are switched off while fn runs: the point is to build it."""
    import torch
    if agent is not None and (agent.cfg.encoder or agent.cfg.value_clipping):
        return not_yet("this exercise is for the td3 preset: make_agent('Pendulum-v1', 'td3')")
    agent = _td3_agent(agent)
    matched = {name: True for name in TARGET_HINTS}
    ok = True

    def refuse(*_, **__):
        raise RuntimeError("build the target from the agent's networks, not with agent.td_target or "
                           "agent.clipped_target")
    try:
        for reward, next_window, not_done, noise in _target_batches(agent, batch):
            B = reward.shape[0]
            if noise is None:                          # agent.td_target's own draw: the truth is td_target itself
                state = agent.generator.get_state()
                extremes = (agent.running_min, agent.running_max)
                truth = agent.td_target(reward, next_window, not_done)
                agent.generator.set_state(state)
                noise = agent.target_noise(B)
                agent.generator.set_state(state)
                agent.running_min, agent.running_max = extremes
            else:
                truth = agent.clipped_target(reward, next_window, not_done, noise, agent.q_min, agent.q_max)
            agent.td_target = agent.clipped_target = refuse
            try:
                got = _call(fn, agent, reward.clone(), next_window.clone(), not_done.clone(), noise.clone())
            finally:
                del agent.td_target, agent.clipped_target
            got = torch.as_tensor(got).detach().float()
            if got.shape != truth.shape:
                return graded("td3_target/shape", TARGET_NUDGE, f"one target per transition, shape {tuple(truth.shape)} "
                              f"like reward; got {tuple(got.shape)}")
            ok &= bool(torch.allclose(got, truth, atol=1e-4, rtol=1e-4))
            for name, alt in _variants(agent, reward, next_window, not_done, noise).items():
                matched[name] &= bool(torch.allclose(got, alt, atol=1e-4, rtol=1e-4))
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError, RuntimeError) as e:
        return not_yet(f"return a tensor of targets, shape (B, 1) ({type(e).__name__})")
    if ok:
        return correct("equal to agent.td_target and agent.clipped_target on every batch")
    for name, hit in matched.items():
        if hit:
            return graded(f"td3_target/{name}", TARGET_NUDGE, TARGET_HINTS[name])
    return graded("td3_target/other", TARGET_NUDGE, "more than one piece differs: build it step by step (s', the smoothed a', both "
                  "target Q heads, then y) and compare each step with the walk-through above")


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
    from ...lab import report
    groups = report.collect(runs)
    out = {}
    for preset in PRESETS_B:
        full, part = groups.get((FULL_ENV, preset)), groups.get((PARTIAL_ENV, preset))
        if full is None or part is None:
            raise ValueError(f"the runs hold no {preset} runs on both {FULL_ENV} and {PARTIAL_ENV}")
        diff, low, _ = report.difference_ci(full["final"], part["final"])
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
    letter = str(reason).strip().upper()[:1]
    if letter not in REASONS:
        return not_yet(f"reason is one letter: {', '.join(REASONS)}")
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


# ------------------------------------------------------------------ exercise C: reading the probe
PROBE_STATEMENTS = {
    "carried": "HA3C's state features z^s carry the hidden velocity: a linear read-out finds it on held-out episodes",
    "history_partial": "HA3C's N = 8 history numbers hold only part of the hidden velocity",
    "learnt": "training taught HA3C's history branch to compute the velocity",
    "used": "HA3C's actor uses the velocity it reads from these features",
}
LEARNT_MARGIN = 0.1


def probe_truths(r2: dict) -> dict:
    """What the probe shows, from its measured R^2: r2 has "ha3c" (trained HA3C's z^s) and "ha3c_untrained"
    (the same agent before training)."""
    return {"carried": "shown" if r2["ha3c"] > 0.5 else "not shown",
            "history_partial": "not shown",                   # a linear read-out bounds what is there from below
            "learnt": "shown" if r2["ha3c"] - r2["ha3c_untrained"] > LEARNT_MARGIN else "not shown",
            "used": "not shown"}                              # a read-out says what is there, not what is used


def check_probe_reading(answers, r2) -> bool:
    """Notebook 03b, exercise C: answers = {statement: "shown" or "not shown"} for each of
    PROBE_STATEMENTS, judged from the measured R^2 values `r2` (see probe_truths)."""
    if unanswered(answers):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answers, dict) or set(answers) != set(PROBE_STATEMENTS):
        return not_yet(f"answers is a dict with the keys {', '.join(PROBE_STATEMENTS)}")
    words = {k: str(v).strip().lower() for k, v in answers.items()}
    if any(w in ("?", "...", "") for w in words.values()):
        return not_yet(NOT_ANSWERED)
    if any(w not in ("shown", "not shown") for w in words.values()):
        return not_yet('each answer is "shown" or "not shown"')
    truth = probe_truths(r2)
    wrong = [k for k in PROBE_STATEMENTS if words[k] != truth[k]]
    if not wrong:
        return correct("all four")
    hints = {"carried": "compare the read-out's R^2 from HA3C's z^s with 0 (no better than the mean) and 1 (exact)",
             "history_partial": "a linear probe finds what a linear read-out can decode; the raw window determines "
                                "theta_dot through (theta_t - theta_(t-1)) / dt, yet what R^2 does its linear read-out get?",
             "learnt": "compare the trained agent's R^2 with the untrained agent's: what would training have added?",
             "used": "a read-out says what the features hold; would the actor's actions change if that direction "
                     "were removed? The probe did not test that"}
    k = wrong[0]
    return graded(f"probe_reading/{k}", f"{len(wrong)} of the 4 statements judged otherwise than the measurements "
                  "say: reread the table of R^2 values", hints[k])


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_td3_target, check_partial_prediction, check_probe_reading)
