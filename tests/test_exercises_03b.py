"""Notebook 03b's exercises: the checkers accept the worked solution, reject typical wrong answers with a
graded hint (a nudge first, then the specific one), survive the unanswered skeleton, refuse an answer that
wraps the package's own function, and never print the answer; the notebook calls each checker after its
exercise cell and is stored with the skeleton."""
import importlib.util
import json
import re
from pathlib import Path

import pytest
import torch

from ha3c_teach.course.exercises import common, nb03b as ex

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "notebooks" / "03b_td3_to_history.ipynb"
SHIPPED = ROOT / "data" / "sweeps" / "pendulum_partial"
# An outcome of the kind the shipped runs give, and R^2 values of the notebook's kind, for checks that must not
# depend on the data.
OUTCOME = {"ha3c": False, "no_aug": True, "copy_aug": True}
R2 = {"ha3c": 0.98, "ha3c_untrained": 0.98, "no_aug": -0.9, "theta_smooth": 0.0}


def load_solution():
    spec = importlib.util.spec_from_file_location("solution_03b", ROOT / "notebooks/solutions/03b_td3_to_history.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(autouse=True)
def fresh_tries():
    common.reset_tries()
    yield
    common.reset_tries()


def verdict(capsys, fn, *args, **kwargs):
    capsys.readouterr()
    ok = fn(*args, **kwargs)
    return ok, capsys.readouterr().out


# ------------------------------------------------------------------ solutions
def test_solution_is_accepted(capsys):
    results = load_solution().check(outcome=OUTCOME, r2=R2)
    out = capsys.readouterr().out
    assert results == [True, True, True] and out.count("Correct") == 3, out
    assert len(ex.CHECKERS) == 3


@pytest.mark.skipif(not SHIPPED.exists(), reason="the shipped Pendulum runs are not in this checkout")
def test_solution_agrees_with_the_shipped_runs(capsys):
    sol = load_solution()
    assert verdict(capsys, ex.check_partial_prediction, sol.predicted, sol.reason)[0] is True


# ------------------------------------------------------------------ skeletons
def placeholder(*args, **kwargs):
    return ...


@pytest.mark.parametrize("checker,args", [
    (ex.check_td3_target, (placeholder,)),
    (ex.check_partial_prediction, ({"ha3c": "?", "no_aug": "?", "copy_aug": "?"}, "?")),
    (ex.check_probe_reading, ({k: "?" for k in ex.PROBE_STATEMENTS}, R2)),
])
def test_skeleton_is_not_yet_and_does_not_raise(checker, args, capsys):
    ok, out = verdict(capsys, checker, *args)
    assert ok is False and out.startswith("Not yet: not answered yet"), out


# ------------------------------------------------------------------ exercise A: wrong targets
def _parts(agent, next_window, noise, clamp=True, smooth=True, online=False, actor=None, critic=None):
    s = next_window[:, -1]
    actor, critic = ((agent.actor, agent.critic) if online else
                     (actor or agent.actor_target, critic or agent.critic_target))
    a = actor(s, None) + (noise if smooth else 0)
    return critic(s, a.clamp(-1, 1) if clamp else a, None, None)                 # (B, 2)


def right(agent, r, nw, nd, noise):
    return r + nd * agent.cfg.gamma * _parts(agent, nw, noise).min(-1, keepdim=True)[0]


WRONG_TARGETS = {
    "online": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n, online=True).min(-1, keepdim=True)[0],
    "online_actor": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n, actor=ag.actor).min(-1, keepdim=True)[0],
    "online_critic": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n, critic=ag.critic).min(-1, keepdim=True)[0],
    "done_flipped": lambda ag, r, nw, nd, n: r + (1 - nd) * ag.cfg.gamma * _parts(ag, nw, n).min(-1, keepdim=True)[0],
    "q1": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n)[:, :1],
    "mean": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n).mean(-1, keepdim=True),
    "max": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n).max(-1, keepdim=True)[0],
    "no_not_done": lambda ag, r, nw, nd, n: r + ag.cfg.gamma * _parts(ag, nw, n).min(-1, keepdim=True)[0],
    "no_noise": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n, smooth=False).min(-1, keepdim=True)[0],
    "no_clamp": lambda ag, r, nw, nd, n: r + nd * ag.cfg.gamma * _parts(ag, nw, n, clamp=False).min(-1, keepdim=True)[0],
    "no_gamma": lambda ag, r, nw, nd, n: r + nd * _parts(ag, nw, n).min(-1, keepdim=True)[0],
}


@pytest.mark.parametrize("mistake", list(WRONG_TARGETS))
def test_wrong_target_gets_a_nudge_then_its_hint(mistake, capsys):
    fn = WRONG_TARGETS[mistake]
    ok, first = verdict(capsys, ex.check_td3_target, fn)
    assert ok is False and first.strip() == f"Not yet: {ex.TARGET_NUDGE}", first
    ok, second = verdict(capsys, ex.check_td3_target, fn)
    assert ok is False and second.strip() == f"Not yet: {ex.TARGET_HINTS[mistake]}", second


def test_a_target_of_the_wrong_shape_is_refused(capsys):
    flat = lambda *a: right(*a).squeeze(-1)                                              # noqa: E731
    verdict(capsys, ex.check_td3_target, flat)
    ok, out = verdict(capsys, ex.check_td3_target, flat)
    assert ok is False and "shape (" in out


def test_wrapping_the_package_target_does_not_pass(capsys):
    for wrapper in (lambda ag, r, nw, nd, n: ag.td_target(r, nw, nd),
                    lambda ag, r, nw, nd, n: ag.clipped_target(r, nw, nd, n, ag.q_min, ag.q_max)):
        ok, out = verdict(capsys, ex.check_td3_target, wrapper)
        assert ok is False and "not with agent.td_target" in out, out


def test_the_notebook_batch_and_agent_are_used(capsys):
    from ha3c_teach.model_io import make_agent
    agent = make_agent("Pendulum-v1", "td3", seed=0, hidden_dim=64, device="cpu")
    g = torch.Generator().manual_seed(0)
    batch = (torch.randn(5, 1, 3, generator=g), torch.rand(5, 1, generator=g), torch.randn(5, 1, generator=g),
             torch.randn(5, 1, 3, generator=g), torch.ones(5, 1))
    assert verdict(capsys, ex.check_td3_target, right, agent=agent, batch=batch)[0] is True
    # right except on batches of 5 rows: caught only because the notebook's batch is among the cases
    sneaky = lambda ag, r, nw, nd, n: right(ag, r, nw, nd, n) * (1.5 if len(r) == 5 else 1)       # noqa: E731
    assert verdict(capsys, ex.check_td3_target, sneaky)[0] is True
    assert verdict(capsys, ex.check_td3_target, sneaky, agent=agent, batch=batch)[0] is False
    hopper = make_agent("Hopper-v4", "ha3c", hidden_dim=32, zs_dim=16, device="cpu")
    ok, out = verdict(capsys, ex.check_td3_target, right, agent=hopper)
    assert ok is False and "td3 preset" in out


# ------------------------------------------------------------------ exercise B: the prediction
PREDICTIONS = [
    ({"ha3c": "clearly hurt", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "B", "disagree with your prediction for 1 of the 3",
     "its CNN reads s_(t-5)"),
    ({"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "no detectable change"}, "B", "for 1 of the 3", "look at copy_aug"),
    ({"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "A", "now check the reason", "is theta_dot a function"),
    ({"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "C", "now check the reason", "copied k-1 times"),
    ({"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "D", "now check the reason", "same dynamics and reward"),
]


@pytest.mark.parametrize("predicted,reason,nudge,hint", PREDICTIONS)
def test_wrong_prediction_gets_a_nudge_then_its_hint(predicted, reason, nudge, hint, capsys):
    ok, first = verdict(capsys, ex.check_partial_prediction, predicted, reason, outcome=OUTCOME)
    assert ok is False and nudge in first and hint not in first, first
    ok, second = verdict(capsys, ex.check_partial_prediction, predicted, reason, outcome=OUTCOME)
    assert ok is False and hint in second, second
    assert len(first.strip().splitlines()) == len(second.strip().splitlines()) == 1


def test_prediction_follows_the_measured_outcome(capsys):
    # the checker verifies against the measurements it is given, not against a stored answer
    other = {"ha3c": True, "no_aug": True, "copy_aug": True}
    sol = load_solution()
    assert verdict(capsys, ex.check_partial_prediction, sol.predicted, sol.reason, outcome=other)[0] is False
    all_hurt = {"ha3c": "clearly hurt", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}
    assert verdict(capsys, ex.check_partial_prediction, all_hurt, "B", outcome=other)[0] is True


@pytest.mark.parametrize("predicted,reason,message", [
    ({"ha3c": "yes", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "B", '"clearly hurt" or "no detectable change"'),
    ({"ha3c": "clearly hurt"}, "B", "one entry per agent"),
    ({"ha3c": "no detectable change", "no_aug": "clearly hurt", "copy_aug": "clearly hurt"}, "Z", "one letter"),
])
def test_malformed_prediction_is_one_line(predicted, reason, message, capsys):
    ok, out = verdict(capsys, ex.check_partial_prediction, predicted, reason, outcome=OUTCOME)
    assert ok is False and message in out and len(out.strip().splitlines()) == 1


def test_partial_outcome_reads_welch_intervals():
    def run(env, preset, seed, ret):
        return {"dir": f"{env}/{preset}/{seed}", "info": {"env_id": env, "preset": preset, "seed": seed},
                "evaluations": {"step": [0, 1000], "return_mean": [-1500.0, ret]}}
    runs = [run(env, p, s, ret + 10 * s) for s in range(5)
            for env, p, ret in (("Pendulum-v1", "ha3c", -200), ("Pendulum-v1-P", "ha3c", -210),
                                ("Pendulum-v1", "no_aug", -200), ("Pendulum-v1-P", "no_aug", -1200),
                                ("Pendulum-v1", "copy_aug", -200), ("Pendulum-v1-P", "copy_aug", -1100))]
    assert ex.partial_outcome(runs) == {"ha3c": False, "no_aug": True, "copy_aug": True}
    with pytest.raises(ValueError, match="no copy_aug runs"):
        ex.partial_outcome([r for r in runs if r["info"]["preset"] != "copy_aug"])


# ------------------------------------------------------------------ exercise C: the probe
SOLUTION_C = {"carried": "shown", "history_partial": "not shown", "learnt": "not shown", "used": "not shown"}


@pytest.mark.parametrize("key", list(SOLUTION_C))
def test_wrong_probe_reading_gets_a_nudge_then_its_hint(key, capsys):
    answers = dict(SOLUTION_C, **{key: "not shown" if SOLUTION_C[key] == "shown" else "shown"})
    ok, first = verdict(capsys, ex.check_probe_reading, answers, R2)
    assert ok is False and "1 of the 4 statements" in first, first
    ok, second = verdict(capsys, ex.check_probe_reading, answers, R2)
    start = {"carried": "compare the read-out's R^2", "history_partial": "a linear probe finds what",
             "learnt": "compare the trained agent's", "used": "a read-out says what"}[key]
    assert ok is False and second.startswith("Not yet: " + start), second


def test_probe_truths_follow_the_measurements(capsys):
    learnt = dict(R2, ha3c_untrained=0.5)                 # had training added the velocity, "learnt" would be shown
    assert ex.probe_truths(learnt)["learnt"] == "shown" and ex.probe_truths(R2)["learnt"] == "not shown"
    assert verdict(capsys, ex.check_probe_reading, dict(SOLUTION_C, learnt="shown"), learnt)[0] is True
    assert ex.probe_truths(dict(R2, ha3c=0.1))["carried"] == "not shown"


def test_hints_never_print_the_answer(capsys):
    for mistake, fn in WRONG_TARGETS.items():
        for _ in range(2):
            out = verdict(capsys, ex.check_td3_target, fn)[1]
            assert ".min(" not in out and "keepdim" not in out, out
    for predicted, reason, *_ in PREDICTIONS:
        for _ in range(2):
            out = verdict(capsys, ex.check_partial_prediction, predicted, reason, outcome=OUTCOME)[1]
            assert not re.search(r"reason is B\b|answer is|\bhurt\b|detectable", out), out
    for key in SOLUTION_C:
        answers = dict(SOLUTION_C, **{key: "not shown" if SOLUTION_C[key] == "shown" else "shown"})
        for _ in range(2):
            out = verdict(capsys, ex.check_probe_reading, answers, R2)[1]
            assert '"shown"' not in out and "not shown" not in out, out


# ------------------------------------------------------------------ the notebook
def test_notebook_has_three_exercise_cells_each_followed_by_its_checker():
    cells = json.loads(NOTEBOOK.read_text())["cells"]
    tagged = [i for i, c in enumerate(cells) if "exercise" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 3
    called = [re.findall(r"exercises\.(check_\w+)\(", "".join(cells[i + 1]["source"])) for i in tagged]
    assert [c[0] for c in called] == [f.__name__ for f in ex.CHECKERS]
    for i in tagged:
        out = "".join("".join(o.get("text", "")) for o in cells[i + 1].get("outputs", []) if o["output_type"] == "stream")
        assert "Not yet" in out and "Correct" not in out, (i, out)
    assert not [i for i, c in enumerate(cells) if re.search(r"^def check_", "".join(c["source"]), re.M)]
    assert "took" in "".join(cells[-1]["source"])


def test_clipping_the_given_noise_again_is_accepted(capsys):
    """eq. 3 and TD3 write clip(noise, -c, c); the noise handed in is already clipped, so a student who
    clips it again, as the formula reads, is right."""
    reclip = lambda ag, r, nw, nd, n: right(ag, r, nw, nd, n.clamp(-ag.cfg.noise_clip, ag.cfg.noise_clip))  # noqa: E731
    ok, out = verdict(capsys, ex.check_td3_target, reclip)
    assert ok is True and out.startswith("Correct"), out
