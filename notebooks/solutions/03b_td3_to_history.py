"""Solutions to notebook 03b's exercises."""
from ha3c_teach.course.exercises import nb03b as exercises


# Exercise A.  Pendulum's state is (cos theta, sin theta, theta_dot); -P hides theta_dot.  Two frames one step apart
# give the angle difference theta_t - theta_(t-1), through atan2 of the sine and cosine of the difference (no jump at
# +-pi); Pendulum-v1 integrates theta_t = theta_(t-1) + dt * theta_dot_t with dt = 0.05, so the difference over dt is
# the velocity itself.  The agent then sees the full state again: a Markov task, as easy as Pendulum-v1.
def two_frames(prev, obs):
    import numpy as np
    cos_d = prev[0] * obs[0] + prev[1] * obs[1]          # cos(theta_t - theta_(t-1))
    sin_d = prev[0] * obs[1] - prev[1] * obs[0]          # sin(theta_t - theta_(t-1))
    return np.r_[obs, np.arctan2(sin_d, cos_d) / 0.05]   # (3,): cos, sin, theta_dot


# Exercise B.  no_aug's actor and critic see s_t = (cos theta, sin theta) only; copy_aug's CNN sees s_t copied
# k - 1 times, so it has no more information than no_aug.  The same angle comes with every velocity (a swing passes
# it going both ways), and the right torque depends on the velocity: both are clearly hurt by hiding it.  ha3c's CNN
# reads the 5 past observations, from which a difference of angles gives the velocity: its window makes the task
# nearly Markov again, and 5 seeds detect no change (which is not the same as showing there is none).  The shipped
# runs (Pendulum-v1-P against Pendulum-v1, 5 seeds) are what the checker verifies this prediction against.
predicted = {"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}
reason = "B"


# Exercise C.  copy_aug's branch reads s_t copied k - 1 times: its z^s is a function of (cos theta, sin theta)
# alone, like no_aug's, and a function of the angle cannot give the velocity (the same angle comes with both
# directions of swing): it does not.  Two frames side by side hold the angle difference of one step; 256 random
# ELU features of them make it linearly decodable, as the untrained CNN did for HA3C: concat_aug with k = 2 reads it.
# The untrained LSTM reads the same past states as the CNN, and its random recurrent features carry the difference
# too: it reads it.
predicted_c = {"copy_aug": "does not", "concat_aug, k = 2": "reads it", "ha3c_lstm": "reads it"}


def check(outcome=None, probe_data=None):
    """Run the solutions through the checkers: `outcome` defaults to the shipped runs, `probe_data` (windows,
    velocity, episodes) to a rollout of the notebook's kind (exercises.probe_rollout)."""
    probe_data = probe_data or exercises.probe_rollout()
    return [exercises.check_two_frame_observation(two_frames),
            exercises.check_partial_prediction(predicted, reason, outcome=outcome),
            exercises.check_probe_prediction(predicted_c, *probe_data[:3])]


if __name__ == "__main__":
    check()
