import csv
import json
import subprocess
import sys

import pytest

from ha3c_teach.train import load_model


def run_cli(*args, check=True):
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", *args], capture_output=True, text=True, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(p.stderr[-2000:])
    return p


def test_cli_smoke_run_on_mujoco(tmp_path):
    out = tmp_path / "run"
    run_cli("train", "--algo", "ha3c", "--env", "InvertedPendulum-v4", "--steps", "600", "--small",
            "--start-steps", "200", "--eval-freq", "300", "--eval-episodes", "2", "--hidden-dim", "64",
            "--zs-dim", "32", "--seed", "0", "--out", str(out), "--no-progress")
    rows = list(csv.DictReader(open(out / "evaluations.csv")))
    assert [int(r["step"]) for r in rows] == [300, 600]
    assert {"step", "return_mean", "return_std"} <= set(rows[0])
    info = json.loads((out / "run.json").read_text())
    assert info["seed"] == 0 and info["env_id"] == "InvertedPendulum-v4" and info["finished"]
    assert info["budget"].startswith("small") and info["config"]["k"] == 6
    for key in ("packages", "git_commit", "wall_s", "device", "machine"):
        assert key in info
    agent = load_model(out / "model.pt")
    assert agent.training_steps > 0
    assert (out / "visited_states.npz").exists()


def test_cli_refuses_to_overwrite_a_run(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text("{}")
    p = run_cli("train", "--env", "InvertedPendulum-v4", "--steps", "10", "--out", str(out), check=False)
    assert p.returncode != 0 and "already holds a run" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("args,message", [
    (["--algo", "sac"], "unknown preset"),
    (["--k", "2"], "k >= 4"),
    (["--N", "0"], "N=0"),
    (["--batch-size", "0"], "batch_size=0"),
    (["--steps", "0"], "steps=0"),
    (["--env", "NoSuchEnv-v0"], "NoSuchEnv-v0"),
    (["--env", "CartPole-v1"], "bounded continuous Box"),
])
def test_cli_bad_input_is_one_line(args, message, tmp_path):
    p = run_cli("train", "--env", "InvertedPendulum-v4", "--steps", "10", "--out", str(tmp_path / "x"), *args, check=False)
    assert p.returncode == 2
    err = [line for line in p.stderr.splitlines() if line.startswith("error")]
    assert len(err) == 1 and message in err[0] and "Traceback" not in p.stderr
    assert not (tmp_path / "x" / "run.json").exists()


def test_load_model_rejects_foreign_files(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a ha3c_teach model"):
        load_model(bad)
