"""The online training loop (paper Algorithm 1, App. F) with evaluation and results.

    for t = 1..T:
        a_t = uniform random                   (t <= start_steps)
              mu(f(s_{k,t}), s_t) + noise       (afterwards)
        step the env, store (s_t, a_t, r_t, s_{t+1}) once in the k-order replay
        with checkpoints:  at each episode end, train in a burst of as many
                           updates as steps were collected (checkpoint.py)
        without:           one update per env step
        every eval_freq steps: eval_episodes episodes without noise, with the
                           checkpoint policy where checkpoints are on
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from . import results
from .agent import HA3C
from .checkpoint import CheckpointTracker
from .config import Config
from .envs import ActionScaler, env_version, make_env
from .history import RollingWindow
from .replay import KOrderReplay


def pick_device(device: str | None = None) -> torch.device:
    if device in (None, "auto"):
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


class NonFiniteLoss(RuntimeError):
    pass


@dataclass
class Trainer:
    env_id: str
    cfg: Config
    steps: int
    seed: int = 0
    out: Path | None = None
    device: str | None = None
    progress: bool = True
    preset: str = "custom"
    budget: str = "paper"
    save_states: int = 5000
    command: str | None = None
    evaluations: list = field(default_factory=list)

    def __post_init__(self):
        if self.steps <= 0:
            raise ValueError(f"steps={self.steps} must be a positive number of environment steps")
        self.device = pick_device(self.device)
        self.env = make_env(self.env_id)
        self.eval_env = make_env(self.env_id)
        self.scaler = ActionScaler(self.env.action_space)
        d = self.env.observation_space.shape[0]
        A = self.env.action_space.shape[0]
        self.agent = HA3C(d, A, self.cfg, device=self.device, seed=self.seed)
        self.replay = KOrderReplay(d, A, self.cfg.window, capacity=min(self.cfg.buffer_size, self.steps * 2 + 10),
                                   lap=self.cfg.lap, device=self.device, seed=self.seed)
        self.window = RollingWindow(self.cfg.window, d, device=self.device)
        self.eval_window = RollingWindow(self.cfg.window, d, device=self.device)
        self.tracker = CheckpointTracker.from_config(self.cfg)
        self.rng = np.random.default_rng(self.seed)
        self.t = 0
        self.allow_train = False
        self.wall_s = 0.0
        self.best_return = -math.inf

    # ------------------------------------------------------------ evaluation
    def evaluate(self) -> dict:
        use_ckpt = self.cfg.checkpoints
        returns = []
        for i in range(self.cfg.eval_episodes):
            obs, _ = self.eval_env.reset(seed=self.seed + 10_000 + i) if not self.evaluations and i == 0 else self.eval_env.reset()
            w = self.eval_window.reset(obs)
            total, done = 0.0, False
            while not done:
                a = self.agent.act(w, explore=False, use_checkpoint=use_ckpt)
                obs, r, term, trunc, _ = self.eval_env.step(self.scaler.to_env(a))
                total += float(r)
                done = term or trunc
                w = self.eval_window.push(obs)
            returns.append(total)
        returns = np.asarray(returns)
        self.best_return = max(self.best_return, float(returns.mean()))
        row = {"step": self.t, "return_mean": float(returns.mean()), "return_std": float(returns.std()),
               "return_min": float(returns.min()), "return_max": float(returns.max()),
               "best_return_mean": self.best_return, "training_steps": self.agent.training_steps,
               "wall_s": round(self.wall_s + time.perf_counter() - self._t0, 2)}
        self.evaluations.append(row)
        return row

    # -------------------------------------------------------------- training
    def _train(self, n: int) -> None:
        for _ in range(n):
            self.tracker.before_training_step(self.agent.training_steps)
            info = self.agent.train_step(self.replay)
            if not math.isfinite(info["critic_loss"]) or not math.isfinite(info.get("encoder_loss", 0.0)):
                raise NonFiniteLoss(f"non-finite loss at training step {self.agent.training_steps}: "
                                    f"critic {info['critic_loss']}, encoder {info.get('encoder_loss')}; "
                                    "try a smaller learning rate")

    def run(self) -> list[dict]:
        from tqdm.auto import tqdm
        cfg = self.cfg
        self._t0 = time.perf_counter()
        if self.out is not None:
            self.out = Path(self.out)
            self.out.mkdir(parents=True, exist_ok=True)
            self.write(final=False)
        obs, _ = self.env.reset(seed=self.seed)
        self.env.action_space.seed(self.seed)
        w = self.window.reset(obs)
        ep_return, ep_steps, last_return = 0.0, 0, float("nan")
        bar = tqdm(total=self.steps, disable=not self.progress, desc=f"{self.preset} {self.env_id}", unit="step",
                   mininterval=2.0)
        last_updates, last_time = 0, time.perf_counter()
        while self.t < self.steps:
            self.t += 1
            if self.t <= cfg.start_steps:
                a = self.rng.uniform(-1.0, 1.0, self.agent.action_dim).astype(np.float32)
            else:
                a = self.agent.act(w, explore=True)
            next_obs, r, term, trunc, _ = self.env.step(self.scaler.to_env(a))
            self.replay.add(obs, a, r, next_obs, term, trunc)
            ep_return += float(r)
            ep_steps += 1
            obs = next_obs
            w = self.window.push(obs)

            if self.allow_train and not cfg.checkpoints:
                self._train(1)
            if term or trunc:
                if self.allow_train and cfg.checkpoints:
                    save, n = self.tracker.end_episode(ep_steps, ep_return)
                    if save:
                        self.agent.save_checkpoint()
                    self._train(n)
                if self.t >= cfg.start_steps:
                    self.allow_train = True
                last_return = ep_return
                obs, _ = self.env.reset()
                w = self.window.reset(obs)
                ep_return, ep_steps = 0.0, 0

            if self.t % cfg.eval_freq == 0:
                row = self.evaluate()
                if self.out is not None:
                    self.write(final=False)
                now = time.perf_counter()
                ups = (self.agent.training_steps - last_updates) / max(now - last_time, 1e-9)
                last_updates, last_time = self.agent.training_steps, now
                bar.set_postfix(eval=f"{row['return_mean']:.0f}", ret=f"{last_return:.0f}", upd_s=f"{ups:.0f}")
            bar.update(1)
        bar.close()
        self.wall_s += time.perf_counter() - self._t0
        if self.out is not None:
            self.write(final=True)
        return self.evaluations

    # --------------------------------------------------------------- results
    def info(self, final: bool) -> dict:
        spec = self.env.spec
        return {
            "preset": self.preset, "env_id": self.env_id, "env_version": env_version(self.env),
            "env_max_episode_steps": spec.max_episode_steps if spec else None,
            "command": self.command, "seed": self.seed, "steps": self.steps, "steps_done": self.t, "finished": final,
            "budget": self.budget, "config": self.cfg.to_dict(),
            "device": str(self.device), "torch_threads": torch.get_num_threads(),
            "packages": results.package_versions(), "git_commit": results.git_commit(),
            "machine": results.machine(), "wall_s": round(self.wall_s if final else time.perf_counter() - self._t0, 2),
            "training_steps": self.agent.training_steps,
        }

    def write(self, final: bool) -> None:
        results.write_evaluations(self.out, self.evaluations)
        results.write_run_json(self.out, self.info(final))
        if final:
            save_model(self.agent, self.out / "model.pt", self.env_id)
            if self.save_states:
                save_visited_states(self.replay, self.out / "visited_states.npz", self.save_states, self.seed)


def save_model(agent: HA3C, path: Path, env_id: str) -> None:
    import io, os
    buf = io.BytesIO()
    torch.save({"format": "ha3c_teach.model/1", "env_id": env_id, "config": agent.cfg.to_dict(),
                "state_dim": agent.state_dim, "action_dim": agent.action_dim, "agent": agent.state_dict()}, buf)
    tmp = Path(str(path) + ".tmp")
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)


def load_model(path: str | Path, device: str = "cpu") -> HA3C:
    """Load a model.pt written by `save_model`.  Uses weights_only=True: no code in
    the file can run."""
    try:
        d = torch.load(path, map_location=device, weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means "not our file"
        raise ValueError(f"{path} is not a ha3c_teach model file ({type(e).__name__})") from None
    if not isinstance(d, dict) or d.get("format") != "ha3c_teach.model/1":
        raise ValueError(f"{path} is not a ha3c_teach model file (no 'ha3c_teach.model/1' marker)")
    agent = HA3C(d["state_dim"], d["action_dim"], Config.from_dict(d["config"]), device=device)
    agent.load_state_dict(d["agent"])
    return agent


def save_visited_states(replay: KOrderReplay, path: Path, n: int, seed: int) -> None:
    """A uniform subsample of n stored transitions: the state reached s_{t+1}, the
    reward r_t of reaching it, and the env step at which it was stored."""
    rows = torch.nonzero(replay.priority[: replay.size] > 0).squeeze(1)      # sampleable transitions
    rng = np.random.default_rng(seed)
    pick = torch.as_tensor(np.sort(rng.choice(len(rows), size=min(n, len(rows)), replace=False)), dtype=torch.long)
    rows = rows[pick]
    np.savez_compressed(path, states=replay.state[(rows + 1) % replay.capacity].cpu().numpy(),
                        rewards=replay.reward[rows, 0].cpu().numpy(), rows=rows.cpu().numpy())
