"""Studying the encoders f and g on their own, away from the actor-critic (notebook 03).

Collect transitions from an env into k-order replay buffers (separate episodes for
training and held-out data), then train f and g with eq. 1, or with a
target-independent probe: predicting the standardised next state from
z^{s_{k,t}, a_t}.  The probe makes encoders comparable: in eq. 1 each encoder
defines its own target f(s_{k,t+1}), so its loss values are not comparable
across architectures.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ..config import Config
from ..envs import ActionScaler, make_env
from ..nets import Encoder
from ..replay import KOrderReplay


def collect(env_id: str, steps: int, k: int, seed: int = 0) -> KOrderReplay:
    """`steps` transitions of uniformly random actions into a k-order buffer (uniform sampling)."""
    env = make_env(env_id)
    scaler = ActionScaler(env.action_space)
    d, A = env.observation_space.shape[0], env.action_space.shape[0]
    rb = KOrderReplay(d, A, k, capacity=2 * steps + 10, lap=False, seed=seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        a = rng.uniform(-1, 1, A).astype(np.float32)
        nxt, r, term, trunc, _ = env.step(scaler.to_env(a))
        rb.add(obs, a, r, nxt, term, trunc)
        obs = env.reset()[0] if (term or trunc) else nxt
    return rb


def all_transitions(rb: KOrderReplay):
    """Every stored transition, in storage order: the same tuple as `sample`."""
    return rb.transitions(rb.sampleable_rows())


class StateProbe(nn.Module):
    """f and g followed by a linear read-out of the next state: s_{t+1} ~ W z^{s_{k,t}, a_t}."""

    def __init__(self, state_dim: int, action_dim: int, cfg: Config):
        super().__init__()
        self.encoder = Encoder(state_dim, action_dim, cfg)
        self.readout = nn.Linear(cfg.zs_dim, state_dim)

    def forward(self, window, action):
        """The predicted next state, (B, d), from a window and an action."""
        return self.readout(self.encoder.zsa(self.encoder.zs(window), action))


def train(train_rb: KOrderReplay, test_rb: KOrderReplay, cfg: Config, target: str = "state", steps: int = 1000,
          batch_size: int = 256, seed: int = 0, eval_every: int = 100) -> dict:
    """Train the encoders of `cfg` on `train_rb` and track train and held-out loss.

    target = "latent": eq. 1, || g(f(s_{k,t}), a_t) - sg(f(s_{k,t+1})) ||^2.
    target = "state":  || W g(f(s_{k,t}), a_t) - standardised s_{t+1} ||^2.
    Returns {"step", "train", "test"} lists (losses on the full train / test sets)."""
    if cfg.window != train_rb.k:
        raise ValueError(f"the buffer holds windows of {train_rb.k} states but the config needs {cfg.window}")
    torch.manual_seed(seed)
    d, A = train_rb.state.shape[1], train_rb.action.shape[1]
    probe = StateProbe(d, A, cfg)
    opt = torch.optim.Adam(probe.parameters(), lr=cfg.encoder_lr)
    full_train, full_test = all_transitions(train_rb), all_transitions(test_rb)
    mean = full_train[3][:, -1].mean(0)
    std = full_train[3][:, -1].std(0) + 1e-6

    def loss_on(batch):
        w, a, _, w2, _ = batch
        if target == "latent":
            enc = probe.encoder
            with torch.no_grad():
                z_next = enc.zs(w2)
            return F.mse_loss(enc.zsa(enc.zs(w), a), z_next)              # eq. 1
        return F.mse_loss(probe(w, a), (w2[:, -1] - mean) / std)

    g = torch.Generator().manual_seed(seed)
    n = full_train[0].shape[0]
    log = {"step": [], "train": [], "test": []}
    for step in range(1, steps + 1):
        idx = torch.randint(0, n, (batch_size,), generator=g)
        loss = loss_on(tuple(x[idx] for x in full_train))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % eval_every == 0 or step == steps:
            with torch.no_grad():
                log["step"].append(step)
                log["train"].append(float(loss_on(full_train)))
                log["test"].append(float(loss_on(full_test)))
    return log


def compare(env_id: str, configs: dict, n_train: int = 3000, n_test: int = 3000, steps: int = 1000,
            target: str = "state", seed: int = 0, **train_kwargs) -> dict:
    """Train each named Config's encoders on the same random-action transitions
    (train and held-out episodes from different env seeds); {name: log of `train`}."""
    buffers, out = {}, {}
    for name, cfg in configs.items():
        if cfg.window not in buffers:
            buffers[cfg.window] = (collect(env_id, n_train, cfg.window, seed=seed),
                                   collect(env_id, n_test, cfg.window, seed=seed + 1))
        out[name] = train(*buffers[cfg.window], cfg, target=target, steps=steps, seed=seed, **train_kwargs)
    return out
