"""The paper's peers (Table 1: SAC, TQC; H.5: CrossQ; and TD3), not reimplemented: run from
Stable-Baselines3 and sb3-contrib through this package's conventions.

    python -m ha3c_teach train --algo sb3:sac --env Hopper-v4 --steps 300000 --seed 0 --out runs/sac_s0

The same env construction (`envs.make_env`), the same seed (the first reset of the
training env, the library's RNGs), an evaluation at step 0 and every `eval_freq` steps
over `eval_episodes` deterministic episodes on a second env (played here, the first one
reset with the loop's seed), and the same `evaluations.csv` and `run.json` as `train`
writes for a preset (docs/decisions.md D29).  The hyper-parameters are rl-baselines3-zoo's
entry for the env's task (`zoo.ZOO_TABLE`, or an installed rl_zoo3's hyperparams/ files);
where the zoo has no entry for the task, this package's fallback, the zoo's HalfCheetah-v4
entry (its MuJoCo values; D38); the library's defaults for what an entry leaves out.
`run.json` states every value and the file and env key it comes from.

Optional extra: ``pip install 'ha3c_teach[sb3]'``.
"""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import json
import math
import signal
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from .. import results, segments
from ..config import SMALL_BUDGET, Config
from .zoo import MUJOCO_DEFAULTS, ZOO_TABLE, task_name, zoo_entries

# Each peer: where it lives and its file in the zoo's hyperparams/.
PEERS: dict[str, dict] = {
    "sb3:sac": dict(module="stable_baselines3", cls="SAC", package="stable-baselines3", zoo="sac"),
    "sb3:td3": dict(module="stable_baselines3", cls="TD3", package="stable-baselines3", zoo="td3"),
    "sb3:tqc": dict(module="sb3_contrib", cls="TQC", package="sb3-contrib", zoo="tqc"),
    "sb3:crossq": dict(module="sb3_contrib", cls="CrossQ", package="sb3-contrib", zoo="crossq"),
}
# The Config fields a peer reads, and the library argument each one sets (None: the loop's own).
PEER_FIELDS = {"start_steps": "learning_starts", "batch_size": "batch_size", "buffer_size": "buffer_size",
               "gamma": "gamma", "eval_freq": None, "eval_episodes": None}
# Constructor arguments that are not hyper-parameters.
_NOT_HYPER = {"self", "policy", "env", "tensorboard_log", "verbose", "seed", "device", "_init_setup_model"}


def require(algo: str):
    """The peer's class; a one-line error naming the extra when the library is missing."""
    p = PEERS[algo]
    try:
        return getattr(importlib.import_module(p["module"]), p["cls"])
    except ImportError:
        raise RuntimeError(f"--algo {algo} needs {p['package']}, which is not installed: "
                           "pip install 'ha3c_teach[sb3]'") from None


def check_overrides(algo: str, overrides: dict) -> None:
    """A peer reads only the loop's conventions of the config; any other field is refused."""
    other = sorted(k for k, v in overrides.items() if v is not None and k not in PEER_FIELDS)
    if other:
        raise ValueError(f"{other[0]} is not read by {algo}: a peer takes only {', '.join(PEER_FIELDS)} from the "
                         "config (its other hyper-parameters are rl-baselines3-zoo's, stated in run.json)")
    Config(**{k: v for k, v in overrides.items() if v is not None})        # the usual range checks


def _jsonable(v):
    return json.loads(json.dumps(v, default=repr))


def zoo_entry(algo: str, env_id: str | None) -> tuple[dict, str]:
    """(the zoo's values for env_id, their source: file and env key): the entry of env_id's task
    (`Hopper-v5-P` reads `Hopper-v4`), else this package's fallback, the zoo's HalfCheetah-v4
    entry, said so (D38)."""
    name = PEERS[algo]["zoo"]
    entries, where = zoo_entries(name)
    by_task = {task_name(k): k for k in entries}
    key = by_task.get(task_name(env_id)) if env_id else None
    src = f"rl-baselines3-zoo ({where}), hyperparams/{name}.yml"
    if key is not None:
        return entries[key], f"{src}, {key}" + ("" if key == env_id else f" (the entry of {env_id}'s task)")
    anchor = by_task.get(task_name(MUJOCO_DEFAULTS), MUJOCO_DEFAULTS)
    return entries.get(anchor, ZOO_TABLE[name][MUJOCO_DEFAULTS]), \
        f"zoo has no {env_id or 'env'} entry: this package's fallback, the {anchor} entry ({src}, {anchor})"


def _constructor_values(zoo: dict) -> dict:
    """The zoo's keys as constructor arguments: noise_type/noise_std -> action_noise."""
    out = {k: v for k, v in zoo.items() if k not in ("noise_type", "noise_std")}
    if "noise_type" in zoo:
        out["action_noise"] = {"type": zoo["noise_type"], "std": zoo["noise_std"]}
    return out


def hyperparameters(algo: str, small: bool = False, overrides: dict | None = None, env_id: str | None = None) -> dict:
    """Every constructor argument of the peer's class as it will run on env_id: the library's
    default, then rl-baselines3-zoo's value for the env's task (or the fallback entry, D38), then
    --small's budget, then overrides.  `lin_x`: a learning rate falling linearly from x to 0."""
    cls = require(algo)
    hp = {name: p.default for name, p in inspect.signature(cls.__init__).parameters.items()
          if name not in _NOT_HYPER and p.default is not inspect.Parameter.empty}
    zoo = _constructor_values(zoo_entry(algo, env_id)[0])
    unknown = sorted(set(zoo) - set(hp))
    if unknown:
        raise RuntimeError(f"{algo}: the zoo's {unknown[0]} is not an argument of {cls.__name__} in this library version")
    hp.update(zoo)
    if small:
        hp.update(learning_starts=SMALL_BUDGET["start_steps"], batch_size=SMALL_BUDGET["batch_size"],
                  buffer_size=SMALL_BUDGET["buffer_size"])
    for k, v in (overrides or {}).items():
        if v is not None and PEER_FIELDS.get(k):
            hp[PEER_FIELDS[k]] = v
    return _jsonable(hp)


def library_values(hp: dict, action_dim: int) -> dict:
    """hyperparameters() as the class takes them: action_noise as a noise object, `lin_x` as a schedule."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.utils import LinearSchedule
    kw = dict(hp)
    noise = kw.pop("action_noise", None)
    if noise:
        kind = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}[noise["type"]]
        kw["action_noise"] = kind(np.zeros(action_dim), noise["std"] * np.ones(action_dim))
    lr = kw.get("learning_rate")
    if isinstance(lr, str) and lr.startswith("lin_"):            # as the zoo's linear_schedule: x * progress left
        kw["learning_rate"] = LinearSchedule(float(lr[4:]), 0.0, 1.0)
    if isinstance(kw.get("train_freq"), list):
        kw["train_freq"] = tuple(kw["train_freq"])
    return kw


def run_episode(model, env, seed: int | None = None) -> dict:
    """One deterministic episode of the peer's policy (as `rollout.run_episode` for a preset)."""
    obs, _ = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        steps += 1
        done = term or trunc
    return {"return": total, "steps": steps}


def loop_settings(small: bool = False, overrides: dict | None = None) -> dict:
    """eval_freq and eval_episodes as a preset would get them (Config, --small, overrides)."""
    names = ("eval_freq", "eval_episodes")
    values = {k: getattr(Config(), k) for k in names}
    if small:
        values.update({k: SMALL_BUDGET[k] for k in names})
    values.update({k: v for k, v in (overrides or {}).items() if k in names and v is not None})
    return values


def library_versions() -> dict:
    """The installed versions of stable-baselines3 and sb3-contrib."""
    out = {}
    for name in ("stable-baselines3", "sb3-contrib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def budget_label(small: bool, steps: int, overrides: dict) -> str:
    """run.json's budget label of a peer run: small, paper or reduced (what differs)."""
    if small:
        return "small (--small): not the paper's budget"
    given = [f"{k}={v}" for k, v in sorted(overrides.items()) if v is not None]
    if steps >= 300_000 and not given:
        return "paper"
    return "reduced, not the paper's budget: " + ", ".join(([f"{steps} steps"] if steps < 300_000 else []) + given)


class PeerRun:
    """One peer run: the library trains; this class evaluates and writes the run folder."""

    def __init__(self, algo: str, env_id: str, steps: int, seed: int = 0, out: str | Path | None = None,
                 small: bool = False, overrides: dict | None = None, device=None, progress: bool = True,
                 tensorboard: str | Path | None = None, command: str | None = None):
        from .. import model_io
        from ..envs import make_env, resolve_env_id
        cls = require(algo)
        self.overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
        check_overrides(algo, self.overrides)
        if steps <= 0:
            raise ValueError(f"steps={steps} must be a positive number of environment steps")
        env_id = resolve_env_id(env_id)      # stored as a preset stores it (dmc:walker-run -> dm_control/walker-run-v0)
        self.algo, self.env_id, self.steps, self.seed, self.small = algo, env_id, steps, seed, small
        self.out = Path(out) if out is not None else None
        self.progress, self.command = progress, command
        self.hp = hyperparameters(algo, small, self.overrides, env_id=env_id)
        self.zoo, self.zoo_source = zoo_entry(algo, env_id)
        self.loop = loop_settings(small, self.overrides)
        self.device = model_io.pick_device(device)
        self.env, self.eval_env = make_env(env_id), make_env(env_id)
        kwargs = library_values(self.hp, self.env.action_space.shape[0])
        self.model = cls("MlpPolicy", self.env, seed=seed, device=str(self.device), verbose=0,
                         tensorboard_log=str(tensorboard) if tensorboard else None, **kwargs)
        self.evaluations: list[dict] = []
        self.best = -math.inf
        self.t, self.stopped, self.finished = 0, None, False
        self.commit = results.git_commit()
        self._t0 = time.perf_counter()
        # one process makes a peer run (the library's state is not saved), so its run.json has one segment
        self.segment = segments.open_segment(commit=self.commit, device=str(self.device),
                                             threads=__import__("torch").get_num_threads(), step=0, training_steps=0)

    @property
    def wall_s(self) -> float:
        """Seconds since the run started."""
        return time.perf_counter() - self._t0

    def evaluate(self) -> dict:
        """One evaluation (eval_episodes deterministic episodes), as the loop does; appends and returns its row."""
        returns = []
        for i in range(self.loop["eval_episodes"]):   # as the loop: the very first evaluation episode is seeded
            seed = self.seed + 10_000 if not self.evaluations and i == 0 else None
            returns.append(run_episode(self.model, self.eval_env, seed=seed)["return"])
        r = np.asarray(returns, dtype=float)
        self.best = max(self.best, float(r.mean()))
        row = {"step": self.t, "return_mean": float(r.mean()), "return_std": float(r.std()),
               "return_min": float(r.min()), "return_max": float(r.max()), "best_return_mean": self.best,
               "training_steps": int(getattr(self.model, "_n_updates", 0)), "wall_s": round(self.wall_s, 2)}
        self.evaluations.append(row)
        if self.out is not None:
            self.write()
        return row

    def info(self) -> dict:
        """run.json of the peer run: the package's fields plus every hyper-parameter and its source."""
        from ..envs import env_version, max_episode_steps, suite
        p = PEERS[self.algo]
        return {
            "preset": self.algo, "env_id": self.env_id, "env_version": env_version(self.env),
            "env_suite": suite(self.env_id), "env_max_episode_steps": max_episode_steps(self.env),
            "command": self.command, "seed": self.seed, "steps": self.steps, "steps_done": self.t,
            "finished": self.finished, "stopped": self.stopped, "budget": budget_label(self.small, self.steps, self.overrides),
            "config": self.loop, "peer": {"library": p["module"], "class": p["cls"], "policy": "MlpPolicy"},
            "hyperparameters": self.hp, "hyperparameters_zoo": _jsonable(self.zoo),
            "hyperparameters_source": self.zoo_source + ("; then the small budget (--small)" if self.small else "")
            + ("; then " + ", ".join(f"{k}={v}" for k, v in sorted(self.overrides.items())) if self.overrides else "")
            + "; every other value is the library's default",
            "env_overrides": None, "device": str(self.device), "torch_threads": __import__("torch").get_num_threads(),
            "packages": {**results.package_versions(), **library_versions()}, "git_commit": self.commit,
            "machine": results.machine(), "wall_s": round(self.wall_s, 2),
            "training_steps": int(getattr(self.model, "_n_updates", 0)),
            "segments": [segments.advance(self.segment, step=self.t, wall_s=self.wall_s,
                                          training_steps=int(getattr(self.model, "_n_updates", 0)),
                                          ended="finished" if self.finished else self.stopped)],
        }

    def write(self) -> None:
        """Write evaluations.csv and run.json into the run folder."""
        self.out.mkdir(parents=True, exist_ok=True)
        results.write_evaluations(self.out, self.evaluations)
        results.write_run_json(self.out, self.info())

    def run(self) -> list[dict]:
        """Train with the library, evaluating at step 0 and every eval_freq steps; returns the evaluations."""
        from stable_baselines3.common.callbacks import BaseCallback
        from tqdm.auto import tqdm
        run = self
        bar = tqdm(total=self.steps, disable=not self.progress, desc=f"{self.algo} {self.env_id}", unit="step",
                   mininterval=2.0)

        class Evaluate(BaseCallback):
            def _on_step(self) -> bool:
                run.t = self.num_timesteps
                bar.update(1)
                if run.t % run.loop["eval_freq"] == 0:
                    row = run.evaluate()
                    bar.set_postfix(eval=f"{row['return_mean']:.0f}")
                return True

        def stop(*_):
            raise KeyboardInterrupt
        old = signal.signal(signal.SIGTERM, stop)
        try:
            self.evaluate()                                # step 0: the untrained policy
            self.model.learn(total_timesteps=self.steps, callback=Evaluate(), progress_bar=False)
        except KeyboardInterrupt:
            self.stopped = "interrupted"
        finally:
            signal.signal(signal.SIGTERM, old)
            bar.close()
        if not self.stopped:
            self.finished = True
        if self.out is not None:
            self.write()
            if self.finished:
                self.model.save(self.out / "model.zip")
        return self.evaluations
