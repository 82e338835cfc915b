"""Solutions to notebook 03's exercises."""
import numpy as np

from ha3c_teach.course.exercises import nb03 as exercises


# Exercise A.  The slice of row i holds rows i-k+1 .. i: s_t and the k - 1 rows before it.  A state p = ep_pos[i]
# steps into its episode has p earlier states of its own episode, so its slice reaches over the episode start when
# p < k - 1.  Rows i < k - 1 have no full slice and are not counted; every other row with p < k - 1 belongs to a
# later episode than the first (the first one starts at row 0), so its slice holds states of an earlier episode.
# With Hopper's short random-action episodes that is a sizeable share of all windows: what the zero padding avoids.
def mixed_windows(ep_pos, k):
    return int((np.asarray(ep_pos)[k - 1:] < k - 1).sum())


# Exercise B.  The layers of f (nets.StateEncoder with the CNN branch):
#   branch:  Conv2d(1 -> C, (3, d)): 3 d C + C;  Linear(2C, N): 2 C N + N
#   current: Linear(d, H): d H + H
#   mix:     Linear(H + N, H): (H + N) H + H
#   out:     Linear(H, Z): H Z + Z
# k appears nowhere: the global max and mean pooling give 2C numbers whatever the number of positions.
def encoder_params(d, k, N, C=64, H=256, Z=256):
    branch = 3 * d * C + C + 2 * C * N + N
    return branch + (d * H + H) + ((H + N) * H + H) + (H * Z + Z)


# Exercise C.  The colleague counts the real rows of a window as min(ep_pos, k); a state p steps into its episode
# has p + 1 states of its episode up to and including itself (p before it, and s_t), so the count is
# min(ep_pos + 1, k).  The bug zeroes s_t itself at every episode's first step and drops the episode's first state
# from the next k - 1 windows: only the first k windows of each episode are wrong, and nothing raises an error.
def fixed_windows(states, ep_pos, idx, k):
    import torch
    out = torch.zeros(len(idx), k, states.shape[1], dtype=states.dtype)          # (B, k, d), zero padding
    for b, t in enumerate(idx.tolist()):
        n = min(int(ep_pos[t]) + 1, k)                # real rows: the episode's states up to and including s_t
        out[b, k - n:] = states[t - n + 1: t + 1]
    return out


def check():
    return [exercises.check_mixed_windows(mixed_windows), exercises.check_encoder_params(encoder_params),
            exercises.check_window_fix(fixed_windows)]


if __name__ == "__main__":
    check()
