"""The k-order state trajectory s_{k,t} = (s_{t-k+1}, ..., s_t)  (paper §4.1).

For t < k the missing states are zero vectors.  A window never reaches into the
previous episode (docs/decisions.md D1): every stored state carries its position in its episode
(`ep_pos`, 0 for the first state), and row t-o of a window is real only when
ep_pos[t] >= o.

`gather_windows` is the one piece of index arithmetic used everywhere: the
replay buffer calls it on its ring of stored states, and `RollingWindow` (the
acting loop) calls it on a ring of the last k states.
"""
from __future__ import annotations

import torch


def gather_windows(states: torch.Tensor, ep_pos: torch.Tensor, idx: torch.Tensor, k: int) -> torch.Tensor:
    """Build s_{k,t} for each index in `idx` from a ring of stored states.

    states: (C, d) ring of states, each stored once.
    ep_pos: (C,) int, position of each stored state in its episode.
    idx:    (B,) int, ring rows of the current states s_t.
    returns (B, k, d): oldest first, s_t last; rows before the episode start are 0.
    """
    C = states.shape[0]
    offsets = torch.arange(k - 1, -1, -1, device=states.device)          # (k,) = k-1, ..., 0
    rows = (idx.unsqueeze(1) - offsets) % C                              # (B, k) wraps around the ring
    valid = ep_pos[idx].unsqueeze(1) >= offsets                          # (B, k) same episode only
    return states[rows] * valid.unsqueeze(-1).to(states.dtype)           # (B, k, d)


class RollingWindow:
    """The acting loop's s_{k,t}: push each observation, reset at each episode start."""

    def __init__(self, k: int, state_dim: int, device: str | torch.device = "cpu"):
        self.k = k
        self.states = torch.zeros(k, state_dim, device=device)
        self.ep_pos = torch.zeros(k, dtype=torch.long, device=device)
        self.head = -1          # ring row of the latest state
        self.pos = -1           # its position in the episode

    def reset(self, obs) -> torch.Tensor:
        """Start a new episode with its first observation; returns s_{k,0}, shape (k, d)."""
        self.pos = -1
        return self.push(obs)

    def push(self, obs) -> torch.Tensor:
        """Append s_t; returns s_{k,t}, shape (k, d)."""
        self.head = (self.head + 1) % self.k
        self.pos += 1
        self.states[self.head] = torch.as_tensor(obs, dtype=self.states.dtype, device=self.states.device)
        self.ep_pos[self.head] = self.pos
        return self.current()

    def state_dict(self) -> dict:
        """The window's states and positions, for resume."""
        return {"states": self.states.clone(), "ep_pos": self.ep_pos.clone(), "head": self.head, "pos": self.pos}

    def load_state_dict(self, d: dict) -> None:
        """Restore what `state_dict` saved."""
        if tuple(d["states"].shape) != tuple(self.states.shape):
            raise ValueError(f"window state of shape {tuple(d['states'].shape)} does not fit a window of shape "
                             f"{tuple(self.states.shape)}")
        self.states.copy_(d["states"])
        self.ep_pos.copy_(d["ep_pos"])
        self.head, self.pos = int(d["head"]), int(d["pos"])

    def current(self) -> torch.Tensor:
        """The current window s_{k,t}, (k, d), zero-padded before the episode's first state."""
        if self.pos < 0:
            raise RuntimeError("RollingWindow.reset(obs) must be called at the start of each episode")
        idx = torch.tensor([self.head], device=self.states.device)
        return gather_windows(self.states, self.ep_pos, idx, self.k)[0]
