"""Notebook 03's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations


import numpy as np

from .common import correct, graded, not_yet, unanswered, NOT_ANSWERED, _Raised, _call, _as_int, _n_params, _names


def _episode_positions(lengths) -> np.ndarray:
    """ep_pos of a buffer holding episodes of the given lengths, one after the other (0 for each first state)."""
    return np.concatenate([np.arange(n) for n in lengths])


def _mixed_truth(ep_pos: np.ndarray, k: int) -> int:
    """Rows i >= k - 1 whose unpadded window, the plain slice of rows i-k+1 .. i, holds a state of an earlier episode."""
    episode = np.cumsum(np.asarray(ep_pos) == 0)                                  # episode number of each row
    return int(sum(episode[i - k + 1] != episode[i] for i in range(k - 1, len(ep_pos))))


# (episode lengths, k): long and short episodes, episodes shorter than the window, k = 2 and a long window
_MIXED_CASES = (((20, 35, 12, 50), 6), ((3, 2, 9, 4, 30), 6), ((8, 8, 8), 4), ((40, 1, 1, 25), 2), ((60, 90), 24))


def check_mixed_windows(fn, ep_pos=None) -> bool:
    """Notebook 03, exercise A: fn(ep_pos, k) = how many stored rows i >= k - 1 would get a window
    mixing two episodes if windows were the plain slices states[i-k+1 : i+1], without the zero
    padding.  ep_pos: the notebook's own buffer positions (rb.ep_pos), checked as well when given."""
    cases = [(_episode_positions(lengths), k) for lengths, k in _MIXED_CASES]
    if ep_pos is not None:
        cases.append((np.asarray(ep_pos), 6))
    try:
        got = [_as_int(_call(fn, pos.copy(), k)) for pos, k in cases]
    except _Raised as e:
        return not_yet(str(e))
    truths = [_mixed_truth(pos, k) for pos, k in cases]
    if got == truths:
        extra = ""
        if ep_pos is not None:
            n = len(cases[-1][0]) - 5
            extra = f"; on this notebook's buffer {truths[-1]} of its {n} full slices ({truths[-1] / n:.0%}) would mix"
        return correct(f"on {len(cases)} buffers{extra}")
    if None in got:
        return not_yet("return a whole number of rows")
    starts = [int(sum(pos[k - 1:] == 0)) for pos, k in cases]
    if got == starts:
        return graded("mixed/starts", "you count the first state of each episode; which other states have a "
                      "window that reaches back over an episode start?",
                      "a state p steps into its episode has p states of its own episode before it; how many does "
                      "its window of k states need?")
    off_by_one = [int(sum(pos[k - 1:] < k)) for pos, k in cases]
    off_by_one_less = [int(sum(pos[k - 1:] < k - 2)) for pos, k in cases]
    if got == off_by_one or got == off_by_one_less:
        return graded("mixed/off_by_one", "off by one position: test your rule on the window of a state exactly "
                      "k - 1 steps into its episode",
                      "the window of row i holds rows i-k+1 .. i: that is k rows, s_t and the k - 1 before it")
    all_rows = [int(sum(pos < k - 1)) for pos, k in cases]
    if got == all_rows:
        return graded("mixed/buffer_start", "close: look at the rows at the very start of the buffer",
                      "rows i < k - 1 have no full slice, and the first episode has no earlier episode to mix with")
    return graded("mixed/other", "try a tiny buffer by hand: two episodes of 3 states each and k = 3; which "
                  "slices hold states of both?",
                  "the slice of row i reaches k - 1 rows back; compare that with how many rows back the episode of "
                  "row i started (ep_pos says it)")


_ENCODER_CASES = ((11, 6, 8, 64, 256, 256), (11, 12, 8, 64, 256, 256), (17, 6, 16, 64, 256, 256),
                  (376, 4, 8, 64, 256, 256), (5, 9, 3, 8, 32, 16))


def check_encoder_params(fn) -> bool:
    """Notebook 03, exercise B: fn(d, k, N, C=64, H=256, Z=256) = trainable parameters of the
    state encoder f with the CNN history branch (hidden width H, output size Z)."""
    from ...config import Config
    from ...nets import StateEncoder
    from .nb00 import counts_by_calling_the_package
    if counts_by_calling_the_package(fn):
        return False
    truths = [_n_params(StateEncoder(d, Config(history="cnn", k=k, N=N, conv_channels=C, hidden_dim=H, zs_dim=Z)))
              for d, k, N, C, H, Z in _ENCODER_CASES]
    try:
        got = [_as_int(_call(fn, d, k, N, C=C, H=H, Z=Z)) for d, k, N, C, H, Z in _ENCODER_CASES]
    except _Raised as e:
        return not_yet(str(e))
    if got == truths:
        return correct(f"all {len(truths)} sizes")
    if got[0] != got[1]:
        return graded("encoder/k", "your count changes with k; does any layer's size depend on k?",
                      "the global max and mean pooling leave 2C numbers whatever the number of positions")
    rest = [t - g if g is not None else None for t, g in zip(truths, got)]
    branch = [3 * d * C + C + 2 * C * N + N for d, k, N, C, H, Z in _ENCODER_CASES]
    if rest == branch:
        return graded("encoder/branch", "one part of f is missing from your count",
                      "add the history branch itself (notebook 00, exercise B counted it)")
    if rest == [N * H for d, k, N, C, H, Z in _ENCODER_CASES]:
        return graded("encoder/mix", "one layer is too small: check each layer's input size",
                      "the mixing layer reads the N history numbers beside the H current-state features")
    return graded("encoder/other", "list the layers of f with their input and output sizes (the walk-through "
                  "above prints the shapes), then count each layer's weights and biases",
                  "the branch, the current-state layer, the mixing layer and the output layer; each Linear(i, o) "
                  "has i·o weights and o biases")


def colleague_windows(states, ep_pos, idx, k):
    """Notebook 03, exercise C: a colleague's window builder, with one bug that raises no error.  states (n, d) in the
    order they were stored (no ring), ep_pos (n,), idx (B,) rows of the current states; returns (B, k, d), oldest
    first, zero rows before the episode's first state."""
    import torch
    out = torch.zeros(len(idx), k, states.shape[1], dtype=states.dtype)
    for b, t in enumerate(idx.tolist()):
        n = min(int(ep_pos[t]), k)                    # how many rows of the window are real states
        if n > 0:
            out[b, k - n:] = states[t - n + 1: t + 1]
    return out


def _window_cases():
    """(states, ep_pos, k) buffers of short and long episodes, k = 2 to 24: every row of each is checked."""
    import torch
    g = torch.Generator().manual_seed(3)
    cases = []
    for lengths, k, d in (((3, 3), 3, 2), ((1, 5, 2, 9), 4, 3), ((20, 35, 12), 6, 11), ((40, 1, 1, 25), 2, 2),
                          ((60, 30), 24, 3)):
        ep_pos = torch.cat([torch.arange(n) for n in lengths])
        cases.append((torch.randn(len(ep_pos), d, generator=g), ep_pos, k))
    return cases


def check_window_fix(fn) -> bool:
    """Notebook 03, exercise C: fn(states, ep_pos, idx, k) = colleague_windows with its bug fixed, compared with
    history.gather_windows on every row of buffers of short and long episodes.  Calling gather_windows itself, or
    handing back the colleague's function unchanged, is refused."""
    import torch
    from ...history import gather_windows
    if _names(fn) & {"gather_windows", "RollingWindow", "KOrderReplay"}:
        return not_yet("fix the colleague's loop yourself, without calling the package's gather_windows")
    cases = _window_cases()
    try:
        outs = [torch.as_tensor(_call(fn, st.clone(), ep.clone(), torch.arange(len(ep)), k)) for st, ep, k in cases]
        if all(torch.equal(got, colleague_windows(st, ep, torch.arange(len(ep)), k))
               for got, (st, ep, k) in zip(outs, cases)):
            return graded("windows/unchanged", "that is still the colleague's function: build the windows of a tiny "
                          "buffer by hand (two episodes of 3 states, k = 3) and compare",
                          "count, for states at ep_pos = 0, 1 and 2, how many real states each window should hold, "
                          "and compare with the colleague's n")
        wrong_rows = []
        for got, (states, ep_pos, k) in zip(outs, cases):
            truth = gather_windows(states, ep_pos, torch.arange(len(ep_pos)), k)
            if got.shape != truth.shape:
                return not_yet(f"return the windows as a (B, k, d) tensor, here {tuple(truth.shape)}; got "
                               f"{tuple(got.shape)}")
            bad = ~torch.isclose(got.float(), truth.float()).all(-1).all(-1)          # (B,) wrong windows
            wrong_rows += [int(ep_pos[i]) for i in torch.nonzero(bad).flatten()]
    except _Raised as e:
        return not_yet(str(e))
    if not wrong_rows:
        return correct(f"every window of {len(cases)} buffers equals the package's")
    if all(p < 24 for p in wrong_rows):
        return graded("windows/start", f"{len(wrong_rows)} windows still differ, all near an episode's start",
                      "a window ends with s_t itself: is s_t counted among the real rows at every ep_pos?")
    return graded("windows/other", f"{len(wrong_rows)} windows differ, also far from any episode start: compare "
                  "one of them with the window the text describes", "the window of row t holds rows t - k + 1 .. t, "
                  "oldest first, s_t last")


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_mixed_windows, check_encoder_params, check_window_fix,)
