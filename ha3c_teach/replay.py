"""k-order LAP replay (paper §4.2; LAP: Fujimoto, Meger & Precup, 2020).

Storage: a ring of C rows, one row per *state*.  Row i holds s_i, its position
in the episode, and -- when s_i is the start of a stored transition -- a_i, r_i,
not_done_i; s_{i+1} is row i+1.  Windows s_{k,t} and s_{k,t+1} are built by index
(`history.gather_windows`), so memory per transition does not grow with k.

Each episode costs one extra row (its last next-state has no transition).

Priorities (LAP): p_i = max(|delta_1|, |delta_2|).clamp(min=P_m)^alpha; a new
transition gets the current max priority; sampling is proportional to p, with no
importance weights; `reset_max_priority` (called at each target update) sets the
max priority to the largest one stored.  A priority of 0 marks a row that must
not be sampled: a terminal next-state, the newest state of an unfinished
episode, or an old row whose history has been overwritten.  With `lap=False`
every valid row has priority 1, i.e. uniform replay.
"""
from __future__ import annotations

import numpy as np
import torch

from .history import gather_windows
from .seeding import stream_seed


class KOrderReplay:
    """The k-order LAP replay buffer (section 4.2): each state stored once with its position in its episode,
    windows s_{k,t} built by index and zero-padded, sampling by priority."""
    def __init__(self, state_dim: int, action_dim: int, k: int, capacity: int = 1_000_000,
                 lap: bool = True, device: str | torch.device = "cpu", seed: int = 0):
        if capacity <= k + 1:
            raise ValueError(f"replay capacity {capacity} must exceed k + 1 = {k + 1}")
        self.k, self.capacity, self.lap, self.device = k, capacity, lap, torch.device(device)
        C = capacity
        self.state = torch.zeros(C, state_dim, device=self.device)
        self.action = torch.zeros(C, action_dim, device=self.device)
        self.reward = torch.zeros(C, 1, device=self.device)
        self.not_done = torch.zeros(C, 1, device=self.device)
        self.ep_pos = torch.zeros(C, dtype=torch.long, device=self.device)
        self.priority = torch.zeros(C, device=self.device)
        self.max_priority = 1.0
        self.head = 0            # next row to write
        self.rows_written = 0    # total rows ever written
        self.open_row = -1       # row of the newest state of the running episode, -1 between episodes
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(stream_seed(seed, "replay"))     # its own stream (seeding.py)
        self.last_idx: torch.Tensor | None = None

    # ------------------------------------------------------------------ writing
    def _write_state(self, s, pos: int) -> int:
        row = self.head
        self.state[row] = torch.as_tensor(s, dtype=torch.float32, device=self.device)
        self.ep_pos[row] = pos
        self.priority[row] = 0.0
        # Rows just after `row` are now the oldest; their windows reached back into
        # the row we overwrote, so they can no longer be sampled faithfully.
        if self.rows_written >= self.capacity:
            after = (row + 1 + torch.arange(self.k, device=self.device)) % self.capacity
            self.priority[after] = 0.0
        self.head = (row + 1) % self.capacity
        self.rows_written += 1
        return row

    def add(self, state, action, reward: float, next_state, terminated: bool, truncated: bool) -> None:
        """Store one transition (s_t, a_t, r_t, s_{t+1}); `action` is in [-1, 1].

        not_done = 1 - terminated: a time-limit truncation still bootstraps, but
        either end closes the episode, so no later window reaches across it.
        While an episode is open, `state` must be the `next_state` of the previous
        add (it is stored once, already); anything else is refused.
        """
        if self.open_row < 0:
            self.open_row = self._write_state(state, 0)
        elif not torch.equal(self.state[self.open_row],
                             torch.as_tensor(state, dtype=torch.float32, device=self.device).reshape(-1)):
            # docs/decisions.md D11.  The episode is still open, so s_t is the s_{t+1} stored by the last add.  Another
            # state means a missed episode end: storing it would chain two episodes.
            raise ValueError("add(state=...) is not the next_state of the previous add, but that episode is still "
                             "open: pass terminated or truncated=True at each episode end, or call end_episode()")
        row = self.open_row
        self.action[row] = torch.as_tensor(action, dtype=torch.float32, device=self.device)
        self.reward[row] = float(reward)
        self.not_done[row] = 0.0 if terminated else 1.0
        next_row = self._write_state(next_state, int(self.ep_pos[row]) + 1)
        self.priority[row] = self.max_priority if self.lap else 1.0
        self.open_row = -1 if (terminated or truncated) else next_row

    def end_episode(self) -> None:
        """Close the running episode without a final transition (e.g. on a reset)."""
        self.open_row = -1

    @property
    def size(self) -> int:
        """Rows that hold a stored state (at most the capacity)."""
        return min(self.rows_written, self.capacity)

    def __len__(self) -> int:
        """Number of transitions that can be sampled."""
        return int((self.priority > 0).sum())

    # ----------------------------------------------------------------- sampling
    def sample(self, batch_size: int):
        """Returns (s_{k,t}, a_t, r_t, s_{k,t+1}, not_done), shapes
        (B, k, d), (B, A), (B, 1), (B, k, d), (B, 1)."""
        csum = torch.cumsum(self.priority[: self.size], 0)
        total = csum[-1]
        if total <= 0:
            raise RuntimeError("the replay buffer holds no complete transition yet")
        u = torch.rand(batch_size, generator=self.generator, device=self.device) * total
        idx = torch.searchsorted(csum, u, right=True).clamp_(max=self.size - 1)
        self.last_idx = idx
        return self.transitions(idx)

    def transitions(self, idx: torch.Tensor):
        """The stored transitions at rows idx, as (s_{k,t}, a_t, r_t, s_{k,t+1}, not_done)."""
        nxt = (idx + 1) % self.capacity
        return (gather_windows(self.state, self.ep_pos, idx, self.k), self.action[idx], self.reward[idx],
                gather_windows(self.state, self.ep_pos, nxt, self.k), self.not_done[idx])

    def sampleable_rows(self) -> torch.Tensor:
        """Rows holding a complete transition whose windows are intact (priority > 0)."""
        return torch.nonzero(self.priority[: self.size] > 0).squeeze(1)

    # --------------------------------------------------------------- priorities
    def update_priority(self, priority: torch.Tensor) -> None:
        """Set the priorities of the last sampled batch; priority: (B,)."""
        if not self.lap:
            return
        priority = priority.reshape(-1).detach().to(self.priority.dtype)
        self.priority[self.last_idx] = priority
        self.max_priority = max(float(priority.max()), self.max_priority)

    def reset_max_priority(self) -> None:
        """At each target update: max priority <- the largest priority stored."""
        if self.lap and self.size > 0:
            self.max_priority = float(self.priority[: self.size].max())

    def bytes_per_transition(self) -> float:
        """Memory of one stored transition (all tensors over the capacity)."""
        tensors = (self.state, self.action, self.reward, self.not_done, self.ep_pos, self.priority)
        return sum(t.element_size() * t.nelement() for t in tensors) / self.capacity

    def state_dict(self) -> dict:
        """Every tensor, the counters and the generator, for an exact resume."""
        return {"state": self.state, "action": self.action, "reward": self.reward, "not_done": self.not_done,
                "ep_pos": self.ep_pos, "priority": self.priority,
                "scalars": torch.tensor([self.max_priority, self.head, self.rows_written, self.open_row], dtype=torch.float64),
                "generator": self.generator.get_state()}

    def load_state_dict(self, d: dict) -> None:
        """Restore what `state_dict` saved."""
        for name in ("state", "action", "reward", "not_done", "ep_pos", "priority"):
            getattr(self, name).copy_(d[name])
        mp, head, written, open_row = d["scalars"].tolist()
        self.max_priority, self.head, self.rows_written, self.open_row = mp, int(head), int(written), int(open_row)
        self.generator.set_state(d["generator"])
