"""Solutions to notebook 03b's exercises."""
from ha3c_teach.course.exercises import nb03b as exercises


# Exercise A.  TD3's target, piece by piece (Background section of the notebook):
#   s'  = the last state of the next window (k = 1 for the td3 preset: the window is one state)
#   a'  = mu'(s') + noise, clamped to the action range [-1, 1]        (target policy smoothing)
#   q'  = both heads of the target critic at (s', a'), the smaller one (twin critics)
#   y   = r + gamma * not_done * q'                                     (Bellman target; no value after a termination)
# The networks take the encoder's outputs as extra inputs; TD3 has no encoder, hence the Nones.
def td3_target(agent, reward, next_window, not_done, noise):
    s_next = next_window[:, -1]
    a_next = (agent.actor_target(s_next, None) + noise).clamp(-1, 1)
    q_next = agent.critic_target(s_next, a_next, None, None).min(-1, keepdim=True)[0]      # (B, 2) -> (B, 1)
    return reward + not_done * agent.cfg.gamma * q_next


# Exercise B.  no_aug's actor and critic see s_t = (cos theta, sin theta) only; copy_aug's CNN sees s_t copied
# k - 1 times, so it has no more information than no_aug.  The same angle comes with every velocity (a swing passes
# it going both ways), and the right torque depends on the velocity: both are clearly hurt by hiding it.  ha3c's CNN
# reads the 5 past observations, from which a difference of angles gives the velocity: its window makes the task
# nearly Markov again, and 5 seeds detect no change (which is not the same as showing there is none).  The shipped
# runs (Pendulum-v1-P against Pendulum-v1, 5 seeds) are what the checker verifies this prediction against.
predicted = {"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}
reason = "B"


# Exercise C.  carried: HA3C's z^s gives the velocity on held-out episodes (R^2 near 1): shown.
# history_partial: the probe is linear, so a middling R^2 says what a linear read-out of the 8 numbers finds, not
# what they hold: the raw window determines theta_dot, yet its linear read-out scores low: not shown.  learnt: the untrained agent's z^s reads the velocity
# as well, so the probe does not show that training put it there.  used: a read-out says what the features hold,
# not what the actor does with it (that needs an intervention, e.g. removing the direction and watching the actions).
answers = {"carried": "shown", "history_partial": "not shown", "learnt": "not shown", "used": "not shown"}


def check(outcome=None, r2=None):
    """Run the solutions through the checkers: `outcome` and `r2` default to the shipped runs and to R^2 values
    of the notebook's kind (a trained and an untrained HA3C both near 1)."""
    r2 = r2 or {"ha3c": 0.98, "ha3c_untrained": 0.98, "no_aug": -0.9, "theta_smooth": 0.0}
    return [exercises.check_td3_target(td3_target),
            exercises.check_partial_prediction(predicted, reason, outcome=outcome),
            exercises.check_probe_reading(answers, r2)]


if __name__ == "__main__":
    check()
