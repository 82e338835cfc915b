"""Files, formats and device choice: model.pt, state.pt, visited_states.npz, make_agent.

Every file the package writes with torch goes through `_save` (an atomic write:
a temporary file, fsync, rename) and every file it reads through `_load_ours`
(`torch.load(weights_only=True)`, so no code in the file can run, then a check
of the file's format marker).  Both failures become one-line errors.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from . import results, threads
from .agent import HA3C
from .families import build_agent
from .config import Config, make_config
from .envs import make_env

# /2: the loop follows TD7's warm-up gate and evaluates at step 0 (docs/decisions.md D9, D10);
# a /1 state would continue under other rules, so it is refused.
STATE_FORMAT = "ha3c_teach.state/2"
MODEL_FORMAT = "ha3c_teach.model/1"


def pick_device(device: str | torch.device | None = None) -> torch.device:
    """auto / None: CUDA when present, else the CPU; otherwise the named device,
    refused in one line when this machine cannot use it."""
    if device in (None, "auto"):
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"device {device!r} is not a torch device; use auto, cpu, cuda or cuda:N") from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"device {device!r}: CUDA is not available on this machine (torch {torch.__version__}); "
                             "use --device cpu, or --device auto to take CUDA only when present")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(f"device {device!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    elif dev.type != "cpu":
        raise ValueError(f"device {device!r} is not supported; use auto, cpu, cuda or cuda:N")
    return dev


def _save(obj: dict, path: Path) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    results.atomic_write_bytes(Path(path), buf.getvalue())


def _load_ours(path: Path, fmt: str, unreadable: str, device: str | torch.device = "cpu") -> dict:
    try:
        d = torch.load(path, map_location=device, weights_only=True)
    except Exception as e:  # noqa: BLE001 - truncated, corrupt or foreign
        raise ValueError(f"{path} {unreadable} ({type(e).__name__})") from None
    found = d.get("format") if isinstance(d, dict) else None
    if isinstance(found, str) and found != fmt and found.split("/")[0] == fmt.split("/")[0]:
        raise ValueError(f"{path} was written by another version of ha3c_teach (format {found!r}; this version reads "
                         f"{fmt!r}): start a new run")
    if found != fmt:
        raise ValueError(f"{path} {unreadable} (no {fmt!r} marker)")
    return d


# ------------------------------------------------------------- resumable state
def save_state(state: dict, path: Path) -> None:
    """Write a resumable state (the dict from `Trainer.state_dict`) atomically."""
    _save({"format": STATE_FORMAT, **state}, path)


def load_state(path: Path) -> dict:
    """Load a resumable state.pt."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no resumable state at {path}: was the run started with --out?")
    return _load_ours(path, STATE_FORMAT, "is truncated, corrupt or not a ha3c_teach state")


# ----------------------------------------------------------------------- models
def make_agent(env_id: str, preset: str = "ha3c", seed: int = 0, device: str | None = None, **overrides) -> HA3C:
    """An agent sized for a Gymnasium env, with a preset's config (the notebooks' entry point):
    agent.act(window), agent.update(batch), save_model(agent, path, env_id), load_model(path).
    Sets torch's threads by `train`'s rule, once (threads.apply_shared), unless the caller set them."""
    threads.apply_shared()
    env = make_env(env_id)
    cfg = make_config(preset, env_id=env_id, **overrides)
    return build_agent(env.observation_space.shape[0], env.action_space.shape[0], cfg, device=pick_device(device), seed=seed)


def save_model(agent: HA3C, path: Path, env_id: str) -> None:
    """Write the agent's weights, config and env id to `path` atomically (weights only: load_model reads it without
    pickle)."""
    _save({"format": MODEL_FORMAT, "env_id": env_id, "config": agent.cfg.to_dict(),
           "state_dim": agent.state_dim, "action_dim": agent.action_dim, "agent": agent.state_dict()}, path)


def load_model(path: str | Path, device: str = "cpu") -> HA3C:
    """Load a model.pt written by `save_model` (weights_only=True: no code in the file can run)."""
    d = _load_ours(path, MODEL_FORMAT, "is not a ha3c_teach model file", device)
    agent = build_agent(d["state_dim"], d["action_dim"], Config.from_dict(d["config"]), device=device)
    agent.load_state_dict(d["agent"])
    return agent


# --------------------------------------------------------------- visited states
def save_visited_states(replay, path: Path, n: int, seed: int) -> None:
    """A uniform subsample of n stored transitions: the state reached s_{t+1}, the
    reward r_t of reaching it, and the replay row at which it was stored."""
    rows = replay.sampleable_rows()
    rng = np.random.default_rng(seed)
    pick = torch.as_tensor(np.sort(rng.choice(len(rows), size=min(n, len(rows)), replace=False)), dtype=torch.long)
    rows = rows[pick]
    buf = io.BytesIO()
    np.savez_compressed(buf, states=replay.state[(rows + 1) % replay.capacity].cpu().numpy(),
                        rewards=replay.reward[rows, 0].cpu().numpy(), rows=rows.cpu().numpy())
    results.atomic_write_bytes(Path(path), buf.getvalue())
