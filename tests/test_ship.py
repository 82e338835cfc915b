"""lab/ship.py: finished runs copied into a shipping folder with their provenance, never their model or state."""
import json

from ha3c_teach.lab import ship


def fake_run(folder, finished=True, segments=None):
    folder.mkdir(parents=True)
    info = {"preset": "td7", "seed": 0, "steps": 300000, "steps_done": 300000 if finished else 90000,
            "finished": finished, "env_id": "Hopper-v4", "budget": "paper", "git_commit": "abc", "wall_s": 7200.0,
            "machine": {"processor": "x86_64", "cpu_count": 2}, "device": "cpu", "torch_threads": 1,
            "command": "python -m ha3c_teach train ...", "config": {},
            "segments": segments or [{"cpu": "AMD EPYC", "commit": "abc", "wall_s": 3600.0},
                                     {"cpu": "Intel Xeon", "commit": "def", "wall_s": 3600.0}]}
    (folder / "run.json").write_text(json.dumps(info))
    (folder / "evaluations.csv").write_text("step,return_mean\n0,1.0\n")
    for name in ("model.pt", "state.pt", "visited_states.npz", "sweep_run.json", "train.log"):
        (folder / name).write_bytes(b"x")


def test_finished_runs_are_shipped_in_place_without_model_or_state(tmp_path):
    src, dst = tmp_path / "root", tmp_path / "data" / "cell"
    fake_run(src / "Hopper-v4" / "td7" / "seed0")
    fake_run(src / "Hopper-v4" / "ha3c" / "seed0", finished=False)
    said = []
    written = ship.ship(src, dst, say=said.append)
    out = dst / "Hopper-v4" / "td7" / "seed0"
    assert written == [out]
    assert sorted(p.name for p in out.iterdir()) == ["evaluations.csv", "run.json", "sweep_run.json",
                                                     "visited_states.npz"]
    assert not (dst / "Hopper-v4" / "ha3c").exists()
    assert any("skip Hopper-v4/ha3c/seed0 (not finished: step 90000 of 300000)" in s for s in said)
    index = (dst / "RUNS.md").read_text()
    assert "| Hopper-v4/td7/seed0 | td7 | 0 | 300000 |" in index
    assert "2 segments on 2 CPUs known (AMD EPYC x1, Intel Xeon x1), 2 commits, 2.0 h of wall time" in index


def test_bad_folders_are_one_line(tmp_path, capsys):
    fake_run(tmp_path / "root" / "r")
    assert ship.main([str(tmp_path / "nothing"), str(tmp_path / "d")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nothing'}: no such folder"
    assert ship.main([str(tmp_path / "root"), str(tmp_path / "root" / "shipped")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inside" in err[0] and not (tmp_path / "root" / "shipped").exists()
