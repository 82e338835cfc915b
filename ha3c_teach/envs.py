"""Making and checking environments for the agent (bounded Box actions, flat Box states)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np


class EnvError(ValueError):
    """An environment the agent cannot use; the message says why."""


def make_env(env_id: str, **kwargs) -> gym.Env:
    try:
        env = gym.make(env_id, **kwargs)
    except gym.error.Error as e:
        raise EnvError(f"unknown or unusable env id {env_id!r}: {e}") from None
    check_spaces(env, env_id)
    return env


def check_spaces(env: gym.Env, env_id: str = "") -> None:
    act, obs = env.action_space, env.observation_space
    if not isinstance(act, gym.spaces.Box) or not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        raise EnvError(f"env {env_id!r} has action space {act}; HA3C needs a bounded continuous Box")
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        raise EnvError(f"env {env_id!r} has observation space {obs}; HA3C needs a flat Box of states")


def env_version(env: gym.Env) -> str:
    spec = env.spec
    return f"{spec.id}" if spec is not None else type(env.unwrapped).__name__


class ActionScaler:
    """Maps the agent's actions in [-1, 1]^A to the env's Box [low, high] and back."""

    def __init__(self, space: gym.spaces.Box):
        self.low = space.low.astype(np.float64)
        self.high = space.high.astype(np.float64)

    def to_env(self, a: np.ndarray) -> np.ndarray:
        return (self.low + (np.asarray(a, dtype=np.float64) + 1.0) * 0.5 * (self.high - self.low)).astype(np.float32)
