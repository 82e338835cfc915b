"""Many seeds in one process: S independent agents whose updates run as one stacked update.

Each seed keeps its own agent, replay, environment, generators and optimisers, so it
computes what its separate run computes.  What changes is how the work is laid out:

* **Stacked weights.**  For every network, the S agents' parameters live in one tensor of
  shape (S, ...); each agent's own parameters are views into it (`Stacked.__init__`), so
  acting, evaluation, target refreshes, checkpoints and save/load work on each agent as
  before.
* **One update for all.**  `HA3C._update` runs once with a `Stacked` runner instead of
  `agent.OneAgent`: each loss is `torch.func.vmap` of the agent's own loss method over the
  seed axis (`torch.func.functional_call` swaps in the stacked weights), so one batched
  matmul replaces S matmuls.  The gradient of the sum of the S losses is each seed's own
  gradient; each seed's optimiser then takes its step on its slice.
* **Lock step** (`train_seeds`).  Every seed does its env steps and evaluations on its own
  and waits when it owes an update; when all owe one, one stacked update serves them all.
  Each seed still sees its events in its own order, so the interleaving changes nothing in
  its results (tests/test_multiseed.py compares them with separate runs).

The SAC family and the LSTM history have no stacked path (torch.func has no batching rule
for nn.LSTM, and SAC samples inside its losses); their seeds run one after the other in
the same process, with the same results.
"""
from __future__ import annotations

import time

import torch
import torch.nn as nn
from torch.func import functional_call, vmap

from ..agent import HA3C


def can_stack(cfg) -> str | None:
    """None when agents of this config can be stacked, else why not (one line)."""
    if cfg.agent != "td7":
        return f"agent={cfg.agent!r} has no stacked update (only the TD3/TD7/HA3C family has)"
    if cfg.history == "lstm":
        return "the LSTM history has no stacked update (torch.func cannot batch nn.LSTM)"
    return None


class _Calls(nn.Module):
    """The networks of one agent as one module whose forward calls one of the agent's own
    methods by name, so `functional_call` can run that method with other weights."""

    def __init__(self, agent: HA3C):
        super().__init__()
        for name in agent._NETS:
            if getattr(agent, name, None) is not None:
                self.add_module(name, getattr(agent, name))
        self.__dict__["agent"] = agent             # not a submodule: the agent is not an nn.Module

    def forward(self, method: str, *args):
        return getattr(self.agent, method)(*args)


class Stacked:
    """The runner of `HA3C._update` for S agents with one config (see the module docstring)."""

    # The networks each of the agent's loss methods reads: only their weights are swapped in
    # (swapping costs time per tensor).  A network missing here would be read with seed 0's
    # weights for every seed, which tests/test_multiseed.py would catch.
    READS = {"encoder_loss": ("encoder",),
             "clipped_target": ("fixed_encoder_target", "actor_target", "critic_target"),
             "critic_loss": ("fixed_encoder", "critic"),
             "actor_loss": ("actor", "fixed_encoder", "critic")}

    def __init__(self, agents: list[HA3C]):
        why = can_stack(agents[0].cfg)
        if why:
            raise ValueError(why)
        if any(a.cfg != agents[0].cfg for a in agents):
            raise ValueError("stacked agents need one config")
        self.agents = tuple(agents)
        self.calls = _Calls(agents[0])
        self.params: dict[str, torch.Tensor] = {}          # "critic.layers.0.weight" -> (S, ...)
        with torch.no_grad():
            for key, p in self.calls.named_parameters():
                net, _, rest = key.partition(".")
                own = [getattr(a, net).get_parameter(rest) for a in agents]
                stacked = torch.stack([q.detach() for q in own])          # (S, ...)
                for i, q in enumerate(own):
                    q.data = stacked[i]                                  # the agent's weights: a view
                self.params[key] = stacked.requires_grad_(p.requires_grad)
        # Which stacked tensors each optimiser trains, in its own parameter order.
        self.opt_keys = {}
        for opt, net in (("encoder_opt", "encoder"), ("critic_opt", "critic"), ("actor_opt", "actor")):
            if getattr(agents[0], net, None) is not None:
                self.opt_keys[opt] = [f"{net}.{k}" for k, _ in getattr(agents[0], net).named_parameters()]

    # ------------------------------------------------------ the runner's three methods
    def loss(self, name: str, *args):
        """vmap of agent.<name>(*args) over the seed axis: every tensor in args and every
        output has a leading axis of size S."""
        absent = []                                       # outputs that are None (no encoder: z^s)
        nets = self.READS[name]
        params = {k: v for k, v in self.params.items() if k.partition(".")[0] in nets}

        def one(params, *xs):
            out = functional_call(self.calls, params, (name, *xs))
            if not isinstance(out, tuple):
                return out
            absent[:] = [i for i, o in enumerate(out) if o is None]
            return tuple(torch.zeros(()) if o is None else o for o in out)
        out = vmap(one, in_dims=(0, *(None if x is None else 0 for x in args)))(params, *args)
        return tuple(None if i in absent else o for i, o in enumerate(out)) if isinstance(out, tuple) else out

    def target(self, reward, next_window, not_done) -> torch.Tensor:
        """`HA3C.td_target` for each seed: its own noise from its own generator, its own bounds."""
        B = reward.shape[1]
        noise = torch.stack([a.target_noise(B) for a in self.agents])          # (S, B, A)
        q_min = torch.tensor([a.q_min for a in self.agents], device=reward.device)   # (S,)
        q_max = torch.tensor([a.q_max for a in self.agents], device=reward.device)
        target = self.loss("clipped_target", reward, next_window, not_done, noise, q_min, q_max)   # (S, B, 1)
        lows, highs = target.amin((1, 2)).tolist(), target.amax((1, 2)).tolist()       # one sync for all seeds
        for a, lo, hi in zip(self.agents, lows, highs):
            a.track_targets(lo, hi)
        return target

    def step(self, opt: str, loss: torch.Tensor) -> list[float]:
        """Each seed's optimiser step on its own loss; loss: (S,) -> the S loss values."""
        keys = self.opt_keys[opt]
        grads = torch.autograd.grad(loss.sum(), [self.params[k] for k in keys])   # seed i's rows: d loss_i
        for i, agent in enumerate(self.agents):
            optimizer = getattr(agent, opt)
            for p, g in zip((p for group in optimizer.param_groups for p in group["params"]), grads):
                p.grad = g[i].contiguous()      # a fused Adam step reads a grad with other strides wrongly
            optimizer.step()
            optimizer.zero_grad(set_to_none=True)
        torch.clear_autocast_cache()                      # as in HA3C.optimizer_step
        return loss.detach().tolist()

    # ----------------------------------------------------------------- training
    def train_step(self, replays) -> list[dict]:
        """`HA3C.train_step` for every seed at once: each samples its own batch; -> S infos."""
        batches = [r.sample(a.cfg.batch_size) for a, r in zip(self.agents, replays)]
        batch = tuple(torch.stack(parts) for parts in zip(*batches))           # each (S, B, ...)
        with self.agents[0].autocast:
            info = self.agents[0]._update(batch, self)
        infos = []
        for i, replay in enumerate(replays):
            one = {k: (v[i] if isinstance(v, (list, torch.Tensor)) else v) for k, v in info.items()}
            replay.update_priority(one["priority"])
            if one["targets_updated"] and self.agents[i].cfg.target_update == "hard":
                replay.reset_max_priority()
            infos.append(one)
        return infos


def train_seeds(trainers, progress: bool = True, stack: bool = True) -> dict:
    """Run the Trainers (one per seed, same config) to their ends in lock step, one stacked
    update for all seeds that owe one (see the module docstring).  stack=False (or a config
    without a stacked path) runs each seed's updates on its own, in the same order.

    The seeds' resumable states are saved together (every save_every env steps of the
    furthest seed, and on a stop), so that a resumed run starts in lock step again.  A seed
    whose loss turns non-finite stops (its run.json says so); the others go on without it.
    Returns counts: updates done, how many of them stacked, seeds stopped on a non-finite loss."""
    from tqdm.auto import tqdm
    from ..loop import NonFiniteLoss
    why = can_stack(trainers[0].cfg) if stack else "stacking off"
    runner = Stacked([t.agent for t in trainers]) if why is None and len(trainers) > 1 else None
    bar = tqdm(total=sum(t.steps for t in trainers), initial=sum(t.t for t in trainers), disable=not progress,
               unit="step", mininterval=2.0, desc=f"{trainers[0].preset} {trainers[0].env_id} x{len(trainers)} seeds")
    seeds = ", ".join(str(t.seed) for t in trainers)
    save_every = trainers[0].save_every
    counts = {"updates": 0, "stacked": 0, "non_finite": []}
    begun = []

    def guarded(t, fn, *args):
        try:
            return fn(*args)
        except NonFiniteLoss:                      # t is marked stopped and its run.json written
            counts["non_finite"].append(t.seed)
            return False

    t0 = time.perf_counter()
    try:
        for t in trainers:
            t.layout = f"{len(trainers)} seeds in one process ({seeds})"
            t.handle_signals, t.save_every = False, 0          # stops and saves are taken here, for all seeds at once
            t.begin()
            begun.append(t)
        while True:
            for t in trainers:                     # each seed runs until it owes an update or is done
                while t.pending_updates == 0 and not t.stopped:
                    before = t.t
                    more = guarded(t, t.advance)
                    bar.update(t.t - before)
                    if not more:
                        break
            live = [t for t in trainers if not t.stopped]
            if any(t._stop_requested for t in trainers):       # a stop: every seed saves where it is
                for t in live:
                    if not t._stop_requested:
                        t.request_stop()
                    t.safe_point()
                break
            owing = [t for t in live if t.pending_updates > 0]
            if not owing:
                break
            before = sum(t.agent.training_steps for t in owing)
            if runner is not None and len(owing) == len(trainers) and len({t.agent.training_steps for t in owing}) == 1:
                for t in owing:                    # what Trainer._update_once does around the agent's update
                    t.tracker.before_training_step(t.agent.training_steps)
                for t, info in zip(owing, runner.train_step([t.replay for t in owing])):
                    guarded(t, t.apply_update, info)
                counts["stacked"] += len(owing)
            else:                                  # the tail of a run (some seeds done), or no stacked path
                for t in owing:
                    guarded(t, t.advance)
            counts["updates"] += sum(t.agent.training_steps for t in owing) - before
            if save_every and any(t.out is not None and t.t - t._last_save >= save_every for t in live):
                for t in live:
                    if t.out is not None and not t.stopped:
                        t.save_state()
    except BaseException:
        bar.close()
        for t in begun:
            t.save_every = save_every
            t.end(save=False)
        raise
    bar.close()
    for t in trainers:
        t.save_every = save_every
        t.layout += (f", stacked updates ({counts['stacked']} of the {counts['updates']} updates of its last session)"
                     if runner is not None else ", updates one seed after the other")
        if not (t.stopped or "").startswith("non-finite"):
            t.end()
        else:
            t.end(save=False)
    if progress:
        rate = counts["updates"] / max(time.perf_counter() - t0, 1e-9)
        print(f"{len(trainers)} seeds: {rate:.1f} updates/s in all, {counts['stacked']} of {counts['updates']} stacked")
    return counts


def seed_bytes(env_id: str, cfg) -> int:
    """About how many bytes one seed of a many-seeds run holds: its networks with their gradients
    and Adam states (four copies of each trainable weight) and its replay buffer, full."""
    from ..envs import make_env
    from ..families import build_agent
    env = make_env(env_id)
    d, A = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    agent = build_agent(d, A, cfg, device="cpu", seed=0)
    nets = sum(t.numel() * t.element_size() for name in agent._NETS if getattr(agent, name, None) is not None
               for t in getattr(agent, name).state_dict().values())
    replay = cfg.buffer_size * ((d + A + 2 + (1 if cfg.lap else 0)) * 4 + 8)       # rows of floats, and ep_pos
    return 4 * nets + replay


def check_seeds_fit(env_id: str, cfg, n: int, memory: int | None = None) -> int:
    """Refuse, in one line, `n` seeds that would not fit in this machine's memory; returns the estimate."""
    import os
    need = n * seed_bytes(env_id, cfg)
    if memory is None:
        try:
            memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (AttributeError, ValueError, OSError):
            return need                                   # unknown memory: no bound
    if need > 0.8 * memory:
        raise ValueError(f"--seeds: {n} seeds need about {need / 2**30:.1f} GiB ({need / n / 2**20:.0f} MiB each: "
                         f"networks, optimiser states, a replay of {cfg.buffer_size:,d} rows) and this machine has "
                         f"{memory / 2**30:.1f} GiB; give fewer seeds, or a smaller --buffer-size")
    return need
