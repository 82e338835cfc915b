"""lab/final_policy.py: a run's saved policy replayed, against a plain loop that steps the env itself."""
import json

import numpy as np
import pytest
import torch

from ha3c_teach.lab import final_policy
from ha3c_teach.lab.cli import main


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("fp")
    out = root / "InvertedPendulum-v4" / "ha3c" / "seed3"
    assert main(["train", "--algo", "ha3c", "--env", "InvertedPendulum-v4", "--steps", "400", "--small",
                 "--start-steps", "200", "--eval-freq", "400", "--eval-episodes", "1", "--hidden-dim", "32",
                 "--zs-dim", "16", "--conv-channels", "8", "--seed", "3", "--out", str(out), "--no-progress",
                 "--threads", "1"]) == 0
    return root, out


def test_replay_matches_a_plain_loop(tiny_run):
    """Return, steps and the cart's x displacement equal those of a loop that resets with the documented seed,
    steps the env with agent.act on the last k observations (zeros before the first), and reads qpos[0] itself."""
    from ha3c_teach.envs import ActionScaler, make_env
    from ha3c_teach.model_io import load_model
    root, out = tiny_run
    got = final_policy.replay(out, "InvertedPendulum-v4", seed=3, episodes=2)
    agent = load_model(out / "model.pt")
    env = make_env("InvertedPendulum-v4")
    scaler = ActionScaler(env.action_space)
    for e, ep in enumerate(got):
        obs, _ = env.reset(seed=20_000 + 300 + e)
        zeros = np.zeros_like(obs)
        x0, states = float(env.unwrapped.data.qpos[0]), [zeros] * (agent.cfg.window - 1) + [obs]
        total, steps, done = 0.0, 0, False
        while not done:
            w = torch.as_tensor(np.asarray(states[-agent.cfg.window:], np.float32))  # (k, d): s_{k,t}
            obs, r, term, trunc, _ = env.step(scaler.to_env(agent.act(w, explore=False,
                                                                      use_checkpoint=agent.cfg.checkpoints)))
            total, steps, done = total + r, steps + 1, term or trunc
            states.append(obs)
        assert ep["steps"] == steps and ep["return"] == pytest.approx(total, abs=0.06)
        assert ep["x_moved"] == pytest.approx(float(env.unwrapped.data.qpos[0]) - x0, abs=1e-3)


def test_describe_writes_provenance_and_bad_input_is_one_line(tiny_run, tmp_path, capsys):
    root, _ = tiny_run
    dest = tmp_path / "fp.json"
    assert final_policy.main([str(root), "--episodes", "1", "--out", str(dest)]) == 0
    d = json.loads(dest.read_text())
    (row,) = d["runs"]
    assert row["run"] == "InvertedPendulum-v4/ha3c/seed3" and row["seed"] == 3 and len(row["episodes"]) == 1
    assert {"commit", "machine", "versions", "command", "wall_s"} <= set(d)
    capsys.readouterr()
    for argv, message in (([str(tmp_path)], "no finished run with a model.pt"),
                          ([str(root), "--episodes", "0"], "--episodes 0 must be >= 1")):
        assert final_policy.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err


def test_no_two_replays_share_a_reset_seed(tiny_run):
    """Over seeds 0-299 and every allowed episode the reset seeds are all distinct (20_000 + 100 s + e collided
    from episode 100 on, with the next seed's first ones), and an episode count past that is one line."""
    seeds = [final_policy.reset_seed(s, e) for s in range(300) for e in range(final_policy.MAX_EPISODES)]
    assert len(set(seeds)) == len(seeds) and final_policy.reset_seed(3, 1) == 20_301
    with pytest.raises(ValueError, match="at most 100 episodes"):
        final_policy.replay(tiny_run[1], "InvertedPendulum-v4", seed=3, episodes=101)
    assert final_policy.main([str(tiny_run[0]), "--episodes", "101"]) == 2


def test_also_current_replays_the_actor_being_trained(tiny_run, tmp_path):
    """--also-current: a run evaluated with its checkpoint policy gets its current actor's replays on the same reset
    seeds, equal to `replay(use_checkpoint=False)` and apart from the checkpoint's where the two actors differ."""
    from ha3c_teach.model_io import load_model
    root, out = tiny_run
    dest = tmp_path / "both.json"
    assert final_policy.main([str(root), "--episodes", "2", "--also-current", "--out", str(dest)]) == 0
    (row,) = json.loads(dest.read_text())["runs"]
    assert row["current_episodes"] == final_policy.replay(out, "InvertedPendulum-v4", seed=3, episodes=2,
                                                           use_checkpoint=False)
    assert row["episodes"] == final_policy.replay(out, "InvertedPendulum-v4", seed=3, episodes=2)
    agent = load_model(out / "model.pt")
    differ = any(not torch.equal(p, q) for p, q in zip(agent.actor.parameters(), agent.checkpoint_actor.parameters()))
    assert agent.cfg.checkpoints and differ        # the tiny run's two actors are not the same network
    assert row["current_episodes"] != row["episodes"]
    assert final_policy.main([str(root), "--episodes", "1", "--out", str(tmp_path / "one.json")]) == 0
    assert "current_episodes" not in json.loads((tmp_path / "one.json").read_text())["runs"][0]
