"""TD7-style policy checkpoints (TD7 §4.3; HA3C Table 5: t_ear, t_lat, T_ear).

The one home of TD7's checkpoint rules: `CheckpointTracker` decides, the loop
asks it at each episode end (`episode_end`) and before each training step
(`before_training_step`); the agent only keeps the two copies (checkpoint_actor,
checkpoint_encoder) that `agent.save_checkpoint()` overwrites (docs/decisions.md D14).

Instead of updating after every step, the agent collects whole episodes with a
fixed policy, and then trains in a burst of as many updates as the steps it
collected.  Each fixed policy is assessed on the episodes it played: on
`max_episodes` of them (t_ear = 1 early, t_lat = 10 after T_ear training
steps), ending early as soon as one episode returns less than the current
checkpoint's minimum.  A policy that survives its assessment with a higher
minimum return than the checkpoint becomes the checkpoint; evaluation uses the
checkpoint actor and encoder.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from .config import Config


@dataclass
class CheckpointTracker:
    """TD7's policy-checkpoint rules: when to assess, when a policy beats the checkpoint, how many updates a burst
    owes (App. F)."""
    t_ear: int = 1
    t_lat: int = 10
    T_ear: int = 750_000
    reset_weight: float = 0.9
    max_episodes: int = 1                # episodes per assessment now (t_ear, later t_lat)
    episodes: int = 0                    # episodes played by the current policy
    steps_collected: int = 0             # steps played by the current policy
    min_return: float = 1e8              # worst return of the current policy
    best_min_return: float = -1e8        # the checkpoint's worst return

    @classmethod
    def from_config(cls, cfg: Config) -> "CheckpointTracker":
        """A tracker with the config's t_ear, t_lat, T_ear and reset weight."""
        return cls(t_ear=cfg.t_ear, t_lat=cfg.t_lat, T_ear=cfg.T_ear,
                   reset_weight=cfg.checkpoint_reset_weight, max_episodes=cfg.t_ear)

    def end_episode(self, ep_steps: int, ep_return: float) -> tuple[bool, int]:
        """Record one finished episode of the current policy.

        Returns (save_checkpoint, n_updates): whether the current policy becomes the
        checkpoint now, and how many training steps to run now (0: keep assessing).
        """
        self.episodes += 1
        self.steps_collected += ep_steps
        self.min_return = min(self.min_return, ep_return)
        if self.min_return < self.best_min_return:      # worse than the checkpoint: stop early
            return False, self._finish_assessment()
        if self.episodes == self.max_episodes:           # survived the whole assessment
            self.best_min_return = self.min_return
            return True, self._finish_assessment()
        return False, 0

    def episode_end(self, agent, ep_steps: int, ep_return: float) -> int:
        """`end_episode`, and copy the agent's policy into its checkpoint when it
        passed; returns the number of training steps to run now (TD7's
        maybe_train_and_checkpoint: the checkpoint is taken before the burst)."""
        save, n = self.end_episode(ep_steps, ep_return)
        if save:
            agent.save_checkpoint()
        return n

    def _finish_assessment(self) -> int:
        n = self.steps_collected
        self.episodes, self.steps_collected, self.min_return = 0, 0, 1e8
        return n

    def before_training_step(self, training_steps: int) -> None:
        """At T_ear training steps, assess longer (t_lat) and relax the bar (TD7)."""
        if training_steps == self.T_ear:
            self.best_min_return *= self.reset_weight
            self.max_episodes = self.t_lat

    def state_dict(self) -> dict:
        """The counters, for resume."""
        return asdict(self)

    def load_state_dict(self, d: dict) -> None:
        """Restore what `state_dict` saved."""
        for key, value in d.items():
            setattr(self, key, value)
