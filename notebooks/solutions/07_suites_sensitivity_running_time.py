"""Solutions to notebook 07's exercises."""
from ha3c_teach.course.exercises import nb07 as exercises


# Exercise A.  The replay stores not_done = 1 - terminated, so only a termination stops the bootstrap.  The fall
# ends the task (no state follows: y = r); the two time limits cut an episode whose future exists (y = r + gamma Q'),
# and so does an ordinary step.
answer_1 = {"BipedalWalkerHardcore fall": -100.0, "walker-run step 1000": 0.8 + 0.99 * 12.0,
            "BipedalWalkerHardcore step 2000": 0.3 + 0.99 * 12.0, "walker-run step 500": 0.6 + 0.99 * 12.0}


# Exercise B.  The sum of the section, for S steps: max(S - start_steps, 0) updates, S env steps and exploring
# actions, and (S // eval_freq + 1) evaluations of eval_episodes * T steps (an env step and a deterministic action
# each).  It grows with S, so the largest S within the budget is found by bisection on it.
def steps_within(budget_h, t_update, t_act, t_eval, t_env, start_steps, eval_freq, eval_episodes, T):
    def hours_of(S):
        updates = max(S - start_steps, 0)
        eval_steps = (S // eval_freq + 1) * eval_episodes * T
        return (updates * t_update + S * (t_env + t_act) + eval_steps * (t_env + t_eval)) / 3600
    if hours_of(0) > budget_h:
        return 0
    lo, hi = 0, 1
    while hours_of(hi) <= budget_h:           # double until past the budget
        lo, hi = hi, 2 * hi
    while hi - lo > 1:                        # hours_of(lo) <= budget < hours_of(hi)
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if hours_of(mid) <= budget_h else (lo, mid)
    return lo


# Exercise C.  One batched matmul for all seeds: bias (S, 1, out) + x (S, B, in) @ weight^T (S, in, out).
def stacked_linear(x, weight, bias):
    import torch
    return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))         # (S, B, out)


def check():
    return [exercises.check_episode_end_targets(answer_1, gamma=0.99),
            exercises.check_steps_within(steps_within),
            exercises.check_stacked_linear(stacked_linear)]


if __name__ == "__main__":
    check()
