"""The SAC family through the agent seam (paper H.3: HA3C-SAC against SAC and SALE-SAC, Table 8).

SAC (Haarnoja et al., 2018, "Soft Actor-Critic Algorithms and Applications"): a
tanh-squashed Gaussian policy pi, twin Q, a target critic and no target actor, and an
entropy coefficient alpha_ent (SAC's "temperature"; not LAP's alpha) tuned so that the
policy's entropy stays near a target, -|A|.  One update, in this order:

    y        = r + gamma * not_done * (min_i Q^T_i(s', a') - alpha_ent * log pi(a'|s')),  a' ~ pi(.|s')
    critic:  MSE of Q_i(s, a) against y (LAP-Huber with LAP)          -- HA3C.critic_loss
    actor:   mean(alpha_ent * log pi(a~|s) - min_i Q_i(s, a~)),       a~ ~ pi(.|s), reparameterised
    entropy: -mean(log alpha_ent * (log pi(a~|s) + target_entropy)),  the actor's a~, detached
    targets: Polyak, critic_target <- (1 - tau) critic_target + tau critic, every update (sac);
             TD7's hard refresh every t_tar updates (sale_sac, ha3c_sac; docs/decisions.md D21)

`SACAgent` subclasses `HA3C`.  HA3C's: the encoder loss (eq. 1), the critic loss through
sigma^F (MSE or LAP-Huber), the LAP priorities, the value-clip bookkeeping, save/load and
`train_step`.  SAC's own: the Gaussian actor (`nets.GaussianActor`), the soft target with
its entropy term, the actor and entropy losses, the critic-only target refreshes, acting.
All policy noise comes from `self.generator`, so runs are reproducible and resume exactly.

With an encoder (SALE-SAC, HA3C-SAC) every network reads the encoder it was trained with
(docs/decisions.md D21): actor and critic read sigma^F; the target critic reads sigma^T;
the next action a' is drawn from the current actor, so it reads sigma^F(s').
The entropy coefficient used in one update's target and actor loss is the one from
before that update's entropy step (`info["entropy_coef"]`).
"""
from __future__ import annotations

import math

import torch

from .agent import HA3C, lap_priority, make_adam
from .config import Config
from .nets import GaussianActor


class SACAgent(HA3C):
    """The SAC family (SAC, SALE-SAC, HA3C-SAC by config, H.3): a tanh-Gaussian actor, the soft target with the
    entropy term, entropy tuning; HA3C's update otherwise."""
    actor_class = GaussianActor

    def __init__(self, state_dim: int, action_dim: int, cfg: Config | None = None,
                 device: str | torch.device = "cpu", seed: int = 0):
        cfg = cfg or Config(agent="sac")
        if cfg.agent != "sac":
            raise ValueError(f"SACAgent needs a config with agent='sac', not agent={cfg.agent!r} (use families.build_agent)")
        super().__init__(state_dim, action_dim, cfg, device=device, seed=seed)
        self.actor_target = None                 # no target actor: a' is sampled from pi itself
        self.target_entropy = -cfg.target_entropy_scale * action_dim
        self.log_entropy_coef = torch.full((1,), math.log(cfg.entropy_coef_init), device=self.device, requires_grad=True)
        self.entropy_opt = make_adam([self.log_entropy_coef], cfg.entropy_lr, cfg.fused_adam)

    @property
    def entropy_coef(self) -> torch.Tensor:
        """alpha_ent = exp(log alpha_ent), detached: (1,)."""
        return self.log_entropy_coef.detach().exp()

    # ------------------------------------------------------------------ acting
    def policy_action(self, actor, s_t, zs, explore: bool) -> torch.Tensor:
        """`HA3C.act`'s action for SAC: explore=True, a ~ pi(.|s) (noise from self.generator);
        explore=False, the mean action tanh(mu(s)).  In [-1, 1]."""
        if explore:
            return actor.sample(s_t, zs, self.generator)[0]
        return torch.tanh(actor(s_t, zs)[0])

    # ----------------------------------------------------------------- losses
    @torch.no_grad()
    def td_target(self, reward, next_window, not_done) -> torch.Tensor:
        """y = r + gamma * not_done * V(s'), V(s') = min_i Q^T_i(s', a') - alpha_ent log pi(a'|s'),
        a' ~ pi(.|s') from the current actor (through sigma^F), Q^T through sigma^T.  With value
        clipping, V(s') is clipped to [Q_min, Q_max] (it is what TD7 clips: the bootstrapped value;
        docs/decisions.md D21).  (B, 1)."""
        c = self.cfg
        s_next = next_window[:, -1]
        if c.encoder:
            zs_actor = self.fixed_encoder.zs(next_window)
            zs = self.fixed_encoder_target.zs(next_window)
        else:
            zs_actor = zs = None
        next_action, log_pi = self.actor.sample(s_next, zs_actor, self.generator)
        zsa = self.fixed_encoder_target.zsa(zs, next_action) if c.encoder else None
        q_next = self.critic_target(s_next, next_action, zsa, zs).min(1, keepdim=True)[0].float()
        v_next = q_next - self.entropy_coef * log_pi
        if c.value_clipping:
            v_next = v_next.clamp(self.q_min, self.q_max)
        target = reward + not_done * c.gamma * v_next
        self.track_targets(float(target.min()), float(target.max()))
        return target

    def actor_loss(self, window, zs=None) -> tuple[torch.Tensor, torch.Tensor]:
        """mean(alpha_ent log pi(a~|s) - min_i Q_i(s, a~)), a~ ~ pi(.|s) reparameterised, z^s from
        sigma^F.  SAC takes the min of the two heads.  -> (loss, log pi(a~|s) of shape (B, 1))."""
        s_t = window[:, -1]
        a, log_pi = self.actor.sample(s_t, zs, self.generator)
        zsa = self.fixed_encoder.zsa(zs, a) if self.cfg.encoder else None
        q = self.critic(s_t, a, zsa, zs).float().min(1, keepdim=True)[0]
        return (self.entropy_coef * log_pi - q).mean(), log_pi

    def entropy_loss(self, log_pi: torch.Tensor) -> torch.Tensor:
        """-mean(log alpha_ent * (log pi + target_entropy)): alpha_ent falls while the entropy
        -log pi is above the target -|A|, and rises while it is below."""
        return -(self.log_entropy_coef * (log_pi.detach() + self.target_entropy)).mean()

    # ----------------------------------------------------------------- update
    def _update(self, batch, run=None) -> dict:
        """SAC's update on this agent (`run` is unused: SAC has no stacked many-seeds path yet)."""
        window, action, reward, next_window, not_done = batch
        c = self.cfg
        self.training_steps += 1
        info = {"entropy_coef": self.entropy_coef.item()}   # the alpha_ent this update's losses use
        if c.encoder:                                          # eq. 1
            info["encoder_loss"] = self.optimizer_step(self.encoder_opt, self.encoder_loss(window, action, next_window))

        target = self.td_target(reward, next_window, not_done)
        loss, td, zs = self.critic_loss(window, action, target)
        info["critic_loss"] = self.optimizer_step(self.critic_opt, loss)
        info["priority"] = lap_priority(td.float(), c.min_priority, c.alpha)

        actor_updated = self.training_steps % c.policy_freq == 0
        if actor_updated:                                     # actor, then alpha_ent from the same sample
            loss, log_pi = self.actor_loss(window, zs)
            info["actor_loss"] = self.optimizer_step(self.actor_opt, loss)
            info["entropy_loss"] = self.optimizer_step(self.entropy_opt, self.entropy_loss(log_pi))
        info["actor_updated"] = actor_updated

        if c.target_update == "hard":                         # TD7: every t_tar steps, with the encoders
            info["targets_updated"] = self.training_steps % c.target_update_rate == 0
            if info["targets_updated"]:
                self.update_targets()
        else:                                                 # SAC: Polyak after every update
            self.soft_update_targets()
            info["targets_updated"] = True
        return info

    def update_targets(self) -> None:
        """TD7's hard refresh in its order (docs/decisions.md D2), without a target actor:
        critic^T <- critic, sigma^T <- sigma^F, sigma^F <- sigma; value-clip bounds refresh."""
        self.refresh_critic_and_encoders()

    @torch.no_grad()
    def soft_update_targets(self) -> None:
        """critic^T <- (1 - tau) critic^T + tau critic."""
        for p, tp in zip(self.critic.parameters(), self.critic_target.parameters()):
            tp.lerp_(p, self.cfg.tau)

    # ------------------------------------------------------------- save / load
    _OPTS = HA3C._OPTS + ("entropy_opt",)

    def state_dict(self) -> dict:
        """HA3C's state plus the entropy coefficient and its optimiser."""
        d = super().state_dict()
        d["log_entropy_coef"] = self.log_entropy_coef.detach().clone()
        return d

    def load_state_dict(self, d: dict) -> None:
        """Restore what `state_dict` saved."""
        super().load_state_dict(d)
        with torch.no_grad():
            self.log_entropy_coef.copy_(d["log_entropy_coef"])
