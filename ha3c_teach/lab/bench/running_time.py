"""Running time per million environment steps (paper H.6, Fig. 18), measured on this machine.

    python -m ha3c_teach bench --running-time [--env HalfCheetah-v4] [--out running_time.json]

The paper compares the wall time of 1M steps on HalfCheetah for TD3, SAC, TD7, TQC,
TD3+OFE, HA3C and HA3C-LSTM.  A run of 1M steps is out of reach of a laptop, so each part
of the loop is timed on its own and the parts are added up:

    hours = [ U * t_update  +  S * (t_env + t_act)  +  E * (t_env + t_eval) ] / 3600

    S = 1M environment steps;  U = S - start_steps updates (one per step after the warm-up;
    TD7's checkpoint bursts average one per step too);  E = (S / eval_freq + 1) *
    eval_episodes * T evaluation steps, T the env's time limit.

t_update: one training step at the preset's own batch size (its Config), from a filled
replay; t_act: acting with exploration plus storing the transition; t_eval: acting
deterministically; t_env: `env.step` itself.  Each is the median over repeats.  The peers
from Stable-Baselines3 are timed through their `train` and `predict` when installed (their
replay add is not timed: `peer_parts`).
The parts run on the device and threads of the process; the result names them.
"""
from __future__ import annotations

import statistics
import time

import numpy as np
import torch

STEPS = 1_000_000


def _median_s(fn, n: int, repeats: int, device=None) -> float:
    """Median seconds per call of fn over `repeats` blocks of n calls (`bench._time`: one warm-up
    block, and a device sync after each block)."""
    from . import _time
    return _time(lambda: [fn() for _ in range(n)], repeats, torch.device(device or "cpu"))[1] / n


def env_step_s(env_id: str, repeats: int) -> tuple[float, int]:
    """(seconds per env.step with random actions, the env's time limit T)."""
    from ...envs import make_env, max_episode_steps
    env = make_env(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)

    def step():
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()

    s = _median_s(step, 200, repeats)
    T = max_episode_steps(env) or 1000
    env.close()
    return s, T


def hours(t_update: float, t_act: float, t_eval: float, t_env: float, start_steps: int, eval_freq: int,
          eval_episodes: int, T: int, steps: int = STEPS) -> float:
    """The sum in the module docstring, in hours."""
    updates = max(steps - start_steps, 0)
    eval_steps = (steps // eval_freq + 1) * eval_episodes * T
    return (updates * t_update + steps * (t_env + t_act) + eval_steps * (t_env + t_eval)) / 3600


def preset_parts(preset: str, env_id: str, device, repeats: int) -> dict:
    """t_update, t_act, t_eval of one preset of this package, sized for env_id."""
    from ...families import build_agent
    from . import acting_cost, filled_replay
    from ...config import make_config
    from ...envs import make_env
    env = make_env(env_id)
    d, A = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    cfg = make_config(preset, env_id=env_id)
    agent = build_agent(d, A, cfg, device=device)
    rb = filled_replay(d, A, cfg.window, 5000, device, lap=cfg.lap)
    t_update = _median_s(lambda: agent.train_step(rb), cfg.policy_freq, repeats, device)
    t_act = acting_cost(agent, rb, repeats, device)[1]
    window = np.random.default_rng(0).normal(size=(cfg.window, d)).astype(np.float32)     # (k, d)
    t_eval = _median_s(lambda: agent.act(window, explore=False, use_checkpoint=cfg.checkpoints), 50, repeats, device)
    return {"t_update": t_update, "t_act": t_act, "t_eval": t_eval, "start_steps": cfg.start_steps,
            "eval_freq": cfg.eval_freq, "eval_episodes": cfg.eval_episodes, "batch_size": cfg.batch_size}


def peer_parts(algo: str, env_id: str, device, repeats: int) -> dict:
    """The same parts for a Stable-Baselines3 peer: `model.train` for one gradient step, averaged
    over one actor period (`policy_delay` steps), and `model.predict` for acting.  Not timed: the
    replay add and the rest of SB3's collection loop, so a peer's t_act is a little low."""
    from ...config import Config
    from ...envs import make_env
    from ..peers import hyperparameters, library_values, require
    cls = require(algo)
    hp = hyperparameters(algo, env_id=env_id)
    kwargs = {k: v for k, v in library_values(hp, 1).items() if k != "action_noise"}
    kwargs.update(learning_starts=10**9, buffer_size=10_000)     # learn() below only collects
    model = cls("MlpPolicy", make_env(env_id), seed=0, device=str(device), verbose=0, **kwargs)
    model.learn(total_timesteps=600)                      # 600 random transitions in the buffer
    bs = model.batch_size
    per = int(getattr(model, "policy_delay", 1) or 1)   # one actor period, as for the presets (TD3: 2, CrossQ: 3)
    t_update = _median_s(lambda: model.train(gradient_steps=1, batch_size=bs), per, repeats, device)
    obs = model.observation_space.sample()
    t_act = _median_s(lambda: model.predict(obs, deterministic=False), 50, repeats, device)
    t_eval = _median_s(lambda: model.predict(obs, deterministic=True), 50, repeats, device)
    c = Config()
    return {"t_update": t_update, "t_act": t_act, "t_eval": t_eval, "start_steps": hp.get("learning_starts", 0),
            "eval_freq": c.eval_freq, "eval_episodes": c.eval_episodes, "batch_size": bs}


def cpu_name() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo) and its core count, else the platform's word for it."""
    import os
    import platform
    name = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{name}, {os.cpu_count()} cores"


def measure(presets=("td3", "sac", "td7", "td3_ofe", "ha3c", "ha3c_lstm"), peers=("sb3:sac", "sb3:td3", "sb3:tqc"),
            env_id: str = "HalfCheetah-v4", repeats: int = 5, device=None, progress=print) -> dict:
    """Hours per 1M steps of env_id for each preset and each installed peer, from one process."""
    from ...model_io import pick_device
    from ..peers import PEERS
    dev = pick_device(device)
    t_env, T = env_step_s(env_id, repeats)
    out = {"env": env_id, "steps": STEPS, "torch": torch.__version__, "threads": torch.get_num_threads(),
           "device": torch.cuda.get_device_name(dev) if dev.type == "cuda" else f"CPU: {cpu_name()}",
           "t_env": t_env, "time_limit": T, "repeats": repeats, "rows": [], "skipped": []}
    jobs = [("preset", p) for p in presets] + [("peer", p) for p in peers]
    for kind, name in jobs:
        try:
            parts = preset_parts(name, env_id, dev, repeats) if kind == "preset" else peer_parts(name, env_id, dev, repeats)
        except (RuntimeError, ImportError) as e:               # a peer whose library is missing
            out["skipped"].append(f"{name}: {str(e).splitlines()[0]}")
            continue
        h = hours(parts["t_update"], parts["t_act"], parts["t_eval"], t_env, parts["start_steps"],
                  parts["eval_freq"], parts["eval_episodes"], T)
        row = {"algo": name, "kind": kind, "hours_per_1M": round(h, 2), **{k: (round(v, 6) if isinstance(v, float) else v)
                                                                          for k, v in parts.items()}}
        out["rows"].append(row)
        if progress:
            progress(f"{name:10s} {h:7.2f} h per 1M steps (update {parts['t_update'] * 1e3:.1f} ms at batch {parts['batch_size']})",
                     flush=True)
    return out


def format_table(res: dict) -> str:
    """A running-time result as the table notebook 07 prints."""
    lines = [f"{res['env']}, hours per {res['steps']:,} steps on {res['device']} ({res['threads']} threads, torch {res['torch']}); "
             f"env.step {res['t_env'] * 1e3:.3f} ms", "",
             f"{'algo':10s} {'hours':>7s} {'update ms':>10s} {'batch':>6s} {'act ms':>7s} {'eval act ms':>12s}"]
    for r in res["rows"]:
        lines.append(f"{r['algo']:10s} {r['hours_per_1M']:7.2f} {r['t_update'] * 1e3:10.2f} {r['batch_size']:6d} "
                     f"{r['t_act'] * 1e3:7.3f} {r['t_eval'] * 1e3:12.3f}")
    lines += [f"skipped: {s}" for s in res["skipped"]]
    return "\n".join(lines)


def plot(res: dict, ax=None):
    """Bar chart of hours per 1M steps, this package's presets and the peers apart by colour."""
    import matplotlib.pyplot as plt
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.2))
    rows = sorted(res["rows"], key=lambda r: r["hours_per_1M"])
    colours = ["tab:blue" if r["kind"] == "preset" else "tab:grey" for r in rows]
    ax.barh([r["algo"] for r in rows], [r["hours_per_1M"] for r in rows], color=colours)
    for i, r in enumerate(rows):
        ax.text(r["hours_per_1M"], i, f" {r['hours_per_1M']:.1f}", va="center", fontsize=8)
    ax.set_xlabel(f"hours per $10^6$ steps of {res['env']}")
    ax.set_title(f"{res['device']}, {res['threads']} threads (blue: this package; grey: Stable-Baselines3)", fontsize=9)
    return ax
