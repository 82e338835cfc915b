"""Optional TensorBoard logging of a training run (`train --tensorboard DIR`), for watching a
run live: per training step the losses, the value-clip bounds and the update rate; per
episode the training return; per evaluation the evaluation returns.

    tensorboard --logdir DIR

Needs the `tensorboard` package (``pip install 'ha3c_teach[tensorboard]'``).
"""
from __future__ import annotations

import time
from pathlib import Path

RATE_EVERY = 100        # training steps over which the update rate is measured


def check_log_dir(log_dir: str | Path | None) -> None:
    """Refuse, before any training, a --tensorboard that is a file or a missing package (one line)."""
    if log_dir is None:
        return
    if Path(log_dir).exists() and not Path(log_dir).is_dir():
        raise FileExistsError(f"--tensorboard {log_dir} is a file, not a folder; choose a folder for the TensorBoard logs")
    try:
        from torch.utils.tensorboard import SummaryWriter  # noqa: F401
    except ImportError:
        raise RuntimeError("--tensorboard needs the tensorboard package: pip install 'ha3c_teach[tensorboard]'") from None


class TensorBoardLog:
    """TensorBoard scalars of a run (`train --tensorboard DIR`): losses per update, returns per episode and
    evaluation."""
    def __init__(self, log_dir: str | Path, purge_step: int | None = None):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise RuntimeError("--tensorboard needs the tensorboard package: pip install 'ha3c_teach[tensorboard]'") from None
        # purge_step: a resumed run drops what an earlier attempt logged after its saved state.
        self.writer = SummaryWriter(str(log_dir), purge_step=purge_step or None)
        self._mark = None

    def training_step(self, agent, info: dict) -> None:
        """Scalars of one update (info: what agent.train_step returned), at its training step."""
        step = agent.training_steps
        w = self.writer
        for key, value in info.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                w.add_scalar(f"train/{key}", value, step)
        w.add_scalar("value_clip/q_min", agent.q_min, step)            # the bounds of eq. 3's clip
        w.add_scalar("value_clip/q_max", agent.q_max, step)
        w.add_scalar("value_clip/running_min", agent.running_min, step)
        w.add_scalar("value_clip/running_max", agent.running_max, step)
        now = time.perf_counter()
        if self._mark is None or step < self._mark[0]:
            self._mark = (step, now)
        elif step - self._mark[0] >= RATE_EVERY:
            w.add_scalar("train/updates_per_s", (step - self._mark[0]) / max(now - self._mark[1], 1e-9), step)
            self._mark = (step, now)

    def episode(self, env_step: int, episode_return: float) -> None:
        """Log an episode's return at its env step."""
        self.writer.add_scalar("rollout/episode_return", episode_return, env_step)

    def evaluation(self, row: dict, updates_per_s: float | None = None) -> None:
        """Log an evaluation row (and the update rate since the last one)."""
        for key in ("return_mean", "return_std", "best_return_mean"):
            self.writer.add_scalar(f"eval/{key}", row[key], row["step"])
        if updates_per_s is not None:
            self.writer.add_scalar("eval/updates_per_s_since_last", updates_per_s, row["step"])

    def flush(self) -> None:
        """Write what is buffered."""
        self.writer.flush()

    def close(self) -> None:
        """Flush and close the log."""
        self.writer.close()
