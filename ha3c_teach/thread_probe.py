"""Whether this CPU computes a run's update with the same bits at every thread count (docs/decisions.md D41).

A sharing run may change its thread count during the run (threads.py) only where that cannot change what it
computes.  Whether it can depends on the CPU's kernels as much as on the agent: a kernel that splits a sum across
threads adds in another order at another count.  So a run asks this CPU, once per process and configuration, before
its count may move: 2 x policy_freq updates of a fresh agent of the run's own sizes and config (`updates`: two actor
updates, which come every `policy_freq` training steps, and the critic's and encoder's between; the target refresh
and LAP's max-priority reset, a copy and a max, give the same bits at any count and are not reached), from one
start on one random replay, at 1 thread and at torch's default; the same bits for every tensor, or the run decides its count once
and keeps it (as the SAC family always does).  It takes a few seconds, and touches neither the run's agent nor any
global random stream.
"""
from __future__ import annotations

import copy
import functools
import json

import numpy as np
import torch

from . import threads
from .config import Config
from .families import build_agent
from .replay import KOrderReplay

TRANSITIONS = 600    # random transitions in the probe's replay (fewer than any warm-up: no OFE pre-training)


def updates(cfg: Config) -> int:
    """Updates compared per thread count: two actor updates (every `policy_freq`-th), the critic's and the
    encoder's in between.  Two updates alone miss the actor where policy_freq > 2 (HA3C's is 3), and the actor's
    gradient is where walker-run's sizes differ at 2 threads on an AMD EPYC."""
    return max(2, 2 * cfg.policy_freq)


def state_bytes(agent) -> list[bytes]:
    """Every tensor of the agent's state (networks, optimisers, counters), as bytes, in a fixed order."""
    out = []

    def walk(x):
        if torch.is_tensor(x):
            out.append(x.detach().cpu().contiguous().numpy().tobytes())
        elif isinstance(x, dict):
            for k in sorted(x, key=str):
                walk(x[k])
        elif isinstance(x, (list, tuple)):
            for v in x:
                walk(v)
    walk(agent.state_dict())
    return out


def weights_after(cfg: Config, state_dim: int, action_dim: int, counts: list[int]) -> list[list[bytes]]:
    """For each thread count: every tensor of a fresh agent (as bytes) after `updates(cfg)` updates at that count, all
    from one start and one replay."""
    cfg = Config.from_dict({**cfg.to_dict(), "batch_size": min(cfg.batch_size, TRANSITIONS // 2)})
    before = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        agent = build_agent(state_dim, action_dim, cfg, device="cpu", seed=0)
        rb = KOrderReplay(state_dim, action_dim, cfg.window, capacity=TRANSITIONS + 10, lap=cfg.lap, device="cpu",
                          seed=0)
        rng = np.random.default_rng(0)
        s = rng.normal(size=state_dim)
        for t in range(TRANSITIONS):
            s2 = rng.normal(size=state_dim)
            rb.add(s, rng.uniform(-1, 1, action_dim), float(rng.normal()), s2, False, t % 200 == 199)
            s = s2
        start = copy.deepcopy((agent.state_dict(), rb.state_dict(), torch.get_rng_state()))
        out = []
        try:
            for n in counts:
                agent.load_state_dict(start[0])
                rb.load_state_dict(start[1])
                torch.set_rng_state(start[2])
                torch.set_num_threads(n)
                for _ in range(updates(cfg)):
                    agent.train_step(rb)
                out.append(state_bytes(agent))
        finally:
            torch.set_num_threads(before)
    return out


@functools.lru_cache(maxsize=None)
def _same_bits(cfg_json: str, state_dim: int, action_dim: int, most: int) -> bool:
    one, many = weights_after(Config.from_dict(json.loads(cfg_json)), state_dim, action_dim, [1, most])
    return one == many


def same_bits_at_every_count(cfg: Config, state_dim: int, action_dim: int, device="cpu") -> bool:
    """True when `cfg`'s update gives the same bits at 1 thread and at torch's default on this CPU (always True off
    the CPU, and where torch's default is 1 thread: the count cannot move there)."""
    if torch.device(device).type != "cpu" or threads.DEFAULT <= 1:
        return True
    return _same_bits(json.dumps(cfg.to_dict(), sort_keys=True), state_dim, action_dim, threads.DEFAULT)
