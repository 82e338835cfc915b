"""Making and checking environments for the agent (bounded Box actions, flat Box states).

`make_env` is the one place that makes an env, for every task suite of the paper:

* MuJoCo (Gymnasium's `Hopper-v4`, ..., and the `-v5` versions): as Gymnasium makes them, states cast to float32;
* Box2D (`BipedalWalker-v3`, `BipedalWalkerHardcore-v3`; extra `box2d`): as Gymnasium makes them;
* DeepMind Control (`dm_control/<domain>-<task>-v0`, or the short `dmc:<domain>-<task>`; extra
  `dmc`): made through Shimmy, their dict observations flattened into one float32 vector by
  `FlatDictObservation` (keys in sorted order, docs/decisions.md D24).

An extra that is not installed makes `make_env` say in one line how to install it; the package
itself imports without either.

Partially observed tasks (paper App. D.1/D.2: a POMDP, or a higher-order MDP): an id with the
suffix `-P` keeps the positions of the state only (velocities hidden), `-V` the velocities only,
as in the POMDP literature (e.g. `Pendulum-v1-P`, `Hopper-v4-P`, `Walker2d-v5-V`).  The
suffix is parsed here only (`split_partial`); `OBS_LAYOUT` says, for each task that has
one, which observation indices are positions and which velocities, and where that layout is
documented.  `PartialObservation` keeps the chosen indices (docs/decisions.md D36).
"""
from __future__ import annotations

import re
import warnings

import gymnasium as gym
import numpy as np
import torch


class EnvError(ValueError):
    """An environment the agent cannot use; the message says why."""


DMC_NAMESPACE = "dm_control/"
DMC_SHORT = "dmc:"
# How to get each optional suite (pyproject.toml's extras; scripts/setup.sh installs both).
INSTALL = {
    "box2d": 'pip install swig, then pip install "ha3c_teach[box2d]" (in a checkout: pip install -e ".[box2d]", '
             'or bash scripts/setup.sh)',
    "dmc": 'pip install "ha3c_teach[dmc]" (in a checkout: pip install -e ".[dmc]", or bash scripts/setup.sh)',
}


# Observation layout of each task with a partially observed version: the observation's size,
# the indices of positions and of velocities, and the source of the layout.  MuJoCo's tasks
# observe qpos (without the root's x, or x and y for Ant, by default) then qvel, in the
# order of the model's joints (Gymnasium's MuJoCo docs, "Observation Space"; the env's
# `_get_obs`).  Hopper and Walker2d clip qvel to [-10, 10]; those entries are still velocities.
_MUJOCO_DOC = ("Gymnasium MuJoCo docs, {name}, Observation Space (the env's _get_obs): "
               "qpos{cut} ({p} positions) then qvel ({v} velocities){clip}")


def _mujoco_layout(name: str, n_pos: int, n_vel: int, cut: str = "[1:]", clip: str = "") -> dict:
    return dict(size=n_pos + n_vel, positions=tuple(range(n_pos)), velocities=tuple(range(n_pos, n_pos + n_vel)),
                source=_MUJOCO_DOC.format(name=name, cut=cut, p=n_pos, v=n_vel, clip=clip))


_CLIP = ", qvel clipped to [-10, 10]"
OBS_LAYOUT = {
    "Pendulum-v1": dict(size=3, positions=(0, 1), velocities=(2,),
                        source="Gymnasium docs, Pendulum-v1, Observation Space: (cos theta, sin theta, theta_dot); "
                               "theta is the position (given by its cosine and sine), theta_dot its velocity"),
    **{f"InvertedPendulum-{v}": _mujoco_layout("InvertedPendulum", 2, 2, cut=" (cart position, pole angle)")
       for v in ("v4", "v5")},
    **{f"HalfCheetah-{v}": _mujoco_layout("HalfCheetah", 8, 9) for v in ("v4", "v5")},
    **{f"Hopper-{v}": _mujoco_layout("Hopper", 5, 6, clip=_CLIP) for v in ("v4", "v5")},
    **{f"Walker2d-{v}": _mujoco_layout("Walker2d", 8, 9, clip=_CLIP) for v in ("v4", "v5")},
    "Ant-v4": _mujoco_layout("Ant", 13, 14, cut="[2:]"),      # Ant-v5 adds contact forces by default: no table
}
# The suffixes: which part of the state the agent sees.
PARTIAL = {"P": "positions", "V": "velocities"}


def split_partial(env_id: str) -> tuple[str, str | None]:
    """(the id without a -P/-V suffix, the suffix or None): `Hopper-v4-P` -> (`Hopper-v4`, `P`).
    One line for a suffix that is neither, or a task without an `OBS_LAYOUT` table."""
    m = re.fullmatch(r"(.+-v\d+)-([A-Za-z]+)", env_id)
    if m is None:
        return env_id, None
    base, suffix = m.groups()
    if suffix not in PARTIAL:
        raise EnvError(f"env {env_id!r}: unknown observation suffix -{suffix}; use -P (positions only, velocities "
                       "hidden) or -V (velocities only)")
    if base not in OBS_LAYOUT:
        raise EnvError(f"env {env_id!r}: {base} has no table of position and velocity indices, so it has no -{suffix} "
                       f"version; tasks that have one: {', '.join(OBS_LAYOUT)}")
    return base, suffix


def resolve_env_id(env_id: str) -> str:
    """The Gymnasium id of env_id: `dmc:walker-run` -> `dm_control/walker-run-v0`; any other id unchanged.
    A -P/-V suffix stays on the id (checked here): `Hopper-v4-P` -> `Hopper-v4-P`."""
    base, suffix = split_partial(env_id)
    if suffix is not None:
        return base + "-" + suffix
    if not env_id.startswith(DMC_SHORT):
        return env_id
    name = env_id[len(DMC_SHORT):]
    if not re.fullmatch(r"[A-Za-z0-9_]+-[A-Za-z0-9_]+(-v\d+)?", name):
        raise EnvError(f"env {env_id!r}: a DeepMind Control short name is dmc:<domain>-<task>, e.g. dmc:walker-run")
    return DMC_NAMESPACE + name + ("" if re.search(r"-v\d+$", name) else "-v0")


def suite(env_id: str) -> str:
    """The task suite of an env id: dmc, box2d, mujoco or other (from the id and its registered entry point)."""
    real = split_partial(resolve_env_id(env_id))[0]
    if real.startswith(DMC_NAMESPACE):
        return "dmc"
    try:
        entry = str(gym.spec(real).entry_point)
    except gym.error.Error:
        return "other"
    return "box2d" if ".box2d" in entry else "mujoco" if ".mujoco" in entry else "other"


_dmc_registered = False


def _register_dmc(env_id: str) -> None:
    """Register Shimmy's dm_control ids with Gymnasium, on first use only."""
    global _dmc_registered
    if _dmc_registered:
        return
    try:
        with warnings.catch_warnings():
            # dm_control imports a windowing library that warns when there is no display; nothing here renders.
            warnings.filterwarnings("ignore", module="glfw")
            warnings.filterwarnings("ignore", message=".*DISPLAY.*")
            import dm_control.suite  # noqa: F401
            import shimmy
    except ImportError:
        raise EnvError(f"env {env_id!r} needs the DeepMind Control suite (dm_control, shimmy), which is not "
                       f"installed: {INSTALL['dmc']}") from None
    gym.register_envs(shimmy)
    _dmc_registered = True


def make_env(env_id: str, **kwargs) -> gym.Env:
    """The one place every env is made: Gymnasium ids, `dmc:` names and -P / -V partially observed tasks, checked,
    with the episode log that makes resume exact."""
    real, partial = split_partial(resolve_env_id(env_id))
    kind = suite(real)
    if kind == "dmc":
        _register_dmc(env_id)
    try:
        with warnings.catch_warnings():
            # The paper's MuJoCo envs are the -v4 ones; run.json records the version a run used.
            warnings.filterwarnings("ignore", message=".*is out of date.*")
            env = gym.make(real, **kwargs)
    except gym.error.DependencyNotInstalled as e:
        if kind == "box2d":
            raise EnvError(f"env {env_id!r} needs Box2D, which is not installed: {INSTALL['box2d']}") from None
        raise EnvError(f"env {env_id!r} needs a package that is not installed: {e}") from None
    except gym.error.Error as e:
        hint = " (DeepMind Control ids are dm_control/<domain>-<task>-v0 or dmc:<domain>-<task>)" if kind == "dmc" else ""
        raise EnvError(f"unknown or unusable env id {env_id!r}: {e}{hint}") from None
    if isinstance(env.observation_space, gym.spaces.Dict):
        env = FlatDictObservation(env)
    check_spaces(env, env_id)
    if partial is not None:
        env = PartialObservation(env, real, partial)
    if env.observation_space.dtype != np.float32:
        # MuJoCo's states are float64; the agent, the window and the replay hold float32 anyway.
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*precision lowered.*")     # the Box's bounds, +-inf for MuJoCo
            env = gym.wrappers.DtypeObservation(env, np.float32)
    if kind in ("box2d", "dmc"):
        env = EpisodeLog(env)
    return env


class FlatDictObservation(gym.ObservationWrapper):
    """A dict observation as one float32 vector: the values of the keys in sorted order, each
    flattened (a scalar is one entry), concatenated (docs/decisions.md D24).

    Sorted order is the order of Gymnasium's Dict space (so `gymnasium.spaces.flatten` gives the
    same vector) and does not depend on the order in which a task builds its dict.  `layout`
    maps each key to its slice of the vector, e.g. for dm_control walker-run:
    {"height": slice(0, 1), "orientations": slice(1, 15), "velocity": slice(15, 24)}.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        space = env.observation_space
        bad = [k for k, s in space.spaces.items() if not isinstance(s, gym.spaces.Box)]
        if bad:
            raise EnvError(f"env {env.spec.id if env.spec else env}: observation keys {bad} are not Box spaces; "
                           "only a dict of Box observations can be flattened")
        self.keys = sorted(space.spaces)
        self.layout, lows, highs, start = {}, [], [], 0
        for k in self.keys:
            s = space.spaces[k]
            n = int(np.prod(s.shape))
            self.layout[k] = slice(start, start + n)
            start += n
            lows.append(np.broadcast_to(s.low, s.shape).reshape(-1))
            highs.append(np.broadcast_to(s.high, s.shape).reshape(-1))
        self.observation_space = gym.spaces.Box(np.concatenate(lows).astype(np.float32),
                                                np.concatenate(highs).astype(np.float32), dtype=np.float32)

    def observation(self, obs: dict) -> np.ndarray:
        """The dict observation flattened into one float32 vector, keys in sorted order."""
        return np.concatenate([np.asarray(obs[k], dtype=np.float32).reshape(-1) for k in self.keys])


class PartialObservation(gym.wrappers.TransformObservation):
    """The observation at the indices of one part of the state: `part` "P" keeps the
    positions, "V" the velocities (`OBS_LAYOUT[base_id]`, in the observation's order).
    Gymnasium's own TransformObservation with the sliced Box; `keep` holds the indices."""

    def __init__(self, env: gym.Env, base_id: str, part: str):
        layout = OBS_LAYOUT[base_id]
        space = env.observation_space
        if space.shape != (layout["size"],):
            raise EnvError(f"env {base_id!r} observes {space.shape[0]} numbers, but its table of position and velocity "
                           f"indices is for {layout['size']} (made with other options?), so it has no -{part} version")
        self.part, self.base_id = part, base_id
        self.keep = np.asarray(layout[PARTIAL[part]], dtype=np.int64)
        box = gym.spaces.Box(space.low[self.keep], space.high[self.keep], dtype=space.dtype)
        super().__init__(env, lambda obs: obs[self.keep], box)


class EpisodeLog(gym.Wrapper):
    """Records what rebuilds the running episode exactly: the seed its reset got, or else the
    env's random state just before that reset, and every action since.  For simulators whose
    state cannot be read back whole (Box2D's world; dm_control tasks that keep per-episode values
    in the model), `set_env_state` replays the episode from its reset (docs/decisions.md D26)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.reset_seed: int | None = None
        self.reset_rng = None
        self.reset_done = False
        self.actions: list[np.ndarray] = []

    def reset(self, *, seed=None, options=None):
        """Reset, remembering the seed (or the generator state) to rebuild the episode on resume."""
        if options is not None:
            raise EnvError("EpisodeLog cannot rebuild an episode reset with options; reset it with options=None")
        self.reset_seed = seed
        self.reset_rng = None if seed is not None else _rng_state(self.env.unwrapped)
        self.reset_done, self.actions = True, []
        return self.env.reset(seed=seed)

    def step(self, action):
        """Step, remembering the action."""
        self.actions.append(np.array(action, copy=True))
        return self.env.step(action)


def check_spaces(env: gym.Env, env_id: str = "") -> None:
    """Refuse, in one line, an env whose actions are not a bounded Box or whose states are not a flat vector."""
    act, obs = env.action_space, env.observation_space
    if not isinstance(act, gym.spaces.Box) or not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        raise EnvError(f"env {env_id!r} has action space {act}; HA3C needs a bounded continuous Box")
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        raise EnvError(f"env {env_id!r} has observation space {obs}; HA3C needs a flat Box of states")


def env_version(env: gym.Env) -> str:
    """The registered id the env was made from, with its -P/-V suffix if any."""
    spec = env.spec
    name = f"{spec.id}" if spec is not None else type(env.unwrapped).__name__
    partial = _wrapper(env, PartialObservation)
    return name if partial is None else f"{name}-{partial.part}"


def max_episode_steps(env: gym.Env) -> int | None:
    """The env's time limit in steps: Gymnasium's TimeLimit, or dm_control's own step limit
    (1000 for the suite's tasks; their episodes end truncated there, never terminated)."""
    spec = env.spec
    if spec is not None and spec.max_episode_steps:
        return int(spec.max_episode_steps)
    limit = getattr(getattr(env.unwrapped, "_env", None), "_step_limit", None)
    return int(limit) if limit is not None and np.isfinite(limit) else None


class ActionScaler:
    """Maps the agent's actions in [-1, 1]^A to the env's Box [low, high] and back."""

    def __init__(self, space: gym.spaces.Box):
        self.low = space.low.astype(np.float64)
        self.high = space.high.astype(np.float64)

    def to_env(self, a: np.ndarray) -> np.ndarray:
        """An action in [-1, 1] (the agent's range) mapped to the env's [low, high]."""
        return (self.low + (np.asarray(a, dtype=np.float64) + 1.0) * 0.5 * (self.high - self.low)).astype(np.float32)


def _wrapper(env, kind):
    e = env
    while isinstance(e, gym.Wrapper):
        if isinstance(e, kind):
            return e
        e = e.env
    return None


def _time_limit(env):
    return _wrapper(env, gym.wrappers.TimeLimit)


def _rng_state(u: gym.Env):
    """The env's random state: a NumPy Generator's (Gymnasium), or a legacy RandomState's (dm_control)."""
    rng = u.np_random
    if isinstance(rng, np.random.RandomState):
        return _pack(rng.get_state(legacy=False))
    return rng.bit_generator.state


def _set_rng_state(u: gym.Env, state) -> None:
    rng = u.np_random
    if isinstance(rng, np.random.RandomState):
        rng.set_state(_unpack(state))
    else:
        rng.bit_generator.state = state


def _pack(x):
    """NumPy arrays inside a nested state as tensors (loadable with weights_only=True)."""
    if isinstance(x, np.ndarray):
        return {"ndarray": torch.from_numpy(x.astype(np.int64) if x.dtype.kind == "u" else x.copy()), "dtype": x.dtype.str}
    if isinstance(x, dict):
        return {k: _pack(v) for k, v in x.items()}
    return x


def _unpack(x):
    if isinstance(x, dict) and set(x) == {"ndarray", "dtype"}:
        return x["ndarray"].numpy().astype(np.dtype(x["dtype"]))
    if isinstance(x, dict):
        return {k: _unpack(v) for k, v in x.items()}
    return x


def get_env_state(env: gym.Env) -> dict:
    """Everything needed to continue an episode exactly.  MuJoCo envs: the env's RNG, the
    time limit's step count, and the simulator state (MuJoCo's full integration state,
    warm-start included, so that the next mj_step is bit-identical).  Envs made with an
    `EpisodeLog` (Box2D, dm_control): the episode's reset and actions, replayed on load."""
    log = _wrapper(env, EpisodeLog)
    if log is not None:
        actions = np.stack(log.actions) if log.actions else np.zeros((0,) + env.action_space.shape, np.float32)
        return {"episode_log": {"reset_done": log.reset_done, "seed": log.reset_seed, "rng": log.reset_rng,
                                "actions": torch.from_numpy(actions)}}
    u = env.unwrapped
    state = {"np_random": _rng_state(u)}
    tl = _time_limit(env)
    if tl is not None:
        state["elapsed_steps"] = tl._elapsed_steps
    if hasattr(u, "model") and hasattr(u, "data"):
        import mujoco
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mujoco.mj_stateSize(u.model, spec))
        mujoco.mj_getState(u.model, u.data, buf, spec)
        state["mujoco"] = torch.from_numpy(buf)          # tensors: loadable with weights_only=True
    else:  # simple Python envs keep their state in plain attributes
        state["attrs"] = {k: (torch.from_numpy(v.copy()) if isinstance(v, np.ndarray) else v) for k, v in vars(u).items()
                          if isinstance(v, (np.ndarray, float, int, bool)) and not k.startswith("_")}
    return state


def set_env_state(env: gym.Env, state: dict) -> None:
    """Put the env back in the state `get_env_state` saved (resume in the middle of an episode)."""
    if "episode_log" in state:
        log = state["episode_log"]
        if _wrapper(env, EpisodeLog) is None:
            raise EnvError("this state holds an episode log, but the env was not made by envs.make_env")
        if not log["reset_done"]:
            return
        if log["seed"] is not None:
            env.reset(seed=log["seed"])
        else:
            _set_rng_state(env.unwrapped, log["rng"])
            env.reset()
        for a in log["actions"].numpy():
            env.step(a)
        return
    u = env.unwrapped
    _set_rng_state(u, state["np_random"])
    tl = _time_limit(env)
    if tl is not None and "elapsed_steps" in state:
        tl._elapsed_steps = state["elapsed_steps"]
    if "mujoco" in state:
        import mujoco
        mujoco.mj_setState(u.model, u.data, state["mujoco"].numpy(), mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(u.model, u.data)
    for k, v in state.get("attrs", {}).items():
        setattr(u, k, v.numpy() if isinstance(v, torch.Tensor) else v)
