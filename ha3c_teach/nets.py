"""The networks of HA3C (paper App. G, Pseudocode 1-3).

Shapes: B batch, k window length, d = state_dim, A = action_dim, Z = zs_dim.
A window s_{k,t} has shape (B, k, d), oldest state first, s_t last.
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from typing import TYPE_CHECKING

if TYPE_CHECKING:                                # nets sits below config: config validates with HISTORY_BRANCHES
    from .config import Config

CONV_KERNEL = 3  # Pseudocode 3: Conv2d kernel (3, state_dim) over the k-1 past states


def avg_l1_norm(x: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """AvgL1Norm(x) = x / mean(|x|) over the feature axis (TD7 §4.1)."""
    return x / x.abs().mean(-1, keepdim=True).clamp(min=eps)


def fp32_output(layer: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """layer(x) in fp32 even inside a bf16 autocast: the output layers (Q, and SAC's mean and
    log-std) stay fp32, so only the hidden layers' matmuls run in bf16 (docs/decisions.md D33).
    Without autocast it is layer(x)."""
    with torch.autocast(x.device.type, enabled=False):
        return layer(x.to(torch.promote_types(x.dtype, torch.float32)))   # bf16 -> fp32; fp64 stays fp64


# ----------------------------------------------------------------- history branches
# The part of f that reads s_{k,t}: a registry of small classes, one per variant.
# A branch says how many states it needs (`window(k)`, `min_k`), what the current-state
# layer reads (`current_input`), and what it adds beside it (`forward`, `out_features`
# numbers, or None).  A new branch is one class with @history_branch("name").
HISTORY_BRANCHES: dict[str, type] = {}


def history_branch(name: str):
    """Class decorator: register a history branch under `name` in HISTORY_BRANCHES."""
    def register(cls):
        cls.name = name
        HISTORY_BRANCHES[name] = cls
        return cls
    return register


class History(nn.Module):
    """Base: the current state s_t alone (No-Aug), nothing beside it."""
    min_k = 1
    help = ""

    def __init__(self, state_dim: int, cfg: Config):
        super().__init__()
        self.k, self.out_features, self.current_dim = cfg.k, 0, state_dim

    @staticmethod
    def window(k: int) -> int:
        """How many states s_{k,t} holds for this branch."""
        return k

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Raise a one-line ValueError when cfg cannot build this branch."""
        if cfg.k < cls.min_k:
            raise ValueError(f"k={cfg.k} is too small for --history {cls.name}: use k >= {cls.min_k}")

    def current_input(self, window: torch.Tensor) -> torch.Tensor:
        """What f's first layer reads of the window: s_t, (B, d)."""
        return window[:, -1]                                            # (B, d) = s_t

    def forward(self, window: torch.Tensor) -> torch.Tensor | None:
        """The compressed past, (B, N), or None for a branch without one."""
        return None


@history_branch("none")
class NoHistory(History):
    """No-Aug (paper §5.2) and TD7's own encoder: f sees s_t only."""
    help = "No-Aug: s_t alone"

    @staticmethod
    def window(k: int) -> int:
        """The window a config needs with this branch: 1 state."""
        return 1


@history_branch("cnn")
class CNNHistory(History):
    """HA3C: compresses s_{k-1,t-1} (B, k-1, d) to N numbers (Pseudocode 3, first four lines).

    Conv2d(1 -> C, kernel (3, d)) -> (B, C, k-3) -> global max and global mean over
    time, concatenated -> (B, 2C) -> Linear(2C, N) -> ELU -> AvgL1Norm -> (B, N).
    Decision D5 (docs/decisions.md): the pseudo-code's MaxPool2d((1,1)) is a no-op and
    Linear(128, 8) only fits 64 max + 64 mean features, as §4.1's text says; the
    global pools also keep the output size independent of k.
    """
    min_k = CONV_KERNEL + 1                   # decision D6: the kernel spans 3 past states
    help = "HA3C: a CNN compresses the k-1 past states to N numbers"

    def __init__(self, state_dim: int, cfg: Config):
        super().__init__(state_dim, cfg)
        self.out_features = cfg.N
        self.conv = nn.Conv2d(1, cfg.conv_channels, kernel_size=(CONV_KERNEL, state_dim), stride=1)
        self.compress = nn.Linear(2 * cfg.conv_channels, cfg.N)

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Refuse, in one line, a k below the CNN's kernel."""
        if cfg.k < cls.min_k:
            raise ValueError(f"k={cfg.k} is too small for the history CNN: its kernel spans {CONV_KERNEL} past states, "
                             f"so use k >= {cls.min_k} (or --history lstm/concat/none)")

    def past(self, window: torch.Tensor) -> torch.Tensor:
        """The past states s_{k-1,t-1}, (B, k-1, d)."""
        return window[:, :-1]                                           # (B, k-1, d) = s_{k-1,t-1}

    def feature_map(self, past: torch.Tensor) -> torch.Tensor:
        """(B, k-1, d) -> (B, C, k-3): one feature per kernel position in time.

        The Conv2d with a (3, d) kernel spans the whole state axis, so it is one matmul: each
        run of 3 consecutive states, flattened, times the C flattened kernels.  Same numbers
        as `self.conv(past.unsqueeze(1)).squeeze(-1)` (tests/test_history_branches.py), in
        one kernel call instead of a convolution, which is slow on CPUs at these sizes."""
        B, _, d = past.shape
        runs = past.unfold(1, CONV_KERNEL, 1)                           # (B, k-3, d, 3): run j = states j..j+2
        runs = runs.transpose(2, 3).reshape(B, -1, CONV_KERNEL * d)     # (B, k-3, 3d), kernel row-major
        kernels = self.conv.weight.reshape(self.conv.out_channels, -1)  # (C, 1, 3, d) -> (C, 3d)
        h = torch.addmm(self.conv.bias, runs.reshape(-1, CONV_KERNEL * d), kernels.t())   # (B*(k-3), C)
        return h.view(B, -1, self.conv.out_channels).transpose(1, 2)    # (B, C, k-3)

    def compress_past(self, past: torch.Tensor) -> torch.Tensor:
        """(B, k-1, d) -> (B, N): the feature map, global max and mean pooling over time, Linear, ELU, AvgL1Norm
        (D5)."""
        h = self.feature_map(past)                                      # (B, C, k-3)
        pooled = torch.cat([h.amax(-1), h.mean(-1)], dim=-1)            # (B, 2C)
        return avg_l1_norm(F.elu(self.compress(pooled)))                # (B, N)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        """The compressed past of the window, (B, N)."""
        return self.compress_past(self.past(window))


@history_branch("copy")
class CopyHistory(CNNHistory):
    """Copy-Aug (§5.2): the same CNN, fed s_t copied k-1 times instead of the past."""
    help = "Copy-Aug: the CNN sees s_t copied k-1 times"

    def past(self, window: torch.Tensor) -> torch.Tensor:
        """s_t copied k-1 times, (B, k-1, d), in place of the past."""
        s_t = window[:, -1]
        return s_t.unsqueeze(1).expand(-1, self.k - 1, -1)              # (B, k-1, d): s_t, ..., s_t


@history_branch("concat")
class ConcatHistory(History):
    """Raw concatenation: the k states flattened into the current-state layer, no CNN."""
    help = "the k states concatenated into f's first layer"

    def __init__(self, state_dim: int, cfg: Config):
        super().__init__(state_dim, cfg)
        self.current_dim = cfg.k * state_dim

    def current_input(self, window: torch.Tensor) -> torch.Tensor:
        """The whole window flattened, (B, k*d)."""
        return window.flatten(1)                                        # (B, k*d)


@history_branch("lstm")
class LSTMHistory(History):
    """HA3C-LSTM (paper H.4): an LSTM reads s_{k-1,t-1} oldest first (zero rows before the
    episode start included, as the CNN sees them); its last hidden state -> Linear(H, N)
    -> ELU -> AvgL1Norm -> (B, N).  H = lstm_hidden (not in the paper)."""
    min_k = 2
    help = "HA3C-LSTM: an LSTM compresses the k-1 past states to N numbers"

    def __init__(self, state_dim: int, cfg: Config):
        super().__init__(state_dim, cfg)
        self.out_features = cfg.N
        self.lstm = nn.LSTM(state_dim, cfg.lstm_hidden, batch_first=True)
        self.compress = nn.Linear(cfg.lstm_hidden, cfg.N)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        """(B, k, d) -> (B, N): the LSTM's last hidden state after s_{t-1}, Linear, ELU, AvgL1Norm."""
        _, (h, _) = self.lstm(window[:, :-1])                           # h: (1, B, H) after s_{t-1}
        return avg_l1_norm(F.elu(self.compress(h[-1])))                 # (B, N)


class StateEncoder(nn.Module):
    """f(s_{k,t}) = z^{s_{k,t}}  (Pseudocode 3, state encoder f), output (B, Z).

    The history branch (registry above, chosen by cfg.history) reads the window;
    s_t (or, for concat, the whole window) goes through Linear(., 256) -> ELU,
    uncompressed; the two are concatenated and
    Linear(256 [+N], 256) -> ELU -> Linear(256, Z) -> AvgL1Norm.
    """

    def __init__(self, state_dim: int, cfg: Config):
        super().__init__()
        h = cfg.hidden_dim
        self.history = HISTORY_BRANCHES[cfg.history](state_dim, cfg)
        self.current = nn.Linear(self.history.current_dim, h)          # L2 of Pseudocode 3
        self.mix = nn.Linear(h + self.history.out_features, h)         # L3
        self.out = nn.Linear(h, cfg.zs_dim)                             # L4

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        """z^s = f(s_{k,t}), (B, zs_dim), from the window (B, k, d)."""
        y = F.elu(self.current(self.history.current_input(window)))     # (B, 256)
        past = self.history(window)                                     # (B, N) or None
        if past is not None:
            y = torch.cat([past, y], dim=-1)                            # (B, N + 256)
        return avg_l1_norm(self.out(F.elu(self.mix(y))))                # (B, Z)


class StateActionEncoder(nn.Module):
    """g(z^s, a) = z^{s,a}  (Pseudocode 3): [a, z^s] -> 256 -> 256 -> Z, ELU, no norm."""

    def __init__(self, action_dim: int, cfg: Config):
        super().__init__()
        h, Z = cfg.hidden_dim, cfg.zs_dim
        self.net = nn.Sequential(nn.Linear(action_dim + Z, h), nn.ELU(), nn.Linear(h, h), nn.ELU(), nn.Linear(h, Z))

    def forward(self, zs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """z^{s,a} = g(z^s, a), (B, zs_dim)."""
        return self.net(torch.cat([action, zs], dim=-1))               # (B, Z)


class Encoder(nn.Module):
    """The pair (f, g) that eq. 1 trains together."""

    def __init__(self, state_dim: int, action_dim: int, cfg: Config):
        super().__init__()
        self.f = StateEncoder(state_dim, cfg)
        self.g = StateActionEncoder(action_dim, cfg)

    def zs(self, window: torch.Tensor) -> torch.Tensor:
        """z^s = f(window)."""
        return self.f(window)

    def zsa(self, zs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """z^{s,a} = g(z^s, a)."""
        return self.g(zs, action)


class Actor(nn.Module):
    """mu(z^s, s_t) -> a in [-1, 1]^A  (Pseudocode 2).

    x = AvgL1Norm(Linear(d, 256)(s_t)); [z^s, x] -> ReLU -> ReLU -> tanh.
    With encoder=False (plain TD3): s_t -> 256 -> 256 -> A, ReLU, tanh.
    """

    def __init__(self, state_dim: int, action_dim: int, cfg: Config):
        super().__init__()
        h = cfg.hidden_dim
        self.uses_z = cfg.encoder
        self.l0 = nn.Linear(state_dim, h) if self.uses_z else None
        first_in = cfg.zs_dim + h if self.uses_z else state_dim
        self.net = nn.Sequential(nn.Linear(first_in, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, action_dim), nn.Tanh())

    def forward(self, s_t: torch.Tensor, zs: torch.Tensor | None = None) -> torch.Tensor:
        """The action in [-1, 1], (B, A), from s_t and z^s (TD7's actor; plain TD3 without z)."""
        x = torch.cat([zs, avg_l1_norm(self.l0(s_t))], dim=-1) if self.uses_z else s_t
        return self.net(x)                                             # (B, A)


def tanh_gaussian_log_prob(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a|s) of a = tanh(u), u ~ N(mean, exp(log_std)), summed over action dims -> (B, 1).

    log pi(a|s) = sum_j [ log N(u_j; mean_j, std_j) - log(1 - tanh(u_j)^2) ]  (SAC, Haarnoja et al.
    2018, App. C), with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)): exact, and finite
    where tanh(u) rounds to +-1 (no eps needed)."""
    gauss = -0.5 * ((u - mean) / log_std.exp()).pow(2) - log_std - 0.5 * math.log(2 * math.pi)
    log_det = 2 * (math.log(2.0) - u - F.softplus(-2 * u))
    return (gauss - log_det).sum(-1, keepdim=True)


class GaussianActor(nn.Module):
    """pi(a | z^s, s_t): a tanh-squashed Gaussian for SAC (`sac.SACAgent`).

    The trunk of `Actor` with a Linear(256, 2A) head and no tanh: it gives the mean and the
    log-std of u; a = tanh(u).  With an encoder: x = AvgL1Norm(Linear(d, 256)(s_t));
    [z^s, x] -> ReLU -> ReLU -> (mean, log_std).  Without: s_t -> 256 -> 256 -> 2A, ReLU.
    log_std is clamped to [LOG_STD_MIN, LOG_STD_MAX] = [-20, 2], as in SAC's code
    (docs/decisions.md D20).
    """
    LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0

    def __init__(self, state_dim: int, action_dim: int, cfg: Config):
        super().__init__()
        h = cfg.hidden_dim
        self.uses_z = cfg.encoder
        self.l0 = nn.Linear(state_dim, h) if self.uses_z else None
        first_in = cfg.zs_dim + h if self.uses_z else state_dim
        self.net = nn.Sequential(nn.Linear(first_in, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, 2 * action_dim))

    def forward(self, s_t: torch.Tensor, zs: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """-> mean (B, A), log_std (B, A) of u, before the tanh."""
        x = torch.cat([zs, avg_l1_norm(self.l0(s_t))], dim=-1) if self.uses_z else s_t
        mean, log_std = fp32_output(self.net[-1], self.net[:-1](x)).chunk(2, dim=-1)   # (B, A) each, fp32
        return mean, log_std.clamp(self.LOG_STD_MIN, self.LOG_STD_MAX)

    def sample(self, s_t: torch.Tensor, zs: torch.Tensor | None, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """a = tanh(mean + std * eps), eps ~ N(0, I) from `generator` (reparameterised, so
        gradients flow into mean and std).  -> a (B, A), log pi(a|s) (B, 1)."""
        mean, log_std = self(s_t, zs)
        eps = torch.randn(mean.shape, generator=generator, device=mean.device)
        u = mean + log_std.exp() * eps
        return torch.tanh(u), tanh_gaussian_log_prob(u, mean, log_std)


class TwinLinear(nn.Module):
    """Two independent Linear layers evaluated in one batched matmul.

    weight (2, out, in), bias (2, out); input (2, B, in) or (B, in) shared by both
    heads -> (2, B, out).  Initialised from two nn.Linear layers, so a seed gives the
    same weights as two separate heads."""

    def __init__(self, in_features: int, out_features: int, layers: tuple[nn.Linear, nn.Linear] | None = None):
        super().__init__()
        layers = layers or (nn.Linear(in_features, out_features), nn.Linear(in_features, out_features))
        self.weight = nn.Parameter(torch.stack([l.weight.detach() for l in layers]))
        self.bias = nn.Parameter(torch.stack([l.bias.detach() for l in layers]).unsqueeze(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Both heads' layer at once: (B, in) shared or (2, B, in) per head -> (2, B, out)."""
        if x.dim() == 2:                                                   # shared input: (B, in)
            return self._shared(x, self.weight) + self.bias
        return torch.baddbmm(self.bias, x, self.weight.transpose(1, 2))    # (2, B, in) -> (2, B, out)

    @staticmethod
    def _shared(x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        """x (B, i) times both heads' weight (2, o, i) as one (B, i) @ (i, 2o) matmul -> (2, B, o)."""
        two, o, i = weight.shape
        y = x @ weight.reshape(two * o, i).t()                             # (B, 2o)
        return y.view(-1, two, o).transpose(0, 1)                          # (2, B, o)

    def forward_split(self, shared: torch.Tensor, own: torch.Tensor) -> torch.Tensor:
        """forward(cat([shared expanded to both heads, own], -1)) without building that input:
        shared (B, S) is the same for both heads, own (2, B, i - S) is each head's.  The shared
        part is one matmul for both heads, and when it needs no gradient (z^{s,a}, z^s from the
        fixed encoder in the critic's loss) its input gradient is not computed.  -> (2, B, out)."""
        S = shared.shape[-1]
        y = self._shared(shared, self.weight[:, :, :S]) + self.bias            # (2, B, out)
        return torch.baddbmm(y, own, self.weight[:, :, S:].transpose(1, 2))


class Critic(nn.Module):
    """Twin Q-heads (Pseudocode 1), both computed in one batched call; returns (B, 2).

    x = AvgL1Norm(Linear(d + A, 256)([s_t, a])); [z^{s,a}, z^s, x] -> ELU -> ELU -> 1.
    With encoder=False (plain TD3): [s_t, a] -> 256 -> 256 -> 1, ReLU.
    The two heads' layers are stacked (`TwinLinear`), so each layer of both heads is
    one batched matmul instead of two.
    """

    def __init__(self, state_dim: int, action_dim: int, cfg: Config):
        super().__init__()
        h = cfg.hidden_dim
        self.uses_z = cfg.encoder
        sa = state_dim + action_dim
        # Build the layers head by head, as two separate networks would be built, so the
        # initial weights do not depend on the stacking.
        if self.uses_z:
            sizes = [(sa, h), (2 * cfg.zs_dim + h, h), (h, h), (h, 1)]
        else:
            sizes = [(sa, h), (h, h), (h, 1)]
        per_head = [[nn.Linear(i, o) for i, o in sizes] for _ in range(2)]
        self.layers = nn.ModuleList([TwinLinear(i, o, (per_head[0][n], per_head[1][n])) for n, (i, o) in enumerate(sizes)])

    def forward(self, s_t, action, zsa=None, zs=None) -> torch.Tensor:
        """Q_1 and Q_2, (B, 2), from s_t, a and the embeddings z^{s,a}, z^s."""
        sa = torch.cat([s_t, action], dim=-1)                                  # (B, d + A)
        if self.uses_z:
            x = avg_l1_norm(self.layers[0](sa))                                # (2, B, 256)
            emb = torch.cat([zsa, zs], dim=-1)                                 # (B, 2Z), the same for both heads
            x = F.elu(self.layers[1].forward_split(emb, x))                    # layer 1 on [emb, x]: (2, B, 256)
            x = F.elu(self.layers[2](x))
            q = fp32_output(self.layers[3], x)                                 # (2, B, 1), fp32
        else:
            x = F.relu(self.layers[0](sa))
            x = F.relu(self.layers[1](x))
            q = fp32_output(self.layers[2], x)
        return q.squeeze(-1).transpose(0, 1)                                   # (B, 2)
