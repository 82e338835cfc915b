"""Notebook 08's exercise checkers (see common.py for what every checker does)."""
from __future__ import annotations

import numpy as np

from .common import (NOT_ANSWERED, _Raised, _as_int, _call, _names, correct, graded, not_yet, unanswered)

# Exercise A: which encoders of this MDP's 2-order lift keep the greedy policy optimal.
A_SEED, A_STATES, A_ACTIONS = 7, 4, 2
A_ENCODERS = ("merge 0+1", "merge 0+3", "merge 2+3", "windows")
# Exercise C: the (|S|, k) the size function is checked on.
C_CASES = ((2, 1), (2, 3), (3, 2), (3, 4), (4, 3), (5, 2), (1, 4))


def a_lift():
    """Exercise A's MDP (random_mdp(4, 2, seed=7), gamma 0.9) and its 2-order lift."""
    from ...toys import finite_mdp as fm
    return fm.lift(fm.random_mdp(A_STATES, A_ACTIONS, seed=A_SEED), 2)


def a_codes(lifted, name: str):
    """The codes of encoder `name` of A_ENCODERS on the lifted MDP."""
    from ...toys import abstraction as ab
    if name == "windows":
        return ab.injective(lifted)
    return ab.merge_states(lifted, [tuple(int(x) for x in name.split()[1].split("+"))])


def greedy_gap(lifted, codes) -> float:
    """max over reachable windows of V*(s_t) - V^mu(w), mu greedy on Q iteration over the encoding."""
    from ...toys import abstraction as ab
    from ...toys import finite_mdp as fm
    V = fm.optimal_values(lifted.base)[0][lifted.current]
    mu = fm.greedy(ab.encoded_q(lifted.mdp, codes))
    return float((V - fm.policy_value(lifted.mdp, mu))[fm.reachable(lifted)].max())


def _a_truth() -> dict:
    lifted = a_lift()
    return {name: greedy_gap(lifted, a_codes(lifted, name)) < 1e-9 for name in A_ENCODERS}


def check_greedy_kept(answer) -> bool:
    """Notebook 08, exercise A: {encoder name: True if its greedy policy is optimal on every reachable window}."""
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answer, dict) or set(answer) != set(A_ENCODERS):
        return not_yet(f"the answer should be a dict with one entry per encoder, keys {list(A_ENCODERS)}")
    if any(unanswered(v) for v in answer.values()):
        return not_yet("some encoders are not answered yet: give True or False for each")
    if not all(isinstance(v, (bool, np.bool_)) for v in answer.values()):
        return not_yet("answer each encoder with True (the greedy policy stays optimal) or False")
    truth = _a_truth()
    wrong = [k for k in A_ENCODERS if bool(answer[k]) != truth[k]]
    if not wrong:
        return correct(f"all {len(A_ENCODERS)} encoders, measured by the greedy policy's exact value")
    merges = [k for k in A_ENCODERS if k.startswith("merge")]
    if all(answer[k] for k in A_ENCODERS):
        return graded("greedy/all_kept", f"{len(wrong)} of {len(A_ENCODERS)} wrong: the states share their greedy "
                      "action here, but is that enough?",
                      "Q iteration over a merged code optimises the merged MDP, whose rewards and transitions are "
                      "averages: that changes the values of every state that can reach the code, merged or not, and "
                      "any state whose action gap is small can change its greedy action. Measure it: greedy on "
                      "encoded_q, then policy_value on the lift")
    if not any(answer[k] for k in merges):
        return graded("greedy/merge_breaks", f"{len(wrong)} of {len(A_ENCODERS)} wrong: a merge of states with "
                      "different Q* does not always change the greedy action",
                      "the greedy policy needs only the argmax of each code's Q-hat; compare each merge's "
                      "greedy value with V* on the reachable windows")
    if not answer["windows"]:
        return graded("greedy/windows", f"{len(wrong)} of {len(A_ENCODERS)} wrong, the window encoder among them: "
                      "it breaks condition 2 as written, but what does Q iteration over it compute?",
                      "an encoder that is injective on windows gives the lifted MDP itself, whose Q* is "
                      "Q*(s_t, a) (Theorem 4.1's computation above)")
    return graded("greedy/other", f"{len(wrong)} of {len(A_ENCODERS)} wrong: measure each encoder rather than "
                  "predict it", "for each encoder: codes, encoded_q on lifted.mdp, greedy, policy_value, and the "
                  "largest shortfall from V*(s_t) over the reachable windows")


def check_e4_violation(build) -> bool:
    """Notebook 08, exercise B: build() returns (mdp, codes), an MDP of toys.finite_mdp with two actions or more
    and an aggregation of its states, on which Theorem E.4 as written fails with delta > 0:
    ||V* - V-hat* o f|| exceeds gamma delta / (1 - gamma)."""
    from ...toys import abstraction as ab
    from ...toys import finite_mdp as fm
    try:
        out = _call(build)
    except _Raised as e:
        return not_yet(str(e))
    if not (isinstance(out, tuple) and len(out) == 2):
        return not_yet("build() should return a pair (mdp, codes)")
    mdp, codes = out
    if not isinstance(mdp, fm.MDP):
        return not_yet("the first item should be an MDP made with fm.MDP(P, R, gamma) (or fm.random_mdp)")
    codes = np.asarray(codes)
    if codes.shape != (mdp.n_states,) or not np.issubdtype(codes.dtype, np.integer):
        return not_yet(f"codes should hold one integer code per state: {mdp.n_states} of them")
    if mdp.n_actions < 2:
        return not_yet(f"the exercise asks for two actions or more; this MDP has {mdp.n_actions}")
    r = ab.e4(mdp, codes)
    if r.error > r.bound + 1e-6 and r.delta < 1e-9:
        return graded("e4/zero_delta", "E.4 fails here, but with delta = 0, like the notebook's counterexample: "
                      "the exercise asks for delta > 0",
                      "keep the merged states' rewards apart and let their transition rows differ a little too; "
                      "the error must still exceed gamma delta / (1 - gamma)")
    if r.error > r.bound + 1e-6:
        return correct(f"the error exceeds gamma delta / (1 - gamma) by {r.error - r.bound:.3g}; the bound with "
                       f"the reward term holds: {r.corrected_holds}")
    if np.unique(codes).size == mdp.n_states:
        return graded("e4/identity", "your codes merge no states: then there is nothing to approximate",
                      "give at least two states the same code")
    if r.reward_gap < 1e-9:
        return graded("e4/same_rewards", "the bound holds here: your merged states earn the same rewards",
                      "the proof of E.4 uses R(w, a) = R_bar(f(w), a); delta compares transitions only. Merge states "
                      "whose transitions agree and whose rewards do not")
    return graded("e4/transitions", "the bound holds here: your merged states' transitions differ, and delta "
                  "grows with them", "make delta zero: give the merged states the same transition rows "
                  "P[s, a, :], and different rewards")


def check_lift_size(fn) -> bool:
    """Notebook 08, exercise C: fn(n_states, k) = the number of windows of the k-order lift with its padding,
    checked against the package's enumeration on C_CASES."""
    from ...toys import finite_mdp as fm
    if callable(fn) and {"lift", "windows"} & _names(fn):
        return not_yet("count the windows without building the lift: fm.lift is what your count is checked against")
    try:
        got = [_as_int(_call(fn, S, k)) for S, k in C_CASES]
    except _Raised as e:
        return not_yet(str(e))
    truth = [len(fm.lift(fm.random_mdp(S, 1, seed=0), k).windows) for S, k in C_CASES]
    ok = [g == t for g, t in zip(got, truth)]
    if all(ok):
        return correct(f"all {len(C_CASES)} sizes equal the enumeration")
    head = f"right on {sum(ok)} of {len(C_CASES)} (|S|, k)"
    near = lambda f: all(g == f(S, k) for g, (S, k) in zip(got, C_CASES))         # noqa: E731
    if near(lambda S, k: S ** k):
        return graded("size/no_pad", f"{head}: the windows with padding are missing",
                      "a window of the first k-1 steps starts with PAD entries: count the windows with j real "
                      "states, for each j")
    if near(lambda S, k: (S + 1) ** k):
        return graded("size/pad_anywhere", f"{head}: PAD can only come before the episode's first state",
                      "a padded window is PAD, ..., PAD followed by real states; a PAD after a real state, or a "
                      "window of PADs only, never occurs")
    if near(lambda S, k: sum(S ** j for j in range(k + 1))):
        return graded("size/all_pad", f"{head}: one window too many each time",
                      "the window of PADs only would be the state before the episode starts: every window ends "
                      "with a real state s_t")
    if near(lambda S, k: S ** k + k - 1) or near(lambda S, k: S ** k + S * (k - 1)):
        return graded("size/few_pads", f"{head}: the padded windows are more than one per length",
                      "a window with j real states and k-j PADs holds any j states: how many such windows are there?")
    return graded("size/other", f"{head}: count by the number j of real states in the window",
                  "how many windows hold exactly j real states after k-j PADs? Add them up over every j that occurs")


# The checkers of this notebook, in the order its exercises come: the tests run the solutions through them.
CHECKERS = (check_greedy_kept, check_e4_violation, check_lift_size)
