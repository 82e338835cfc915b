"""The Stable-Baselines3 peers: a smoke run that writes this package's files, their stated
hyper-parameters, and one-line errors (missing library, a field a peer does not read)."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ha3c_teach import segments
from ha3c_teach.lab import peers, zoo
from ha3c_teach.lab.cli import main
from ha3c_teach.results import EVAL_COLUMNS

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")


def test_sb3_sac_smoke_run_writes_our_files(tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "train", "--algo", "sb3:sac", "--env", "InvertedPendulum-v4",
                        "--steps", "600", "--small", "--start-steps", "200", "--eval-freq", "300", "--eval-episodes", "2",
                        "--seed", "3", "--threads", "1", "--no-progress", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    with open(out / "evaluations.csv") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames == EVAL_COLUMNS
    assert [int(r["step"]) for r in rows] == [0, 300, 600] and int(rows[0]["training_steps"]) == 0
    assert int(rows[-1]["training_steps"]) > 0
    assert [float(r["best_return_mean"]) for r in rows] == [max(float(x["return_mean"]) for x in rows[:i + 1])
                                                              for i in range(len(rows))]
    info = json.loads((out / "run.json").read_text())
    assert info["preset"] == "sb3:sac" and info["env_id"] == "InvertedPendulum-v4" and info["seed"] == 3
    assert info["finished"] and info["steps_done"] == 600 and info["budget"].startswith("small")
    assert info["config"] == {"eval_freq": 300, "eval_episodes": 2}
    hp = info["hyperparameters"]
    assert hp["learning_starts"] == 200 and hp["batch_size"] == 64 and hp["ent_coef"] == "auto"
    assert "rl-baselines3-zoo" in info["hyperparameters_source"] and info["peer"]["class"] == "SAC"
    assert info["packages"]["stable-baselines3"]
    assert (out / "model.zip").exists()
    # one process made it: one segment, as a preset's run.json has, with the CPU that a cost estimate names
    (seg,) = info["segments"]
    assert (seg["step_from"], seg["step_to"], seg["ended"]) == (0, 600, "finished")
    assert seg["training_steps_to"] == info["training_steps"] and seg["threads"] == 1
    assert seg["cpu"] == segments.cpu_model() and 0 < seg["wall_s"] <= info["wall_s"]


def test_peer_hyperparameters_are_stated():
    td3 = peers.hyperparameters("sb3:td3")
    assert td3["learning_starts"] == 10_000 and td3["learning_rate"] == 1e-3 and td3["batch_size"] == 256
    assert td3["action_noise"] == {"type": "normal", "std": 0.1} and td3["policy_kwargs"] == {"net_arch": [400, 300]}
    assert td3["policy_delay"] == 2 and td3["target_policy_noise"] == 0.2        # the library's defaults, stated too
    sac = peers.hyperparameters("sb3:sac")
    assert sac["learning_starts"] == 10_000 and sac["learning_rate"] == 3e-4 and sac["tau"] == 0.005
    tqc = peers.hyperparameters("sb3:tqc")
    assert tqc["top_quantiles_to_drop_per_net"] == 2 and tqc["learning_starts"] == 10_000
    crossq = peers.hyperparameters("sb3:crossq")
    assert crossq["policy_kwargs"]["net_arch"] == {"pi": [256, 256], "qf": [2048, 2048]} and crossq["policy_delay"] == 3
    small = peers.hyperparameters("sb3:sac", small=True, overrides={"start_steps": 123, "gamma": 0.98})
    assert small["learning_starts"] == 123 and small["batch_size"] == 64 and small["gamma"] == 0.98
    assert json.loads(json.dumps(crossq)) == crossq                            # stated in run.json as it is


def test_a_missing_library_is_one_line(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)              # as if not installed
    assert main(["train", "--algo", "sb3:sac", "--env", "InvertedPendulum-v4", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'ha3c_teach[sb3]'" in err[0] and "stable-baselines3" in err[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("args,message", [
    (["--k", "12"], "k is not read by sb3:sac"),
    (["--batch-size", "0"], "batch_size=0"),
    (["--resume", "somewhere"], "do not resume"),
])
def test_peer_bad_input_is_one_line(args, message, capsys, tmp_path):
    assert main(["train", "--algo", "sb3:sac", "--env", "InvertedPendulum-v4", "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("held,message", [
    ("run.json", "already holds a run; choose another --out"),
    ("state.pt", "already holds a run; choose another --out"),          # a preset's run: no --resume offered
    ("evaluations.csv", "holds evaluations.csv, which is not this package's run"),
    ("seed0/state.pt", "holds the seed folders of a many-seeds run"),
])
def test_a_peers_out_is_checked_as_a_presets(held, message, capsys, tmp_path):
    """A peer writes evaluations.csv and run.json as a preset does, so its --out is refused for the same files, in
    one line, and nothing there is touched."""
    f = tmp_path / "x" / held
    f.parent.mkdir(parents=True)
    f.write_text("mine")
    assert main(["train", "--algo", "sb3:sac", "--env", "InvertedPendulum-v4", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "--resume" not in err[0], err
    assert f.read_text() == "mine" and len(list((tmp_path / "x").rglob("*"))) == len(Path(held).parts)


def test_peers_join_a_sweep_like_presets(tmp_path, capsys):
    root = tmp_path / "root"
    assert main(["sweep", "--out", str(root), "--algos", "ha3c,sb3:sac,sb3:crossq", "--envs", "InvertedPendulum-v4",
                 "--seeds", "0", "--steps", "100", "--dry-run"]) == 0
    folders = [line.split()[-1] for line in capsys.readouterr().out.splitlines()[1:]]
    assert folders == [f"InvertedPendulum-v4/{a}/seed0" for a in ("ha3c", "sb3-sac", "sb3-crossq")]


# ---------------------------------------------------------------- rl-baselines3-zoo's values per env
def test_hopper_tqc_drops_five_quantiles_per_net():
    hopper = peers.hyperparameters("sb3:tqc", env_id="Hopper-v4")
    assert hopper["top_quantiles_to_drop_per_net"] == 5 and hopper["learning_starts"] == 10_000
    assert peers.hyperparameters("sb3:tqc", env_id="Hopper-v5-P")["top_quantiles_to_drop_per_net"] == 5  # its task
    assert peers.hyperparameters("sb3:tqc", env_id="Walker2d-v4")["top_quantiles_to_drop_per_net"] == 2  # the library's
    assert peers.hyperparameters("sb3:sac", env_id="Hopper-v4")["learning_starts"] == 10_000


def test_bipedal_walker_gets_its_own_entry():
    sac = peers.hyperparameters("sb3:sac", env_id="BipedalWalker-v3")
    assert sac["learning_rate"] == 7.3e-4 and sac["gamma"] == 0.98 and sac["tau"] == 0.02 and sac["use_sde"] is True
    assert sac["train_freq"] == 64 and sac["gradient_steps"] == 64 and sac["buffer_size"] == 300_000
    assert sac["policy_kwargs"] == {"log_std_init": -3, "net_arch": [400, 300], "use_expln": True}
    td3 = peers.hyperparameters("sb3:td3", env_id="BipedalWalker-v3")
    assert td3["gamma"] == 0.98 and td3["buffer_size"] == 200_000 and td3["action_noise"] == {"type": "normal", "std": 0.1}
    hard = peers.hyperparameters("sb3:td3", env_id="BipedalWalkerHardcore-v3")
    assert hard["learning_rate"] == "lin_7e-4" and hard["buffer_size"] == 1_000_000
    lr = peers.library_values(hard, 4)["learning_rate"]                # the zoo's linear schedule, to 0 at the end
    assert lr(1.0) == pytest.approx(7e-4) and lr(0.5) == pytest.approx(3.5e-4) and lr(0.0) == 0.0
    assert peers.hyperparameters("sb3:crossq", env_id="BipedalWalker-v3")["policy_kwargs"] == {
        "net_arch": {"pi": [256, 256], "qf": [1024, 1024]}}


@pytest.mark.parametrize("algo,env", [("sb3:td3", "InvertedPendulum-v4"), ("sb3:sac", "dmc:walker-run"),
                                      ("sb3:crossq", "BipedalWalkerHardcore-v3")])
def test_an_env_without_a_zoo_entry_gets_the_fallback_entry_named_as_such(algo, env):
    assert peers.hyperparameters(algo, env_id=env) == peers.hyperparameters(algo, env_id="HalfCheetah-v4")
    values, source = peers.zoo_entry(algo, env)
    assert source.startswith(f"zoo has no {env} entry: this package's fallback, the HalfCheetah-v4 entry")


def test_the_carried_table_is_the_installed_zoos(monkeypatch):
    monkeypatch.setattr(zoo, "zoo_dir", lambda: None)                  # without rl_zoo3: the table, said so
    assert "carried in zoo.ZOO_TABLE" in peers.zoo_entry("sb3:tqc", "Hopper-v4")[1]
    assert peers.zoo_entry("sb3:tqc", "Hopper-v4")[0]["top_quantiles_to_drop_per_net"] == 5
    monkeypatch.undo()
    if zoo.zoo_dir() is None:
        pytest.skip("rl_zoo3 is not installed: only the carried table to check")
    for name, table in zoo.ZOO_TABLE.items():
        entries, where = zoo.zoo_entries(name)
        assert "installed" in where and entries == table, name


def test_run_json_records_each_value_and_its_source_per_env(tmp_path):
    infos = {}
    for env in ("Hopper-v4", "Walker2d-v4"):
        run = peers.PeerRun("sb3:tqc", env, steps=100, seed=0, out=tmp_path / env, small=True,
                            overrides={"eval_episodes": 1}, progress=False)
        run.evaluate()                                                  # writes run.json
        infos[env] = json.loads((tmp_path / env / "run.json").read_text())
    hopper, walker = infos["Hopper-v4"], infos["Walker2d-v4"]
    assert hopper["hyperparameters"]["top_quantiles_to_drop_per_net"] == 5
    assert walker["hyperparameters"]["top_quantiles_to_drop_per_net"] == 2
    assert hopper["hyperparameters_zoo"] == {"learning_starts": 10_000, "top_quantiles_to_drop_per_net": 5}
    assert walker["hyperparameters_zoo"] == {"learning_starts": 10_000}
    assert "hyperparams/tqc.yml, Hopper-v4" in hopper["hyperparameters_source"]
    assert "hyperparams/tqc.yml, Walker2d-v4" in walker["hyperparameters_source"]
    assert "small budget" in hopper["hyperparameters_source"]


def test_a_peers_first_evaluation_episode_is_the_seeded_one():
    from ha3c_teach.envs import make_env
    run = peers.PeerRun("sb3:sac", "Hopper-v4", steps=100, seed=3, small=True, overrides={"eval_episodes": 1},
                        progress=False)
    first = run.evaluate()["return_mean"]
    env = make_env("Hopper-v4")                                        # a fresh env, reset as the loop does
    obs, _ = env.reset(seed=3 + 10_000)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(run.model.predict(obs, deterministic=True)[0])
        total, done = total + float(r), term or trunc
    assert first == total
    assert run.evaluate()["return_mean"] != total                      # later episodes go on from that reset


def test_a_peer_stores_the_env_id_as_a_preset_does():
    """`report` groups by env id: a peer's dmc:walker-run must be the preset's dm_control/walker-run-v0."""
    pytest.importorskip("dm_control")
    from ha3c_teach.envs import resolve_env_id
    run = peers.PeerRun("sb3:td3", "dmc:walker-run", steps=10, small=True, progress=False)
    assert run.env_id == resolve_env_id("dmc:walker-run") == "dm_control/walker-run-v0"
    assert run.info()["env_id"] == "dm_control/walker-run-v0"
