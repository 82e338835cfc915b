"""rl-baselines3-zoo's hyper-parameters for the peers, per task (docs/decisions.md D38): the table carried
here, or an installed rl_zoo3's hyperparams/ files, read without importing rl_zoo3."""
from __future__ import annotations

import ast
import importlib.util
import re
from importlib import metadata
from pathlib import Path

# rl-baselines3-zoo's entries for the tasks below, as its hyperparams/<algo>.yml writes them (rl_zoo3 2.9.2):
# `lin_x` a learning rate falling linearly from x to 0 over the run, noise_type/noise_std TD3's action noise,
# policy_kwargs the Python dict the zoo evaluates; n_timesteps and policy are left out (the run's --steps, MlpPolicy).
ZOO_VERSION = "2.9.2"
_SAC_MUJOCO = dict(learning_starts=10_000)
_TD3_MUJOCO = dict(learning_starts=10_000, noise_type="normal", noise_std=0.1, train_freq=1, gradient_steps=1,
                   learning_rate=1e-3, batch_size=256, policy_kwargs=dict(net_arch=[400, 300]))
_CROSSQ_MUJOCO = dict(buffer_size=1_000_000, learning_rate=1e-3, learning_starts=5000, policy_delay=3,
                      policy_kwargs=dict(net_arch=dict(pi=[256, 256], qf=[2048, 2048])))
_SAC_BIPEDAL = dict(learning_rate=7.3e-4, buffer_size=300_000, batch_size=256, ent_coef="auto", gamma=0.98, tau=0.02,
                    train_freq=64, gradient_steps=64, learning_starts=10_000, use_sde=True,
                    policy_kwargs=dict(log_std_init=-3, net_arch=[400, 300], use_expln=True))
# The zoo gives SAC and TQC the same MountainCarContinuous-v0 entry (gSDE exploration).
_SDE_MOUNTAINCAR = dict(learning_rate=3e-4, buffer_size=50_000, batch_size=512, ent_coef=0.1, train_freq=32,
                        gradient_steps=32, gamma=0.9999, tau=0.01, learning_starts=0, use_sde=True,
                        policy_kwargs=dict(log_std_init=-3.67, net_arch=[64, 64], use_expln=True))
ZOO_TABLE: dict[str, dict[str, dict]] = {
    "sac": {
        "MountainCarContinuous-v0": _SDE_MOUNTAINCAR,
        "Pendulum-v1": dict(learning_rate=1e-3),
        "LunarLanderContinuous-v3": dict(batch_size=256, learning_rate="lin_7.3e-4", buffer_size=1_000_000,
                                         ent_coef="auto", gamma=0.99, tau=0.01, train_freq=1, gradient_steps=1,
                                         learning_starts=10_000, policy_kwargs=dict(net_arch=[400, 300])),
        "BipedalWalker-v3": _SAC_BIPEDAL,
        "BipedalWalkerHardcore-v3": dict(learning_rate="lin_7.3e-4", buffer_size=1_000_000, batch_size=256,
                                         ent_coef=0.005, gamma=0.99, tau=0.01, train_freq=1, gradient_steps=1,
                                         learning_starts=10_000, policy_kwargs=dict(net_arch=[400, 300])),
        "HalfCheetah-v4": _SAC_MUJOCO, "Ant-v4": _SAC_MUJOCO, "Hopper-v4": _SAC_MUJOCO,
        "Walker2d-v4": _SAC_MUJOCO, "Humanoid-v4": _SAC_MUJOCO, "Swimmer-v4": dict(_SAC_MUJOCO, gamma=0.999),
    },
    "td3": {
        "MountainCarContinuous-v0": dict(noise_type="ornstein-uhlenbeck", noise_std=0.5, gradient_steps=1, train_freq=1,
                                         learning_rate=1e-3, batch_size=256, policy_kwargs=dict(net_arch=[400, 300])),
        "Pendulum-v1": dict(gamma=0.98, buffer_size=200_000, learning_starts=10_000, noise_type="normal", noise_std=0.1,
                            gradient_steps=1, train_freq=1, learning_rate=1e-3, policy_kwargs=dict(net_arch=[400, 300])),
        "LunarLanderContinuous-v3": dict(gamma=0.98, buffer_size=200_000, learning_starts=10_000, noise_type="normal",
                                         noise_std=0.1, gradient_steps=1, train_freq=1, learning_rate=1e-3,
                                         policy_kwargs=dict(net_arch=[400, 300])),
        "BipedalWalker-v3": dict(gamma=0.98, buffer_size=200_000, learning_starts=10_000, noise_type="normal",
                                 noise_std=0.1, gradient_steps=1, train_freq=1, learning_rate=1e-3,
                                 policy_kwargs=dict(net_arch=[400, 300])),
        "BipedalWalkerHardcore-v3": dict(gamma=0.99, buffer_size=1_000_000, learning_starts=10_000, noise_type="normal",
                                         noise_std=0.1, batch_size=256, train_freq=1, learning_rate="lin_7e-4",
                                         policy_kwargs=dict(net_arch=[400, 300])),
        "HalfCheetah-v4": _TD3_MUJOCO, "Ant-v4": _TD3_MUJOCO, "Hopper-v4": _TD3_MUJOCO,
        "Walker2d-v4": _TD3_MUJOCO, "Humanoid-v4": _TD3_MUJOCO, "Swimmer-v4": dict(_TD3_MUJOCO, gamma=0.9999),
    },
    "tqc": {
        "MountainCarContinuous-v0": _SDE_MOUNTAINCAR,
        "Pendulum-v1": dict(learning_rate=1e-3),
        "LunarLanderContinuous-v3": dict(learning_rate="lin_7.3e-4", buffer_size=1_000_000, batch_size=256,
                                         ent_coef="auto", gamma=0.99, tau=0.01, train_freq=1, gradient_steps=1,
                                         learning_starts=10_000, policy_kwargs=dict(net_arch=[400, 300])),
        "BipedalWalker-v3": _SAC_BIPEDAL,
        "BipedalWalkerHardcore-v3": dict(learning_rate="lin_7.3e-4", buffer_size=1_000_000, batch_size=256,
                                         ent_coef="auto", gamma=0.99, tau=0.01, train_freq=1, gradient_steps=1,
                                         learning_starts=10_000, policy_kwargs=dict(net_arch=[400, 300])),
        "HalfCheetah-v4": _SAC_MUJOCO, "Ant-v4": _SAC_MUJOCO,
        "Hopper-v4": dict(_SAC_MUJOCO, top_quantiles_to_drop_per_net=5),
        "Walker2d-v4": _SAC_MUJOCO, "Humanoid-v4": _SAC_MUJOCO, "Swimmer-v4": dict(_SAC_MUJOCO, gamma=0.999),
    },
    "crossq": {
        "MountainCarContinuous-v0": dict(learning_rate=7e-4, buffer_size=50_000, train_freq=32, gradient_steps=32,
                                         gamma=0.9999, learning_starts=100, use_sde=True, policy_delay=2,
                                         policy_kwargs=dict(use_expln=True, log_std_init=-1, net_arch=[64, 64])),
        "Pendulum-v1": dict(policy_delay=2, policy_kwargs=dict(net_arch=[256, 256])),
        "LunarLanderContinuous-v3": dict(buffer_size=1_000_000, learning_starts=10_000),
        "BipedalWalker-v3": dict(buffer_size=300_000, gamma=0.98, learning_starts=10_000,
                                 policy_kwargs=dict(net_arch=dict(pi=[256, 256], qf=[1024, 1024]))),
        "HalfCheetah-v4": _CROSSQ_MUJOCO, "Ant-v4": _CROSSQ_MUJOCO, "Hopper-v4": _CROSSQ_MUJOCO,
        "Walker2d-v4": _CROSSQ_MUJOCO, "Humanoid-v4": _CROSSQ_MUJOCO, "HumanoidStandup-v4": _CROSSQ_MUJOCO,
        "Swimmer-v4": dict(_CROSSQ_MUJOCO, gamma=0.999),
    },
}
# Values for an env the zoo has no entry for: its MuJoCo entries' (the HalfCheetah-v4 anchor they all share).
MUJOCO_DEFAULTS = "HalfCheetah-v4"


def task_name(env_id: str) -> str:
    """The task of an env id, without its version and -P/-V suffix: `Hopper-v5-P` -> `Hopper`."""
    m = re.match(r"(.+?)-v\d+(-[A-Za-z]+)?$", env_id)
    return m.group(1) if m else env_id


def _literal(node):
    """A policy_kwargs string of the zoo ("dict(net_arch=[400, 300])") as a dict, without eval."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {k.arg: _literal(k.value) for k in node.keywords}
    return ast.literal_eval(node)


def zoo_dir() -> Path | None:
    """hyperparams/ of an installed rl_zoo3 (found, not imported: its __init__ patches Gymnasium), else None."""
    try:
        spec = importlib.util.find_spec("rl_zoo3")
    except (ImportError, ValueError):
        return None
    for loc in (spec.submodule_search_locations or []) if spec else []:
        if (Path(loc) / "hyperparams" / "sac.yml").is_file():
            return Path(loc) / "hyperparams"
    return None


def zoo_entries(name: str) -> tuple[dict, str]:
    """({zoo key: values} for the tasks of ZOO_TABLE[name], where they come from): read from an
    installed rl_zoo3's hyperparams/<name>.yml when there is one (pip install rl_zoo3), else ZOO_TABLE."""
    d = zoo_dir()
    if d is not None:
        try:
            import yaml
            entries = yaml.safe_load((d / f"{name}.yml").read_text())
            tasks = {task_name(k) for k in ZOO_TABLE[name]}
            out = {}
            for key, values in entries.items():
                if task_name(key) in tasks:
                    values = {k: v for k, v in values.items() if k not in ("n_timesteps", "policy")}
                    if isinstance(values.get("policy_kwargs"), str):
                        values["policy_kwargs"] = _literal(ast.parse(values["policy_kwargs"], mode="eval").body)
                    out[key] = values
            return out, f"rl_zoo3 {metadata.version('rl_zoo3')}, installed"
        except (ImportError, OSError, ValueError, SyntaxError, metadata.PackageNotFoundError):
            pass                                             # an unreadable install: the table
    return ZOO_TABLE[name], f"rl_zoo3 {ZOO_VERSION}, carried in zoo.ZOO_TABLE"
