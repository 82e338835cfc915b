"""Exact resume and determinism on CPU: an interrupted run, resumed, equals the run done in one go."""
import pytest
import torch

from ha3c_teach import make_config
from ha3c_teach.loop import Trainer
from ha3c_teach.model_io import load_state

ENV = "Hopper-v4"
TINY = dict(small=True, start_steps=200, eval_freq=200, eval_episodes=2, batch_size=32, hidden_dim=32, zs_dim=16,
            conv_channels=8, t_ear=3)


def cfg():
    return make_config("ha3c", env_id=ENV, **TINY)


def evals(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("ref")
    return evals(Trainer(ENV, cfg(), steps=800, seed=3, out=out, progress=False).run())


def test_same_seed_same_results(reference, tmp_path):
    again = evals(Trainer(ENV, cfg(), steps=800, seed=3, out=tmp_path, progress=False).run())
    assert again == reference and [r["step"] for r in reference] == [0, 200, 400, 600, 800]


def test_extending_a_finished_run_matches_one_long_run(reference, tmp_path):
    Trainer(ENV, cfg(), steps=400, seed=3, out=tmp_path, progress=False).run()
    resumed = Trainer.resume(tmp_path, steps=800, progress=False).run()
    assert evals(resumed) == reference


@pytest.mark.parametrize("where", ["start-up", "mid-episode", "assessment", "burst"])
def test_interrupt_anywhere_and_resume_is_bit_identical(reference, tmp_path, where):
    trainer = Trainer(ENV, cfg(), steps=800, seed=3, out=tmp_path, progress=False)
    env_step, update = trainer._env_step, trainer._update_once

    def condition():
        if where == "start-up":
            return trainer.t == 150
        if where == "mid-episode":
            return trainer.t > 400 and trainer.ep_steps == 5
        if where == "assessment":
            return trainer.t > 300 and trainer.tracker.episodes == 1 and trainer.ep_steps == 3
        return trainer.pending_updates == 7

    def watched_step():
        env_step()
        if condition() and not trainer._stop_requested:
            trainer.request_stop()

    def watched_update():
        update()
        if where == "burst" and condition() and not trainer._stop_requested:
            trainer.request_stop()

    trainer._env_step, trainer._update_once = watched_step, watched_update
    trainer.run()
    assert trainer.stopped == "interrupted" and trainer.t < 800
    state = load_state(tmp_path / "state.pt")
    if where == "burst":
        assert state["loop"]["pending_updates"] > 0
    if where == "assessment":
        assert state["tracker"]["episodes"] == 1
    resumed = Trainer.resume(tmp_path, progress=False).run()
    assert evals(resumed) == reference


def test_a_truncated_state_is_refused(tmp_path):
    Trainer(ENV, cfg(), steps=300, seed=0, out=tmp_path, progress=False).run()
    data = (tmp_path / "state.pt").read_bytes()
    (tmp_path / "state.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated, corrupt"):
        Trainer.resume(tmp_path)


@pytest.mark.parametrize("preset", sorted(__import__("ha3c_teach").PRESETS))
def test_every_preset_resumes_bit_identically(preset, tmp_path):
    """Interrupt in the middle of an episode after training has started, resume, compare."""
    c = make_config(preset, env_id=ENV, **{**TINY, "lstm_hidden": 8})
    steps = 450
    ref = evals(Trainer(ENV, c, steps=steps, seed=1, out=tmp_path / "ref", progress=False, save_states=0).run())
    trainer = Trainer(ENV, c, steps=steps, seed=1, out=tmp_path / "cut", progress=False, save_states=0)
    env_step = trainer._env_step

    def watched_step():
        env_step()
        if trainer.t > 300 and trainer.ep_steps == 4 and not trainer._stop_requested:
            trainer.request_stop()

    trainer._env_step = watched_step
    trainer.run()
    assert trainer.stopped == "interrupted" and trainer.agent.training_steps > 0
    resumed = Trainer.resume(tmp_path / "cut", progress=False, save_states=0).run()
    assert evals(resumed) == ref
