import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ha3c_teach  # noqa: F401  (registers the toy envs)
from ha3c_teach.toys import fibonacci as fib
from ha3c_teach.toys import newton, polynomial
from ha3c_teach.toys.window import rollout_windows, two_state_window


@pytest.mark.parametrize("env_id", ["ha3c_teach/Fibonacci-v0", "ha3c_teach/Polynomial-v0", "ha3c_teach/Newton-v0"])
def test_env_checker_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


def test_fibonacci_items():
    assert fib.fibonacci(6) == [1, 1, 2, 3, 5, 8, 13]


def test_fibonacci_rules_edge_by_edge():
    env = gym.make("ha3c_teach/Fibonacci-v0", order=4).unwrapped   # 1, 1, 2, 3, 5
    obs, _ = env.reset(seed=0)
    assert obs[0] == 1.0                                  # s_0 = l_1
    obs, r, term, trunc, _ = env.step(3)                 # wrong: stays at l_1 with reward 0
    assert (obs[0], r, term, trunc) == (1.0, 0.0, False, False)
    obs, r, term, trunc, _ = env.step(2)                 # right: l_2
    assert (obs[0], r, term) == (2.0, 1.0, False)
    env.step(3)
    obs, r, term, trunc, _ = env.step(5)                 # reaches l_4, the end of the sequence
    assert (obs[0], r, term, trunc) == (5.0, 1.0, True, False)


def test_fibonacci_time_limit_truncates():
    env = fib.FibonacciEnv(order=5, max_steps=3)
    env.reset(seed=0)
    outs = [env.step(0) for _ in range(3)]
    assert [o[3] for o in outs] == [False, False, True] and not any(o[2] for o in outs)


def test_fibonacci_rejects_orders_that_are_not_exact():
    with pytest.raises(ValueError, match="order"):
        fib.FibonacciEnv(order=200)


def test_exact_policies_earn_everything():
    phi = (1 + 5 ** 0.5) / 2
    env = fib.FibonacciEnv(order=40, max_steps=100)
    assert fib.play(env, np.array([1.0, 1.0]), history=True) == 39   # A's exact rule, any length
    assert fib.play(env, np.array([phi]), history=False) == 39       # B's exact rule
    assert fib.play(env, np.array([1.6]), history=False) < 10        # B slightly off fails early


def test_seeding_is_reproducible():
    a = gym.make("ha3c_teach/Newton-v0")
    b = gym.make("ha3c_teach/Newton-v0")
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])
    assert not np.array_equal(a.reset(seed=3)[0], a.reset(seed=4)[0])
    p = gym.make("ha3c_teach/Polynomial-v0")
    np.testing.assert_array_equal(p.reset(seed=1)[0], p.reset(seed=1)[0])


def test_polynomial_transition_and_reward():
    env = polynomial.PolynomialEnv()
    s, _ = env.reset(seed=0)
    b = s[0]
    assert s[1] == pytest.approx(b**4)
    target = b + b**2 + b**4
    s2, r, *_ = env.step([target])
    assert r == pytest.approx(0.0, abs=1e-12)           # eq. 6 at the right action
    np.testing.assert_allclose(s2, s * s)                # eq. 7
    _, r, *_ = env.step([0.0])
    assert r == pytest.approx(-(b**2 + b**4 + b**8))


def test_polynomial_closed_form_and_linear_limit():
    data = polynomial.collect(100, seed=0)
    np.testing.assert_array_equal(polynomial.closed_form_weights(), [0, 1, 1, 1])   # [w_prev, w_now]
    assert polynomial.closed_form_error(data) < 1e-12           # w_prev = [0, 1], w_now = [1, 1], b = 0
    assert polynomial.least_squares(data, history=False)["rmse"] > 1e-3
    assert polynomial.least_squares(data, history=True)["rmse"] < 1e-10


def test_polynomial_gradient_descent_finds_the_closed_form():
    fit = polynomial.fit_gd(polynomial.collect(50, seed=1), history=True)
    np.testing.assert_allclose(fit["w"], [0, 1, 1, 1], atol=1e-6)   # on (s_{t-1}, s_t): w_prev, then w_now


def test_newton_history_is_a_linear_prompt():
    d = newton.collect(50, seed=0)
    np.testing.assert_allclose(d["v_next"], 2 * d["s"][:, 1:3] - d["s_prev"][:, 1:3], atol=1e-9)


# The two-state window: one order, (s_{t-1}, s_t), oldest first, s_{-1} = 0 at t = 0, in every toy.

def test_two_state_window_is_oldest_first():
    np.testing.assert_array_equal(two_state_window([1.0, 2.0], [3.0, 4.0]), [1, 2, 3, 4])
    np.testing.assert_array_equal(two_state_window(5.0, 8.0), [5, 8])
    batch = two_state_window(np.array([[1.0], [2.0]]), np.array([[3.0], [4.0]]))
    np.testing.assert_array_equal(batch, [[1, 3], [2, 4]])
    with pytest.raises(ValueError, match="shape"):
        two_state_window(np.zeros(2), np.zeros(3))


def test_rollout_windows_pads_with_zero_and_shifts():
    env = polynomial.PolynomialEnv()
    steps = list(rollout_windows(env, seed=0, steps=4, action=[0.0]))
    assert [t for t, *_ in steps] == [0, 1, 2, 3]
    np.testing.assert_array_equal(steps[0][1], np.zeros(2))              # s_{-1} = 0
    for (_, _, s, s_next), (_, prev, s_now, _) in zip(steps, steps[1:]):
        np.testing.assert_array_equal(prev, s)                           # s_{t-1} is the last step's s_t
        np.testing.assert_array_equal(s_now, s_next)


def test_fibonacci_window_order_and_padding():
    x, scale = fib.policy_inputs(3.0, 5.0, history=True)
    np.testing.assert_allclose(x * scale, [3.0, 5.0])                   # (s_{t-1}, s_t)
    phi = (1 + 5 ** 0.5) / 2
    env = fib.FibonacciEnv(order=40, max_steps=39)                      # no room for a wrong guess
    assert fib.play(env, np.array([0.0, phi]), history=True) == 39     # w[1] multiplies s_t: B's rule
    assert fib.play(env, np.array([phi, 0.0]), history=True) < 39      # phi * s_{t-1} misses every other step
    # s_{-1} = 0: A's exact rule misses the first item (action 1, not 2) and needs a 4th step for (1, 1, 2, 3, 5).
    assert fib.play(fib.FibonacciEnv(order=4, max_steps=3), np.array([1.0, 1.0]), history=True) == 2
    assert fib.play(fib.FibonacciEnv(order=4, max_steps=4), np.array([1.0, 1.0]), history=True) == 3


def test_polynomial_window_order_and_padding():
    data = polynomial.collect(20, seed=3)
    x = polynomial.features(data, history=True)
    np.testing.assert_array_equal(x[:, 2:], data["s"])                  # s_t last
    first = data["t"] == 0
    np.testing.assert_array_equal(x[first, :2], 0.0)                    # s_{-1} = 0
    later = ~first
    beta = x[later, 2]                                                  # beta_t, from s_t = [beta_t, beta_t^4]
    np.testing.assert_allclose(x[later, :2], np.stack([np.sqrt(beta), beta**2], 1), rtol=1e-12)   # s_{t-1}
    # The closed form on the policy's inputs: zero error in this order, not in the swapped one.
    y = data["y"][later]
    assert np.abs(x[later] @ polynomial.closed_form_weights() - y).max() < 1e-12
    assert np.abs(x[later][:, [2, 3, 0, 1]] @ polynomial.closed_form_weights() - y).max() > 1e-3


def test_newton_window_order_and_padding():
    d = newton.collect(30, seed=1)
    x = newton._inputs(d, history=True).double().numpy()
    np.testing.assert_allclose(x[:, 7:], d["s"], rtol=1e-6)             # s_t last (the predictor reads v_t there)
    np.testing.assert_allclose(x[:, :7], d["s_prev"], rtol=1e-6)
    np.testing.assert_allclose(d["v_next"], 2 * x[:, 8:10] - x[:, 1:3], atol=1e-4)   # 2 v_t - v_{t-1}
    _, prev0, s0, _ = next(rollout_windows(newton.NewtonEnv(), seed=0, steps=1, action=np.zeros(2)))
    np.testing.assert_array_equal(prev0, np.zeros_like(s0))            # s_{-1} = 0


def test_runners_are_deterministic():
    a = fib.train_cem(6, history=True, seed=3, iterations=5)
    b = fib.train_cem(6, history=True, seed=3, iterations=5)
    np.testing.assert_array_equal(a.weights, b.weights)
    r1 = newton.sample_efficiency(sizes=(50,), seeds=[0], n_test=100, epochs=20)
    r2 = newton.sample_efficiency(sizes=(50,), seeds=[0], n_test=100, epochs=20)
    np.testing.assert_array_equal(r1["history"], r2["history"])
    np.testing.assert_array_equal(polynomial.fit_gd(polynomial.collect(10, 2), False)["w"],
                                  polynomial.fit_gd(polynomial.collect(10, 2), False)["w"])


def test_grid_snaps_every_candidate_and_the_result():
    res = fib.train_cem(6, history=False, seed=0, iterations=8, grid=0.25)
    assert np.all(np.mod(res.weights, 0.25) == 0)
    assert len(res.curve) == len(res.elite_mean) == len(res.distance) == 8
    assert all(e <= b for e, b in zip(res.elite_mean, res.curve))       # the elites' mean never beats the best
    np.testing.assert_array_equal(fib.snap(np.array([1.6, 0.1]), 0.5), [1.5, 0.0])


def test_simplicity_prior_finds_the_exact_rule_for_a_and_only_finite_precision_for_b():
    for seed in range(3):
        a = fib.train_occam(10, history=True, seed=seed)
        assert a.solved and a.grid == 1.0
        np.testing.assert_array_equal(a.weights, [1.0, 1.0])
        assert fib.longest_walk(a.weights, True) == fib.MAX_ORDER            # every order the env can hold
        b = fib.train_occam(10, history=False, seed=seed)
        assert b.solved and b.grid < 1.0 and b.weights[0] != fib.PHI
        assert 10 <= fib.longest_walk(b.weights, False) < fib.MAX_ORDER     # walks its training order, not every order


def test_longest_walk_follows_the_tolerance():
    # B with weight w walks to the end exactly while |w - phi| < 1 / (2 l_j) at every item it must guess.
    for p in range(1, 9):
        w = round(fib.PHI, p)
        predicted = max(i for i in range(2, fib.MAX_ORDER + 1)
                        if all(abs(w - fib.PHI) < fib.tolerance(j) for j in range(1, i)))
        assert fib.longest_walk(np.array([w]), False) == predicted
    assert fib.longest_walk(np.array([1.5]), False) < fib.longest_walk(np.array([1.625]), False)
    assert fib.tolerance(5) == 1 / 16


def test_the_second_sliver_walks_by_retrying_from_the_window_l_l():
    # w1 + w2 = phi: the first guess at an item is often wrong; the agent stays, the window becomes (l, l), and the
    # retry guesses round(phi * l), right.  It needs the time limit's room for a second guess.
    w = np.array([0.5, fib.PHI - 0.5])
    steps = fib.episode_trace(fib.FibonacciEnv(10), w, history=True)
    retries = [s for s in steps if s["input"][0] == s["input"][1]]
    assert retries and all(s["right"] for s in retries)
    assert sum(s["right"] for s in steps) == 9
    assert fib.play(fib.FibonacciEnv(10, max_steps=9), w, history=True) < 9       # no room for retries: it fails
