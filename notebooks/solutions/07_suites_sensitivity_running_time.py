"""Solutions to notebook 07's exercises."""
from ha3c_teach.course.exercises import nb07 as exercises


# Exercise A.  The replay stores not_done = 1 - terminated, so only a termination stops the bootstrap.  The fall
# ends the task (no state follows: y = r); the two time limits cut an episode whose future exists (y = r + gamma Q'),
# and so does an ordinary step.
answer_1 = {"BipedalWalkerHardcore fall": -100.0, "walker-run step 1000": 0.8 + 0.99 * 12.0,
            "BipedalWalkerHardcore step 2000": 0.3 + 0.99 * 12.0, "walker-run step 500": 0.6 + 0.99 * 12.0}


# Exercise B.  One update per step after the warm-up; every step an env step and an exploring action; evaluations at
# step 0 and every eval_freq steps, each eval_episodes episodes of T steps, each step an env step and a deterministic
# action.  Seconds / 3600 = hours.
def hours_per_million(t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes, T):
    steps = 1_000_000
    updates = max(steps - start_steps, 0)
    eval_steps = (steps // eval_freq + 1) * eval_episodes * T
    return (updates * t_update + steps * (t_env + t_act) + eval_steps * (t_env + t_eval)) / 3600


# Exercise C.  One batched matmul for all seeds: bias (S, 1, out) + x (S, B, in) @ weight^T (S, in, out).
def stacked_linear(x, weight, bias):
    import torch
    return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))         # (S, B, out)


def check():
    return [exercises.check_episode_end_targets(answer_1, gamma=0.99),
            exercises.check_running_hours(hours_per_million),
            exercises.check_stacked_linear(stacked_linear)]


if __name__ == "__main__":
    check()
