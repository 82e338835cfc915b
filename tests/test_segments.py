"""A run's provenance across resumes (segments.py): one segment per process, tiling the run's steps; a run begun
before segments were recorded gets its first one rebuilt; a state.pt of another run is refused before anything is
written."""
import json

import pytest
import torch

from ha3c_teach import make_config, segments
from ha3c_teach.loop import Trainer
from ha3c_teach.model_io import load_state, save_state

ENV = "InvertedPendulum-v4"
TINY = dict(small=True, start_steps=100, eval_freq=100, eval_episodes=1, batch_size=16, hidden_dim=16, zs_dim=8,
            conv_channels=4)


def trainer(out, steps=300, preset="ha3c", seed=0, **kw):
    torch.set_num_threads(1)
    return Trainer(ENV, make_config(preset, env_id=ENV, **TINY, **kw), steps=steps, seed=seed, out=out,
                   progress=False, preset=preset, budget="small", save_every=100)


def stop_at(t: Trainer, step: int) -> Trainer:
    """Ask `t` to stop (and save) once it has taken `step` env steps."""
    env_step = t._env_step

    def watched():
        env_step()
        if t.t == step:
            t.request_stop()
    t._env_step = watched
    return t


def run_json(out):
    return json.loads((out / "run.json").read_text())


def test_a_run_made_in_three_pieces_records_three_segments_that_tile_it(tmp_path):
    stop_at(trainer(tmp_path), 120).run()
    stop_at(Trainer.resume(tmp_path, progress=False), 210).run()
    Trainer.resume(tmp_path, progress=False).run()
    segs = run_json(tmp_path)["segments"]
    assert [(s["step_from"], s["step_to"]) for s in segs] == [(0, 120), (120, 210), (210, 300)]
    assert [s["ended"] for s in segs] == ["interrupted", "interrupted", "finished"]
    assert [s["training_steps_from"] for s in segs[1:]] == [s["training_steps_to"] for s in segs[:-1]]
    assert segs[-1]["training_steps_to"] == run_json(tmp_path)["training_steps"]
    assert all(s["wall_s"] > 0 and s["cpu"] and s["machine"]["cpu_count"] and s["threads"] == 1 for s in segs)
    assert len({s["pid"] for s in segs}) == 1          # one test process made all three
    assert segments.describe(segs).startswith("3 segments on 1 CPU known (")


def test_a_piece_killed_after_its_last_save_is_marked_and_the_resume_starts_at_that_save(tmp_path):
    t = trainer(tmp_path, steps=300)
    t.begin()
    while t.t < 250:                    # saves at 100 and 200, then "dies" (no end(), no final save)
        t.advance()
    t._threads.__exit__(None, None, None)
    assert run_json(tmp_path)["segments"][-1]["ended"] == "running"
    resumed = Trainer.resume(tmp_path, progress=False)
    assert resumed.t == 200 and resumed.segments[-1]["ended"] == "cut off after its last save (step 200)"
    resumed.run()
    assert [(s["step_from"], s["step_to"]) for s in run_json(tmp_path)["segments"]] == [(0, 200), (200, 300)]


def test_a_run_begun_before_segments_gets_its_first_one_from_run_json(tmp_path):
    stop_at(trainer(tmp_path), 150).run()
    state = load_state(tmp_path / "state.pt")
    del state["segments"]                                   # as a state.pt of an older version has none
    save_state({k: v for k, v in state.items() if k != "format"}, tmp_path / "state.pt")
    info = run_json(tmp_path)
    info.pop("segments")
    info["git_commit"] = "0123abc"                          # the commit that made the first piece
    (tmp_path / "run.json").write_text(json.dumps(info))
    Trainer.resume(tmp_path, progress=False).run()
    first, second = run_json(tmp_path)["segments"]
    assert first["reconstructed"] and first["commit"] == "0123abc" and (first["step_from"], first["step_to"]) == (0, 150)
    assert first["wall_s"] == pytest.approx(state["loop"]["wall_s"], abs=0.01) and first["threads"] == 1
    assert segments.describe([first, second]).startswith("2 segments on 1 CPU known (")
    assert "; 1 segment whose CPU was not recorded), " in segments.describe([first, second])
    assert (second["step_from"], second["step_to"], second["ended"]) == (150, 300, "finished")


@pytest.mark.parametrize("other", [dict(preset="td3"), dict(seed=1), dict(k=4)])
def test_a_state_of_another_run_is_refused_and_nothing_is_written(tmp_path, other):
    mine, theirs = tmp_path / "mine", tmp_path / "theirs"
    stop_at(trainer(mine), 150).run()
    stop_at(trainer(theirs, **other), 150).run()
    before = {p.name: p.read_bytes() for p in mine.iterdir()}
    (mine / "state.pt").write_bytes((theirs / "state.pt").read_bytes())
    with pytest.raises(ValueError, match="is not the state of the run in") as e:
        Trainer.resume(mine, progress=False)
    assert "\n" not in str(e.value)
    after = {p.name: p.read_bytes() for p in mine.iterdir()}
    assert {k: v for k, v in after.items() if k != "state.pt"} == {k: v for k, v in before.items() if k != "state.pt"}


def test_describe_counts_pieces_cpus_and_commits():
    segs = [{"cpu": "AMD EPYC", "commit": "a", "wall_s": 3600.0}, {"cpu": "AMD EPYC", "commit": "a+dirty", "wall_s": 1800},
            {"cpu": "Intel Xeon", "commit": "b", "wall_s": 1800}]
    assert segments.describe(segs) == "3 segments on 2 CPUs known (AMD EPYC x2, Intel Xeon x1), 2 commits, 2.0 h of wall time"
    assert segments.describe([]) == "no segments recorded"
