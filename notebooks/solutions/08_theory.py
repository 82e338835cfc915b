"""Solutions to notebook 08's exercises, measured with the package's finite-MDP tools."""
import numpy as np

from ha3c_teach.course.exercises import nb08 as exercises
from ha3c_teach.toys import abstraction as ab
from ha3c_teach.toys import finite_mdp as fm


# Exercise A.  A prediction from the greedy actions alone ("they all agree, so every merge keeps the policy") is
# the trap: Q iteration over a merged code solves the merged MDP, whose rewards and transitions are averages of
# its members'.  That moves the values of every state that can reach the code, merged or not, and a state whose
# action gap is small can flip: here merges 0+3 and 2+3 flip the unmerged state 1 (gap 0.013), while merge 0+1,
# which holds that state, keeps the policy.
# The window encoder is the lifted MDP itself, so it gives Q*(s_t, a) exactly.  Measure each one:
lifted = exercises.a_lift()
V_star = fm.optimal_values(lifted.base)[0][lifted.current]
reach = fm.reachable(lifted)


def keeps_optimal(codes):
    mu = fm.greedy(ab.encoded_q(lifted.mdp, codes))
    return bool((V_star - fm.policy_value(lifted.mdp, mu))[reach].max() < 1e-9)


answer_a = {name: keeps_optimal(exercises.a_codes(lifted, name)) for name in exercises.A_ENCODERS}


# Exercise B.  delta compares only transitions; the proof of E.4 silently sets R(w, a) = R_bar(f(w), a).  Take two
# states whose transition rows are close (delta small but not zero) and whose rewards are far apart, and merge them.
def build_violation():
    P = np.zeros((3, 2, 3))
    P[:, 0] = [0.0, 0.0, 1.0]                   # action 0: to state 2
    P[:, 1] = [0.5, 0.5, 0.0]                   # action 1: to state 0 or 1
    P[1, 1] = [0.45, 0.45, 0.1]                 # state 1 differs a little from state 0: delta > 0
    R = np.array([[0.0, 0.0], [1.0, 1.0], [0.2, 0.0]])
    return fm.MDP(P, R, 0.9), np.array([0, 0, 1])


# Exercise C.  A window holds j real states after k - j PADs, j = 1..k (at least s_t; PADs only before the first
# state), and any j states: |S|^j windows for each j.
def lift_size(n_states, k):
    return sum(n_states ** j for j in range(1, k + 1))


def check():
    return [exercises.check_greedy_kept(answer_a), exercises.check_e4_violation(build_violation),
            exercises.check_lift_size(lift_size)]


if __name__ == "__main__":
    check()
