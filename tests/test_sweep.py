"""Sweeps: a tiny grid end to end, a re-run that retrains nothing, a sweep killed mid-way that
completes on re-run with the results of an uninterrupted one, a killed worker reported and
retried, the Ray backend on a local instance, and bad input refused in one line."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ha3c_teach.lab.cli import build_parser, main
from ha3c_teach.lab.sweep import build_grid
from ha3c_teach.lab.sweep.grid import SweepError

ROOT = Path(__file__).resolve().parent.parent
ENV = "InvertedPendulum-v4"
# 2 presets x 2 seeds; tiny networks and budget (the cost is mostly each run's process start).
TINY = ["--envs", ENV, "--steps", "400", "--small", "--start-steps", "200", "--eval-freq", "200",
        "--eval-episodes", "2", "--hidden-dim", "32", "--zs-dim", "16", "--conv-channels", "8", "--batch-size", "32",
        "--save-every", "100", "--save-states", "0", "--jobs", "2", "--no-progress"]
GRID = ["--algos", "ha3c,td3", "--seeds", "0,1"] + TINY
FOLDERS = [f"{ENV}/{a}/seed{s}" for a in ("ha3c", "td3") for s in (0, 1)]


def sweep(root, *args, check=True, **kw):
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "sweep", "--out", str(root), *args],
                       capture_output=True, text=True, timeout=600, **kw)
    if check and p.returncode != 0:
        raise AssertionError(p.stdout[-3000:] + p.stderr[-3000:])
    return p


def evaluations(root, folder):
    rows = list(csv.DictReader(open(Path(root) / folder / "evaluations.csv")))
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def index(root):
    return {r["run"]: r for r in json.loads((Path(root) / "index.json").read_text())["runs"]}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep") / "root"
    p = sweep(root, *GRID)
    return root, p


def test_tiny_sweep_end_to_end(swept):
    root, p = swept
    assert "sweep finished: 4 runs, 0 skipped as done, 4 trained, 0 failed" in p.stdout
    assert sum(line.startswith("done ") for line in p.stdout.splitlines()) == 4          # a line per finished run
    rows = list(csv.DictReader(open(root / "index.csv")))
    assert sorted(r["run"] for r in rows) == sorted(FOLDERS)
    for r in rows:
        assert r["status"] == "done" and r["action"] == "started" and r["attempts"] == "1" and r["exit_code"] == "0"
        assert Path(r["log"]).exists() and r["host"]
        info = json.loads((root / r["run"] / "run.json").read_text())
        assert info["finished"] and info["torch_threads"] == 1 and info["seed"] == int(r["seed"])
        assert [e["step"] for e in evaluations(root, r["run"])] == ["0", "200", "400"]
        ident = json.loads((root / r["run"] / "sweep_run.json").read_text())
        assert ident["algo"] == r["algo"] and ident["steps"] == 400 and ident["overrides"]["hidden_dim"] == 32


def test_rerun_trains_nothing(swept):
    root, _ = swept
    before = {f: [(root / f / n).stat().st_mtime_ns for n in ("run.json", "state.pt", "train.log", "evaluations.csv")]
              for f in FOLDERS}
    p = sweep(root, *GRID)
    assert "4 skipped as done, 0 trained, 0 failed" in p.stdout and "done " not in p.stdout
    after = {f: [(root / f / n).stat().st_mtime_ns for n in ("run.json", "state.pt", "train.log", "evaluations.csv")]
             for f in FOLDERS}
    assert after == before


def _wait_for(cond, timeout=240):
    t0 = time.time()
    while time.time() - t0 < timeout:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("timed out")


def _kill(pid):
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"


def _running(root):
    try:
        return {k: int(r["pid"]) for k, r in index(root).items() if r["status"] == "running" and r.get("pid")}
    except (OSError, ValueError, KeyError):
        return {}


def test_killed_sweep_completes_on_rerun_with_the_same_results(swept, tmp_path):
    reference, _ = swept
    root = tmp_path / "root"
    driver = subprocess.Popen([sys.executable, "-m", "ha3c_teach", "sweep", "--out", str(root), *GRID],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)

    def mid_run():            # a run that has saved a state and is not finished
        for folder in _running(root):
            d = root / folder
            try:
                info = json.loads((d / "run.json").read_text())
            except (OSError, ValueError):
                continue
            if (d / "state.pt").exists() and 0 < info["steps_done"] < info["steps"]:
                return True
        return False

    _wait_for(mid_run)
    pids = list(_running(root).values())
    os.killpg(driver.pid, signal.SIGKILL)             # the driver, then its workers: nothing saves anything
    for pid in pids:
        _kill(pid)
    driver.wait()
    _wait_for(lambda: all(_gone(pid) for pid in pids), timeout=30)
    assert any(r["status"] != "done" for r in index(root).values())
    p = sweep(root, *GRID)
    actions = {r["action"] for r in index(root).values()}
    assert "resumed" in actions, actions
    assert all(r["status"] == "done" for r in index(root).values())
    for folder in FOLDERS:
        assert evaluations(root, folder) == evaluations(reference, folder), folder
    assert "0 failed" in p.stdout


def test_a_killed_worker_is_reported_and_retried(tmp_path):
    root = tmp_path / "root"
    grid = ["--algos", "td3", "--seeds", "0,1"] + TINY
    driver = subprocess.Popen([sys.executable, "-m", "ha3c_teach", "sweep", "--out", str(root), *grid],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    victim, pid = next(iter(_wait_for(lambda: _running(root)).items()))
    _kill(pid)
    out, _ = driver.communicate(timeout=300)
    assert driver.returncode == 1
    failed = [line for line in out.splitlines() if line.startswith("FAILED")]
    assert len(failed) == 1 and victim in failed[0] and "killed by SIGKILL" in failed[0]
    assert f"log: {root / victim / 'train.log'}" in failed[0]
    rows = index(root)
    assert rows[victim]["status"] == "failed"
    other = next(k for k in rows if k != victim)
    assert rows[other]["status"] == "done"                         # the failure did not stop the other run
    p = sweep(root, *grid)
    rows = index(root)
    assert rows[victim]["status"] == "done" and int(rows[victim]["attempts"]) == 2
    assert "1 skipped as done, 1 trained, 0 failed" in p.stdout


def test_ray_backend_gives_the_same_runs(swept, tmp_path):
    pytest.importorskip("ray")
    reference, _ = swept
    root = tmp_path / "root"
    sweep(root, *GRID, "--backend", "ray")
    rows = index(root)
    assert all(r["status"] == "done" and r["backend"] == "ray" and r["host"] for r in rows.values())
    for folder in FOLDERS:
        assert evaluations(root, folder) == evaluations(reference, folder), folder


@pytest.mark.parametrize("args,message", [
    (["--algos", "ha3c,nosuch"], "unknown algo 'nosuch' in --algos"),
    (["--envs", "NoSuchEnv-v0"], "NoSuchEnv-v0"),
    (["--set", "nosuch=1,2"], "--set nosuch: not a config field"),
    (["--set", "k=four"], "'four' is not a valid int"),
    (["--set", "k=2,6"], "k=2"),
    (["--seeds", "a,b"], "seeds are integers"),
    (["--set", "k=6,12", "--k", "6"], "both swept"),
    (["--algos", "sb3:sac", "--set", "k=6,12"], "k is not read by sb3:sac"),
    (["--jobs", "0"], "--jobs 0 must be >= 1"),
    (["--jobs", "-1"], "--jobs -1 must be >= 1"),
])
def test_bad_input_is_one_line_and_writes_nothing(args, message, tmp_path, capsys):
    base = {"--algos": "ha3c", "--envs": ENV, "--seeds": "0", "--steps": "100"}
    for flag in args[::2]:
        base.pop(flag, None)
    argv = ["sweep", "--out", str(tmp_path / "root"), *[x for kv in base.items() for x in kv], *args]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0], err
    assert not (tmp_path / "root").exists()


def test_ray_address_where_nothing_listens_fails_in_seconds(tmp_path, capsys):
    pytest.importorskip("ray")
    import socket
    with socket.socket() as s:                                    # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    argv = ["sweep", "--out", str(tmp_path / "root"), "--algos", "ha3c", "--envs", ENV, "--seeds", "0",
            "--steps", "100", "--backend", "ray", "--address", f"127.0.0.1:{port}"]
    assert main(argv) == 2
    assert time.perf_counter() - t0 < 60              # seconds, not the minutes of a hung connection (under a loaded CPU too)
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and f"--address 127.0.0.1:{port}" in err[0] and "ray start --head" in err[0], err
    assert not (tmp_path / "root").exists()


def _with(args, flag, value):
    args = list(args)
    args[args.index(flag) + 1] = value
    return args


def test_a_root_of_another_grid_is_refused_and_kept(swept, capsys):
    root, _ = swept
    files = {p: p.read_bytes() for p in root.rglob("*") if p.is_file()}
    for flag, value in (("--steps", "600"), ("--eval-episodes", "3")):     # the same folders, other settings
        assert main(["sweep", "--out", str(root), *_with(GRID, flag, value)]) == 2
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        assert len(err) == 1 and "holds runs of another grid" in err[0] and "nothing was changed" in err[0], err
    assert {p: p.read_bytes() for p in root.rglob("*") if p.is_file()} == files


def test_a_larger_grid_adds_runs_and_keeps_the_finished_ones(swept, capsys):
    root, _ = swept
    assert main(["sweep", "--out", str(root), *_with(GRID, "--seeds", "0,1,2"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "6 runs" in out and "(4 done, 0 to resume, 2 to start)" in out
    plan = dict(line.split()[::-1] for line in out.splitlines()[1:] if line.startswith("  "))
    assert out.splitlines()[-1].startswith("time left, from the wall times of this root's runs")
    assert plan[f"{ENV}/ha3c/seed2"] == "new" and plan[f"{ENV}/ha3c/seed0"] == "done"


def test_a_root_holding_a_plain_run_is_refused(tmp_path, capsys):
    run = tmp_path / "root" / ENV / "td3" / "seed0"
    run.mkdir(parents=True)
    (run / "run.json").write_text("{}")
    argv = ["sweep", "--out", str(tmp_path / "root"), "--algos", "td3", "--envs", ENV, "--seeds", "0", "--steps", "100"]
    assert main(argv) == 2
    assert "did not start" in capsys.readouterr().err
    assert (run / "run.json").read_text() == "{}" and not (tmp_path / "root" / "index.csv").exists()


def test_each_set_value_gets_its_own_folder(tmp_path, capsys):
    root = tmp_path / "root"
    base = ["sweep", "--out", str(root), "--algos", "ha3c", "--envs", ENV, "--steps", "100", "--dry-run"]
    assert main(base + ["--seeds", "0", "--set", "k=4,6", "--set", "N=8"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[-1] for ln in lines[1:]] == [f"{ENV}/ha3c_k=4_N=8/seed0", f"{ENV}/ha3c_k=6_N=8/seed0"]
    assert not root.exists()                                            # --dry-run changes nothing


def test_the_section_5_3_specs():
    parser = build_parser()
    full = build_grid(parser.parse_args(["sweep", "--spec", str(ROOT / "sweeps" / "sensitivity_5_3.json")]))
    runs = full.runs()
    settings = {(dict(r.swept)["k"], dict(r.swept)["N"]) for r in runs}
    assert settings == {(k, 8) for k in (4, 6, 12, 18, 24)} | {(6, n) for n in (6, 8, 16, 64, 256)}
    assert len(runs) == 9 * 10 and full.envs == ["Ant-v4"] and full.algos == ["ha3c"] and not full.small
    assert full.seeds == list(range(10)) and full.steps == 3_000_000 and full.options == {}
    reduced = build_grid(parser.parse_args(["sweep", "--spec", str(ROOT / "sweeps" / "sensitivity_5_3_reduced.json")]))
    assert {(dict(r.swept)["k"], dict(r.swept)["N"]) for r in reduced.runs()} == settings
    assert len(reduced.seeds) >= 3 and reduced.steps < full.steps
    assert [r.seed for r in reduced.runs()][:9] == [0] * 9                   # every setting of seed 0 first
    # the command line overrides the spec
    short = build_grid(parser.parse_args(["sweep", "--spec", str(ROOT / "sweeps" / "sensitivity_5_3.json"),
                                          "--steps", "300000", "--seeds", "0-2"]))
    assert short.steps == 300_000 and short.seeds == [0, 1, 2]


def test_the_convergence_specs_leave_out_what_they_exclude(tmp_path):
    """exclude takes runs out of the product: issue-sized grids that are not full products."""
    parser = build_parser()

    def labels(name):
        grid = build_grid(parser.parse_args(["sweep", "--spec", str(ROOT / "sweeps" / f"{name}.json")]))
        return {(r.env, r.label) for r in grid.runs()}, len(grid.runs())

    pend, n = labels("pendulum_converge")
    assert n == 25 and ("Pendulum-v1", "copy_aug") not in pend and ("Pendulum-v1-P", "copy_aug") in pend
    window, n = labels("pendulum_window")
    assert n == 12 and {lab for _, lab in window} == {"ha3c_k=4", "ha3c_k=12", "ha3c_k=24", "concat_aug_k=2"}
    hop, n = labels("hopper_converge")
    assert n == 9 and hop == {("Hopper-v4-P", "ha3c"), ("Hopper-v4-P", "no_aug"), ("Hopper-v4", "no_aug")}
    # a pattern that leaves nothing, or one on an unknown key, is refused in one line
    for bad in ([{"algo": "ha3c"}], [{"colour": "red"}], [{}], {"algo": "ha3c"}):
        spec = tmp_path / "bad.json"
        spec.write_text(json.dumps({"algos": ["ha3c"], "envs": [ENV], "seeds": [0], "steps": 10, "exclude": bad}))
        with pytest.raises(SweepError) as e:
            build_grid(parser.parse_args(["sweep", "--spec", str(spec)]))
        assert "exclude" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("key,value,message", [
    ("algos", [], "spec algos []: give a non-empty list of names"),
    ("envs", [], "spec envs []: give a non-empty list of names"),
    ("set", {"k": []}, "spec set k: an empty list of values"),
    ("set", "k=4", "spec set: give an object"),
    ("steps", True, "steps true: give a whole positive number"),
    ("steps", 300.7, "steps 300.7: give a whole positive number"),
    ("steps", [300], "steps [300]: give a whole positive number"),
    ("steps", "lots", "steps \"lots\": give a whole positive number"),
    ("steps", 0, "steps 0: give a whole positive number"),
    ("seeds", [0, True], "spec seeds [0, true]: seeds are whole numbers"),
])
def test_spec_values_of_the_wrong_type_are_one_line_naming_the_key(key, value, message, tmp_path, capsys):
    """No exclude in the spec, so none is blamed; no steps taken from a bool, a float cut, or a traceback."""
    spec = {"algos": ["ha3c"], "envs": [ENV], "seeds": [0], "steps": 100, key: value}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    assert main(["sweep", "--spec", str(tmp_path / "spec.json"), "--out", str(tmp_path / "root"), "--dry-run"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and message in err[0] and "exclude" not in err[0], err
    assert not (tmp_path / "root").exists()


def test_whole_steps_in_a_spec_are_taken(tmp_path):
    for value in (300, 3e2, "300"):
        (tmp_path / "spec.json").write_text(json.dumps({"algos": ["ha3c"], "envs": [ENV], "seeds": [0], "steps": value}))
        assert build_grid(build_parser().parse_args(["sweep", "--spec", str(tmp_path / "spec.json")])).steps == 300
