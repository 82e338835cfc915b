"""The online training loop (paper Algorithm 1, App. F), in the order of TD7's `main.py`.

    evaluate the untrained policy (step 0)
    for t = 1..T:
        a_t = uniform random                   until the warm-up ends (allow_train)
              mu(f(s_{k,t}), s_t) + noise       afterwards
        step the env, store (s_t, a_t, r_t, s_{t+1}) once in the k-order replay
        without checkpoints: one update per env step once allow_train
        at an episode end:
            with checkpoints and allow_train: assess the policy, train a burst of as
                many updates as steps collected (policy_checkpoints.py)
            the first episode that ends after start_steps steps sets allow_train
            (after the burst check, as in TD7: that episode trains no burst)
        every eval_freq steps: eval_episodes episodes without noise, with the
            checkpoint policy where checkpoints are on (rollout.py)

The loop is a small state machine so that it can stop and resume between any two
env steps and between any two updates of a burst (`pending_updates` counts the
updates still owed, `eval_due` an evaluation still owed).  The rules it follows
where the paper is silent are docs/decisions.md D9-D10.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from . import model_io, results, segments
from .agent import native_bf16, resolve_amp
from .families import build_agent
from .config import PRESETS, Config, env_overrides
from .envs import (ActionScaler, env_version, get_env_state, make_env, max_episode_steps, resolve_env_id, set_env_state,
                   suite)
from .history import RollingWindow
from .policy_checkpoints import CheckpointTracker
from .replay import KOrderReplay
from .rollout import run_episode
from .thread_probe import same_bits_at_every_count
from .threads import ThreadPolicy, count_may_move, resume_threads


class NonFiniteLoss(RuntimeError):
    """A loss turned NaN or infinite: the run stops and keeps its last good state."""
    pass


@dataclass
class Trainer:
    """One run of the online loop (Algorithm 1 in TD7's order): warm-up, bursts, evaluations, resumable state and
    the run folder."""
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
    save_every: int = 10_000
    handle_signals: bool = False
    evaluations: list = field(default_factory=list)
    tensorboard: str | Path | None = None       # a folder: TensorBoard scalars per training step (tblog.py)
    layout: str = "one seed in this process"    # or how `multiseed.train_seeds` ran it beside other seeds
    threads: int | None = None                   # torch threads; None: share the cores with other runs (threads.py)
    threads_resumed: bool = False                # threads is the count the run started with (Trainer.resume)
    segments: list = field(default_factory=list)  # the pieces the run was made in, one per process (segments.py)

    def __post_init__(self):
        if self.steps <= 0:
            raise ValueError(f"steps={self.steps} must be a positive number of environment steps")
        self.device = model_io.pick_device(self.device)
        self.cfg = resolve_amp(self.cfg, self.device)           # amp=auto decided once, kept on resume (D33)
        self.env_id = resolve_env_id(self.env_id)               # dmc:walker-run -> dm_control/walker-run-v0
        self.env, self.eval_env = make_env(self.env_id), make_env(self.env_id)
        self.scaler = ActionScaler(self.env.action_space)
        d, A = self.env.observation_space.shape[0], self.env.action_space.shape[0]
        self.agent = build_agent(d, A, self.cfg, device=self.device, seed=self.seed)
        self.replay = KOrderReplay(d, A, self.cfg.window, capacity=self.cfg.buffer_size,
                                   lap=self.cfg.lap, device=self.device, seed=self.seed)
        self.window = RollingWindow(self.cfg.window, d, device=self.device)
        self.eval_window = RollingWindow(self.cfg.window, d, device=self.device)
        self.tracker = CheckpointTracker.from_config(self.cfg)
        self.rng = np.random.default_rng(self.seed)
        self.t = 0
        self.allow_train = False
        self.wall_s = 0.0
        self.best_return = -math.inf
        self.pending_updates, self.eval_due = 0, True          # TD7 evaluates at step 0
        self.obs = None
        self.ep_return, self.ep_steps, self.last_return = 0.0, 0, float("nan")
        self._stop_requested, self.stopped, self._last_save = False, None, 0
        self._tb = None
        self._threads = None
        self._t0 = self._seg_t0 = time.perf_counter()
        self._segment_open = False
        self.commit = results.git_commit()          # the code this process runs, taken at the start

    # ------------------------------------------------------------ evaluation
    def evaluate(self) -> dict:
        """One evaluation: eval_episodes episodes without exploration noise (the checkpoint policy when checkpoints
        are on); appends and returns its row."""
        returns = []
        for i in range(self.cfg.eval_episodes):
            seed = self.seed + 10_000 if not self.evaluations and i == 0 else None
            returns.append(run_episode(self.agent, self.eval_env, self.eval_window, self.scaler, seed=seed)["return"])
        returns = np.asarray(returns)
        self.best_return = max(self.best_return, float(returns.mean()))
        row = {"step": self.t, "return_mean": float(returns.mean()), "return_std": float(returns.std()),
               "return_min": float(returns.min()), "return_max": float(returns.max()),
               "best_return_mean": self.best_return, "training_steps": self.agent.training_steps,
               "wall_s": round(self.wall_s + time.perf_counter() - self._t0, 2)}
        self.evaluations.append(row)
        return row

    # -------------------------------------------------------------- training
    def _update_once(self) -> None:
        self.tracker.before_training_step(self.agent.training_steps)
        self.after_update(self.agent.train_step(self.replay))

    def after_update(self, info: dict) -> None:
        """The loop's part of one update, after the agent's (also `multiseed.train_seeds`'s)."""
        if not math.isfinite(info["critic_loss"]) or not math.isfinite(info.get("encoder_loss", 0.0)):
            raise NonFiniteLoss(f"non-finite loss at training step {self.agent.training_steps} "
                                f"(critic {info['critic_loss']}, encoder {info.get('encoder_loss')}); the last good "
                                "state is kept; try smaller learning rates")
        if self._tb is not None:
            self._tb.training_step(self.agent, info)
        self.pending_updates -= 1

    def request_stop(self, *_) -> None:
        """Ask the loop to save a resumable state at the next safe point and return
        (the SIGINT / SIGTERM handler).  A second request stops at once."""
        if self._stop_requested:
            raise KeyboardInterrupt
        self._stop_requested = True

    def _start_episode(self) -> None:
        obs, _ = self.env.reset(seed=self.seed) if self.t == 0 else self.env.reset()
        self.obs = obs
        self.window.reset(obs)
        self.ep_return, self.ep_steps = 0.0, 0

    def _env_step(self) -> None:
        cfg = self.cfg
        self.t += 1
        if self.allow_train:
            a = self.agent.act(self.window.current(), explore=True)
        else:                                                  # warm-up: uniform random actions
            a = self.rng.uniform(-1.0, 1.0, self.agent.action_dim).astype(np.float32)
        next_obs, r, term, trunc, _ = self.env.step(self.scaler.to_env(a))
        self.replay.add(self.obs, a, r, next_obs, term, trunc)
        self.ep_return += float(r)
        self.ep_steps += 1
        self.obs = next_obs
        self.window.push(next_obs)
        if self.allow_train and not cfg.checkpoints:
            self.pending_updates = 1
        if term or trunc:
            if self.allow_train and cfg.checkpoints:
                self.pending_updates = self.tracker.episode_end(self.agent, self.ep_steps, self.ep_return)
            # TD7: `if t >= timesteps_before_training` with its 0-based t = self.t - 1.
            if self.t > cfg.start_steps:
                self.allow_train = True
            self.last_return = self.ep_return
            if self._tb is not None:
                self._tb.episode(self.t, self.ep_return)
            self._start_episode()
        self.eval_due = self.t % cfg.eval_freq == 0

    def run(self) -> list[dict]:
        """Run (or continue) until `steps` env steps.  Returns the evaluations."""
        self.begin()
        try:
            while self.advance():
                pass
        except BaseException:
            self.end(save=False)
            raise
        self.end()
        return self.evaluations

    def begin(self) -> None:
        """Set up a run or its continuation: the folder, the first episode, the progress bar,
        the signal handlers and the TensorBoard log."""
        import signal
        from tqdm.auto import tqdm
        self._t0 = time.perf_counter()
        policy = ThreadPolicy(self.threads, resumed=self.threads_resumed, moves=count_may_move(self.cfg))
        if policy.moving:                        # a count that may move: this CPU asked first (D41)
            policy.moves = same_bits_at_every_count(self.cfg, self.agent.state_dim, self.agent.action_dim, self.device)
        self._threads = policy.__enter__()       # left in `end`
        self._old_handlers = {}
        try:
            self._begin_rest(signal, tqdm)
        except BaseException:                    # a failed start holds nothing: the run is not counted
            for sig, h in self._old_handlers.items():
                signal.signal(sig, h)
            self._threads.__exit__(None, None, None)
            raise
        self._seg_t0, self._segment_open = time.perf_counter(), True          # this process's piece of the run
        self.segments.append(segments.open_segment(commit=self.commit, device=self.device,
                                                   threads=self._threads.threads, step=self.t,
                                                   training_steps=self.agent.training_steps))

    def _begin_rest(self, signal, tqdm) -> None:
        if self.out is not None:
            self.out = Path(self.out)
            self.out.mkdir(parents=True, exist_ok=True)
        if self.obs is None:
            self.env.action_space.seed(self.seed)
            self._start_episode()
        if self.handle_signals:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old_handlers[sig] = signal.signal(sig, self.request_stop)
        self._bar = tqdm(total=self.steps, initial=self.t, disable=not self.progress,
                         desc=f"{self.preset} {self.env_id}", unit="step", mininterval=2.0)
        self._rate_mark = (self.agent.training_steps, time.perf_counter())
        if self.tensorboard is not None and self._tb is None:
            from .tblog import TensorBoardLog
            self._tb = TensorBoardLog(self.tensorboard, purge_step=self.agent.training_steps)

    def advance(self) -> bool:
        """Do the next piece of work -- an update still owed (a burst at an episode end, or
        one step's update), an evaluation still owed, or one env step -- then the safe point.
        False when the run has reached `steps` or stopped."""
        with self._stop_on_non_finite():
            if self.pending_updates > 0:
                self._update_once()
            elif self.eval_due:
                self._evaluate_and_report()
            elif self.t >= self.steps:
                return False
            else:
                self._env_step()
                self._bar.update(1)
        self.safe_point()
        return not self.stopped

    def apply_update(self, info: dict) -> None:
        """`advance` for an update the agent has already made (`multiseed.train_seeds`)."""
        with self._stop_on_non_finite():
            self.after_update(info)
        self.safe_point()

    @contextlib.contextmanager
    def _stop_on_non_finite(self):
        try:
            yield
        except NonFiniteLoss as e:
            self.stopped = f"non-finite loss: {e}"
            if self.out is not None:
                self.write(final=False)             # marks the run as stopped; state.pt stays the last good one
            raise

    def _evaluate_and_report(self) -> None:
        row = self.evaluate()
        self.eval_due = False
        now, (last_updates, last_time) = time.perf_counter(), self._rate_mark
        ups = (self.agent.training_steps - last_updates) / max(now - last_time, 1e-9)
        self._rate_mark = (self.agent.training_steps, now)
        self._bar.set_postfix(eval=f"{row['return_mean']:.0f}", ret=f"{self.last_return:.0f}", upd_s=f"{ups:.0f}")
        if self._tb is not None:
            self._tb.evaluation(row, ups)
        if self.out is not None:
            self.write(final=False)

    def safe_point(self) -> None:
        """Everything before is complete: a sharing run's threads decided again when due (threads.py,
        D41); save a resumable state when one is due or a stop was asked for (and then stop)."""
        self._threads.tick(self.t)
        if self._stop_requested or (self.out is not None and self.save_every and
                                    self.t - self._last_save >= self.save_every and self.pending_updates == 0):
            if self.out is not None:
                self.save_state()
            if self._stop_requested:
                self.stopped = "interrupted"

    def end(self, save: bool = True) -> None:
        """Close the bar and the log, restore the signal handlers; with save (the loop ended
        without an exception), save the state and write the results (final when complete)."""
        import signal
        self._bar.close()
        if self._tb is not None:
            self._tb.flush()
        for sig, h in self._old_handlers.items():
            signal.signal(sig, h)
        self.wall_s += time.perf_counter() - self._t0
        self._t0 = time.perf_counter()
        try:
            if save and self.out is not None:
                if not self.stopped:
                    self.save_state()
                self.write(final=not self.stopped)
        finally:
            if self._segment_open:                 # this process's piece ends here
                ended = self._segment_end(final=True) if save and not self.stopped else (self.stopped or "failed")
                self.segments, self._segment_open = self._segments_now(ended), False
            self._threads.__exit__(None, None, None)

    def _segment_end(self, final: bool) -> str:
        """How this process's piece of the run stands: finished, stopped (and why), or still running."""
        return "finished" if final else (self.stopped or ("interrupted" if self._stop_requested else "running"))

    def _segments_now(self, ended: str) -> list:
        """The run's segments with this process's piece brought up to now (segments.py)."""
        if not self._segment_open:
            return list(self.segments)
        now = segments.advance(self.segments[-1], step=self.t, training_steps=self.agent.training_steps,
                               wall_s=time.perf_counter() - self._seg_t0, ended=ended)
        if self._threads is not None and self._threads.changes:       # [step, threads] from that step on (D41)
            now["thread_changes"] = [list(c) for c in self._threads.changes]
        return self.segments[:-1] + [now]

    # ---------------------------------------------------------- resume state
    _LOOP = ("t", "allow_train", "pending_updates", "eval_due", "ep_return", "ep_steps", "last_return", "best_return")

    def state_dict(self) -> dict:
        """Everything a resume needs: agent, replay, checkpoint tracker, loop counters, env states, random
        generators, threads."""
        loop = {k: getattr(self, k) for k in self._LOOP}
        loop["wall_s"] = self.wall_s + time.perf_counter() - self._t0
        return {"env_id": self.env_id, "config": self.cfg.to_dict(), "seed": self.seed, "steps": self.steps,
                "preset": self.preset, "budget": self.budget, "command": self.command,
                "agent": self.agent.state_dict(), "replay": self.replay.state_dict(), "tracker": self.tracker.state_dict(),
                "loop": loop, "evaluations": self.evaluations, "obs": torch.as_tensor(np.asarray(self.obs)),
                "window": self.window.state_dict(),
                "rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                "threads": None if not self._threads or self._threads.moving else self._threads.threads,   # D41
                "segments": self._segments_now("interrupted" if self._stop_requested else "saved"),
                "env": get_env_state(self.env), "eval_env": get_env_state(self.eval_env)}

    def save_state(self) -> None:
        """Write out/state.pt atomically: a kill during the write leaves the previous state intact."""
        model_io.save_state(self.state_dict(), self.out / "state.pt")
        self._last_save = self.t
        self.write(final=False)

    def load_state_dict(self, d: dict) -> None:
        """Restore what `state_dict` saved."""
        self.agent.load_state_dict(d["agent"])
        self.replay.load_state_dict(d["replay"])
        self.tracker.load_state_dict(d["tracker"])
        for key in self._LOOP + ("wall_s",):
            setattr(self, key, d["loop"][key])
        self.evaluations = list(d["evaluations"])
        self.segments = [dict(s) for s in d.get("segments", [])]
        if self.segments and self.segments[-1]["ended"] == "saved":   # its process went on past this save, then ended
            self.segments[-1]["ended"] = f"cut off after its last save (step {self.segments[-1]['step_to']})"
        self.obs = d["obs"].numpy()
        self.window.load_state_dict(d["window"])
        self.rng.bit_generator.state = d["rng"]
        torch.set_rng_state(d["torch_rng"])
        self.env.reset()                                  # arms the wrappers; the state below replaces it
        set_env_state(self.env, d["env"])
        self.eval_env.reset()
        set_env_state(self.eval_env, d["eval_env"])
        self._last_save = self.t

    @classmethod
    def resume(cls, out: str | Path, steps: int | None = None, state: dict | None = None, **kwargs) -> "Trainer":
        """Rebuild a Trainer from out/state.pt (or from `state`, that file already
        loaded); `steps` (the total) may extend the run.  A run started with a count of threads of its
        own keeps it: `threads=` another count is refused unless `threads_override=True`."""
        d = state if state is not None else model_io.load_state(Path(out) / "state.pt")
        cfg = Config.from_dict(d["config"])
        run_json = Path(out) / "run.json"
        try:
            info = json.loads(run_json.read_text()) if run_json.exists() else None
        except (OSError, ValueError):          # unreadable: nothing to check against; the resume rewrites it
            info = None
        if info is not None:
            _check_state_matches_run(out, d, info)
        if cfg.amp == "auto" and info is not None:    # saved before auto was decided once: the precision it ran in
            ran = info.get("precision")
            if ran:
                cfg = dataclasses.replace(cfg, amp="bf16" if ran == "bf16 autocast" else "off")
        threads, kept = resume_threads(d.get("threads"), kwargs.get("threads"), kwargs.pop("threads_override", False))
        kwargs.update(threads=threads, threads_resumed=kept)       # a count of its own kept, a sharing run shares (D41)
        trainer = cls(d["env_id"], cfg, steps=steps or d["steps"], seed=d["seed"], out=out,
                      preset=d["preset"], budget=d["budget"], **kwargs)
        if trainer.steps < d["loop"]["t"]:
            raise ValueError(f"--steps {trainer.steps} is below the {d['loop']['t']} steps this run has already done")
        trainer.load_state_dict(d)
        if not trainer.segments and info is not None:      # begun before segments were recorded
            trainer.segments = [segments.from_run_json(info, d["loop"])]
        return trainer

    # --------------------------------------------------------------- results
    def info(self, final: bool) -> dict:
        """run.json: provenance (versions, commit, machine, device, threads, precision), config, budget and
        progress."""
        return {
            "preset": self.preset, "env_id": self.env_id, "env_version": env_version(self.env),
            "env_suite": suite(self.env_id), "env_max_episode_steps": max_episode_steps(self.env),
            "command": self.command, "seed": self.seed, "steps": self.steps, "steps_done": self.t, "finished": final,
            "stopped": self.stopped, "budget": self.budget, "config": self.cfg.to_dict(),
            "env_overrides": env_overrides(self.preset, self.env_id) if self.preset in PRESETS else None,
            "device": str(self.device), "precision": "bf16 autocast" if self.agent.bf16 else "fp32",
            "bf16_hardware": (("native" if native_bf16(self.device) else "emulated") if self.agent.bf16 else None),
            "torch_threads": torch.get_num_threads(), "threads": self._threads.describe() if self._threads else None,
            "layout": self.layout,
            "packages": results.package_versions(), "git_commit": self.commit,
            "machine": results.machine(), "wall_s": round(self.wall_s + (0 if final else time.perf_counter() - self._t0), 2),
            "training_steps": self.agent.training_steps, "segments": self._segments_now(self._segment_end(final)),
        }

    def write(self, final: bool) -> None:
        """Write evaluations.csv and run.json; when final, also model.pt and the visited states."""
        results.write_evaluations(self.out, self.evaluations)
        results.write_run_json(self.out, self.info(final))
        if final:
            model_io.save_model(self.agent, self.out / "model.pt", self.env_id)
            if self.save_states:
                model_io.save_visited_states(self.replay, self.out / "visited_states.npz", self.save_states, self.seed)


def _check_state_matches_run(out, state: dict, info: dict) -> None:
    """Refuse a state.pt that belongs to another run than the folder's run.json (a state copied into the wrong
    folder), before anything is written: a resume would continue the other run and overwrite this one's files."""
    saved = Config.from_dict(state["config"]).to_dict()
    ran = Config.from_dict(info["config"]).to_dict() if "config" in info else {}
    clash = [f"{k} {state.get(k)!r} (run.json: {info.get(k)!r})" for k in ("preset", "env_id", "seed", "budget")
             if k in info and state.get(k) != info.get(k)]
    if "config" in info:
        amp_unresolved = "auto" in (saved.get("amp"), ran.get("amp"))
        clash += [f"{k}={saved.get(k)!r} (run.json: {ran.get(k)!r})" for k in sorted(set(saved) | set(ran))
                  if saved.get(k) != ran.get(k) and not (k == "amp" and amp_unresolved)]
    if clash:
        raise ValueError(f"{Path(out) / 'state.pt'} is not the state of the run in {Path(out) / 'run.json'}: "
                         f"{', '.join(clash[:4])}{' ...' if len(clash) > 4 else ''}; nothing was written (put back "
                         "this run's own state.pt, or resume the run the state belongs to in its own folder)")
