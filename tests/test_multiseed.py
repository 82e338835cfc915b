"""Many seeds in one process (multiseed.py): each seed's results are those of its own run.

The stacked update computes each seed's numbers with batched matmuls instead of S single
ones, which round differently in the last bit; Adam turns such a bit into a step of
+-lr wherever a gradient is near 0, and RL amplifies it.  So the comparisons with
separate runs are made in float64, where rounding stays far below the tolerance, and the
unstacked mode (--no-stack) is compared bit for bit in float32.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from ha3c_teach.families import build_agent
from ha3c_teach.lab.cli import main
from ha3c_teach.config import make_config
from ha3c_teach.loop import Trainer
from ha3c_teach.lab.multiseed import Stacked, can_stack, train_seeds
from ha3c_teach.replay import KOrderReplay

D, A = 7, 2


@pytest.fixture
def float64():
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)


def _filled_replay(cfg, seed: int) -> KOrderReplay:
    replay = KOrderReplay(D, A, cfg.window, capacity=3000, lap=cfg.lap, seed=seed)
    rng = np.random.default_rng(seed)
    s = rng.normal(size=D)
    for t in range(700):
        s2, end = rng.normal(size=D), t % 90 == 89
        replay.add(s, rng.uniform(-1, 1, A), rng.normal(), s2, end, False)
        s = rng.normal(size=D) if end else s2
    return replay


def _weights(agent) -> dict:
    return {f"{name}.{k}": v for name in agent._NETS if getattr(agent, name, None) is not None
            for k, v in getattr(agent, name).state_dict().items()}


@pytest.mark.parametrize("preset", ["ha3c", "td3", "copy_aug", "concat_aug"])
def test_stacked_updates_equal_each_seeds_own_updates(float64, preset):
    """120 updates (target refreshes at 50 and 100, actor steps, LAP priorities): every network,
    the value-clip bounds and the replay priorities of each seed match its own updates."""
    cfg = make_config(preset, small=True, target_update_rate=50, hidden_dim=64)
    seeds = [0, 1, 2]
    alone = [build_agent(D, A, cfg, seed=s) for s in seeds]
    together = [build_agent(D, A, cfg, seed=s) for s in seeds]
    replays_alone = [_filled_replay(cfg, s) for s in seeds]
    replays_together = [_filled_replay(cfg, s) for s in seeds]
    runner = Stacked(together)
    for _ in range(120):
        infos = [a.train_step(r) for a, r in zip(alone, replays_alone)]
        stacked_infos = runner.train_step(replays_together)
    for one, other in zip(infos, stacked_infos):
        assert one["critic_loss"] == pytest.approx(other["critic_loss"], rel=1e-9)
        assert one["targets_updated"] == other["targets_updated"]
    for a, b, ra, rb in zip(alone, together, replays_alone, replays_together):
        wa, wb = _weights(a), _weights(b)
        for key in wa:
            torch.testing.assert_close(wa[key], wb[key], rtol=1e-9, atol=1e-10, msg=key)
        assert (a.q_min, a.q_max, a.training_steps) == pytest.approx((b.q_min, b.q_max, b.training_steps), rel=1e-9)
        torch.testing.assert_close(ra.priority, rb.priority, rtol=1e-7, atol=1e-9)
        assert ra.max_priority == pytest.approx(rb.max_priority, rel=1e-7)
    # The seeds did not collapse into one: their weights differ.
    assert not torch.allclose(_weights(together[0])["critic.layers.0.weight"], _weights(together[1])["critic.layers.0.weight"])


def _trainers(seeds, steps=1300, preset="ha3c"):
    cfg = make_config(preset, env_id="InvertedPendulum-v4", small=True, eval_freq=650, hidden_dim=64, eval_episodes=2)
    return [Trainer("InvertedPendulum-v4", cfg, steps=steps, seed=s, progress=False) for s in seeds]


def test_many_seeds_run_equals_separate_runs(float64):
    """The whole loop (warm-up, bursts at episode ends, evaluations) with 2 seeds stacked
    gives each seed the evaluations and weights of its own run."""
    together = _trainers([0, 3])
    counts = train_seeds(together, progress=False)
    assert "stacked updates" in together[0].layout
    assert counts["stacked"] > 0.9 * counts["updates"] and counts["updates"] == sum(t.agent.training_steps for t in together)
    for t in together:
        alone = _trainers([t.seed])[0]
        alone.run()
        assert alone.agent.training_steps == t.agent.training_steps > 0
        assert [r["step"] for r in alone.evaluations] == [r["step"] for r in t.evaluations]
        np.testing.assert_allclose([r["return_mean"] for r in alone.evaluations],
                                   [r["return_mean"] for r in t.evaluations], rtol=1e-7)
        for key, w in _weights(alone.agent).items():
            torch.testing.assert_close(w, _weights(t.agent)[key], rtol=1e-7, atol=1e-8, msg=key)


def test_unstacked_many_seeds_are_bit_for_bit_separate_runs():
    together = _trainers([0, 1], steps=1200)
    train_seeds(together, progress=False, stack=False)
    for t in together:
        alone = _trainers([t.seed], steps=1200)[0]
        alone.run()
        assert alone.evaluations and [r["return_mean"] for r in alone.evaluations] == [r["return_mean"] for r in t.evaluations]
        assert all(torch.equal(w, _weights(t.agent)[k]) for k, w in _weights(alone.agent).items())


def test_configs_without_a_stacked_path_say_why():
    assert can_stack(make_config("ha3c")) is None
    assert "LSTM" in can_stack(make_config("ha3c_lstm"))
    assert "agent='sac'" in can_stack(make_config("sac"))
    with pytest.raises(ValueError, match="LSTM"):
        cfg = make_config("ha3c_lstm", small=True)
        Stacked([build_agent(D, A, cfg, seed=s) for s in (0, 1)])


def test_a_seed_saves_only_its_own_weights():
    """Each agent's weights are views into the stack; its state must hold its slice alone."""
    cfg = make_config("ha3c", small=True)
    agents = [build_agent(D, A, cfg, seed=s) for s in (0, 1, 2)]
    Stacked(agents)
    w = agents[1].state_dict()["critic"]["layers.0.weight"]
    assert w.untyped_storage().nbytes() == w.numel() * w.element_size()
    assert torch.equal(w, agents[1].critic.layers[0].weight)


def test_cli_seeds_write_one_folder_per_seed_and_resume(tmp_path, capsys):
    root = tmp_path / "runs"
    args = ["train", "--algo", "td3", "--env", "InvertedPendulum-v4", "--small", "--steps", "1100", "--seeds", "0-1",
            "--out", str(root), "--no-progress", "--save-states", "0"]
    assert main(args) == 0
    for s in (0, 1):
        info = json.loads((root / f"seed{s}" / "run.json").read_text())
        assert info["seed"] == s and info["finished"] and info["layout"].startswith("2 seeds in one process")
    assert "already holds runs" in (main(args) == 2 and capsys.readouterr().err)
    assert main(["train", "--resume", str(root), "--steps", "1300", "--no-progress"]) == 0
    for s in (0, 1):
        info = json.loads((root / f"seed{s}" / "run.json").read_text())
        assert info["steps_done"] == 1300 and info["finished"]
    assert "seed 1: done at step 1300" in capsys.readouterr().out


def test_a_stop_in_a_burst_resumes_in_lock_step(tmp_path):
    """A stop while seeds owe a burst saves every seed where it is (no extra update for
    some), so the resumed run stacks again; the saves are taken together."""
    cfg = make_config("ha3c", env_id="InvertedPendulum-v4", small=True, hidden_dim=32, eval_episodes=1)
    make = lambda s: Trainer("InvertedPendulum-v4", cfg, steps=1400, seed=s, progress=False,  # noqa: E731
                             out=tmp_path / f"seed{s}", save_states=0)
    trainers = [make(0), make(1)]
    real = Stacked.train_step
    calls = []

    def stop_after_a_few(self, replays):
        calls.append(1)
        if len(calls) == 30:
            trainers[0].request_stop()
        return real(self, replays)
    Stacked.train_step = stop_after_a_few
    try:
        train_seeds(trainers, progress=False)
    finally:
        Stacked.train_step = real
    assert all(t.stopped == "interrupted" for t in trainers)
    steps = {t.agent.training_steps for t in trainers}
    assert steps == {30} and any(t.pending_updates > 0 for t in trainers)
    resumed = [Trainer.resume(tmp_path / f"seed{s}", progress=False, save_states=0) for s in (0, 1)]
    assert {t.agent.training_steps for t in resumed} == {30}
    counts = train_seeds(resumed, progress=False)
    assert counts["stacked"] > 0.9 * counts["updates"] > 0 and all(json.loads(
        (tmp_path / f"seed{s}" / "run.json").read_text())["finished"] for s in (0, 1))


@pytest.mark.parametrize("extra, message", [
    (["--seed", "3"], "not both"),
    (["--seeds", "5-3"], "no seeds"),
    (["--resume", "RUNS", "--k", "4"], "continues the seeds"),
    (["--resume", "RUNS", "--env", "Hopper-v4"], "--env Hopper-v4 (saved: InvertedPendulum-v4)"),
])
def test_cli_seeds_refusals(tmp_path, capsys, extra, message):
    root = tmp_path / "runs"
    if "RUNS" in extra:
        main(["train", "--algo", "td3", "--env", "InvertedPendulum-v4", "--small", "--steps", "1010", "--seeds", "0-1",
              "--out", str(root), "--no-progress", "--save-states", "0"])
        capsys.readouterr()
        args = ["train"] + [str(root) if e == "RUNS" else e for e in extra]
    else:
        args = ["train", "--env", "InvertedPendulum-v4", "--steps", "10"] + (extra if "--seeds" in extra else
                                                                            ["--seeds", "0-1"] + extra)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
