"""What a run's final policy does, beyond its return: episode length and distance travelled.

    python -m ha3c_teach.lab.final_policy ROOT [--episodes 2] [--also-current] [--out FILE.json]

A return can hide what earned it.  Hopper's reward is 1 per step it stays upright (the healthy reward), plus
its forward velocity, minus a small control cost; an episode lasts at most 1,000 steps.  So a policy that stands
still for 1,000 steps scores about 1,000, more than one that hops a metre forward and falls after 200 steps.
This module replays each run's saved policy (`model.pt`, the one its evaluations used: the checkpoint policy
when the agent keeps checkpoints) for a few episodes and records, per episode, the return, the number of steps
and, on MuJoCo tasks, how far the body moved along x (``qpos[0]``).  Episode e of a run with seed s is reset
with seed 20_000 + 100 s + e, e < MAX_EPISODES = 100, so that no two runs' episodes share a reset seed, and away
from the training (s) and evaluation (s + 10_000) seeds of seeds below 10_000.

A run with TD7's checkpoints is evaluated with its checkpoint policy, which a training episode replaces only
when it scores at least the best so far (`policy_checkpoints.py`): a checkpoint that stood still for 1,000 steps can
hold for long while the actor being trained falls after 150.  `--also-current` replays that actor too, on the
same reset seeds, so the two can be told apart.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .. import threads
from ..results import find_runs, git_commit, machine, package_versions

MAX_EPISODES = 100          # the width of a seed's block of reset seeds


def reset_seed(seed: int, episode: int) -> int:
    """The reset seed of `episode` of the run with `seed`: 20_000 + 100 seed + episode, one per (seed, episode)."""
    if not 0 <= episode < MAX_EPISODES:
        raise ValueError(f"episode {episode}: at most {MAX_EPISODES} episodes per run (0 to {MAX_EPISODES - 1}), "
                         "so that two runs' replays never share a reset seed")
    return 20_000 + MAX_EPISODES * int(seed) + episode


def replay(run_dir: Path, env_id: str, seed: int, episodes: int = 2, use_checkpoint: bool | None = None) -> list[dict]:
    """[{"return", "steps", "x_moved"}] for `episodes` episodes of the policy saved in run_dir/model.pt (the one its
    evaluations used, or with use_checkpoint=False the actor being trained); x_moved is None where the env has no
    MuJoCo x coordinate."""
    from ..envs import ActionScaler, make_env
    from ..history import RollingWindow
    from ..model_io import load_model
    from ..rollout import run_episode
    seeds = [reset_seed(seed, e) for e in range(episodes)]          # refused before anything is loaded
    agent = load_model(Path(run_dir) / "model.pt")
    env = make_env(env_id)
    scaler = ActionScaler(env.action_space)
    window = RollingWindow(agent.cfg.window, env.observation_space.shape[0])
    data = getattr(env.unwrapped, "data", None)
    out = []
    for s in seeds:
        env.reset(seed=s)                                            # x at the start of the episode, as run_episode
        x0 = float(data.qpos[0]) if data is not None else None      # resets with the same seed below
        ep = run_episode(agent, env, window, scaler, use_checkpoint=use_checkpoint, seed=s)
        x1 = float(data.qpos[0]) if data is not None else None
        out.append({"return": round(ep["return"], 1), "steps": ep["steps"],
                    "x_moved": None if x0 is None else round(x1 - x0, 3)})
    env.close()
    return out


def _line(eps: list[dict]) -> str:
    return "; ".join(f"return {e['return']:.0f}, {e['steps']} steps" +
                     (f", x moved {e['x_moved']:.2f}" if e["x_moved"] is not None else "") for e in eps)


def describe(root: Path, episodes: int = 2, progress=print, also_current: bool = False) -> dict:
    """`replay` for every finished run under root that saved its model, with provenance; with also_current, a run
    evaluated with its checkpoint policy gets its current actor's replays too ("current_episodes", None for the
    others).  torch's threads follow the package's rule (threads.apply_shared), unless the caller set them."""
    threads.apply_shared()
    t0 = time.perf_counter()
    runs = [r for r in find_runs(root) if r["info"].get("finished") and (Path(r["dir"]) / "model.pt").exists()]
    if not runs:
        raise ValueError(f"{root}: no finished run with a model.pt under it")
    rows = []
    for r in sorted(runs, key=lambda r: r["dir"]):
        info = r["info"]
        eps = replay(Path(r["dir"]), info["env_id"], info["seed"], episodes)
        rows.append({"run": str(Path(r["dir"]).relative_to(root)), "env": info["env_id"], "preset": info["preset"],
                     "seed": info["seed"], "episodes": eps})
        progress(f"{rows[-1]['run']}: {_line(eps)}")
        if also_current:
            checkpoints = bool((info.get("config") or {}).get("checkpoints"))
            rows[-1]["current_episodes"] = (replay(Path(r["dir"]), info["env_id"], info["seed"], episodes,
                                                   use_checkpoint=False) if checkpoints else None)
            if checkpoints:
                progress(f"{rows[-1]['run']} (current actor): {_line(rows[-1]['current_episodes'])}")
    return {"what": "each run's final policy replayed (ha3c_teach.lab.final_policy)",
            "command": "python -m ha3c_teach.lab.final_policy " + " ".join(sys.argv[1:]), "episodes_per_run": episodes,
            "reset_seeds": "20000 + 100 * seed + episode", "runs": rows, "wall_s": round(time.perf_counter() - t0, 1),
            "commit": git_commit(), "machine": machine(), "versions": package_versions()}


def main(argv=None) -> int:
    """The command line: replay every run under ROOT, print or write the JSON; bad input is one line, exit 2."""
    p = argparse.ArgumentParser(prog="python -m ha3c_teach.lab.final_policy", description=__doc__.split("\n\n")[0])
    p.add_argument("root", type=Path, help="a sweep root or a folder of run folders (each with model.pt)")
    p.add_argument("--episodes", type=int, default=2, help="episodes per run (default 2)")
    p.add_argument("--also-current", action="store_true", help="also replay the actor being trained, where the "
                   "evaluations used the checkpoint policy (TD7's checkpoints)")
    p.add_argument("--out", type=Path, default=None, help="write the JSON here (default: print it)")
    args = p.parse_args(argv)
    try:
        if not 1 <= args.episodes <= MAX_EPISODES:
            raise ValueError(f"--episodes {args.episodes} must be >= 1 and at most {MAX_EPISODES} (each run's replays take "
                             f"reset seeds 20000 + {MAX_EPISODES} seed + episode, which two runs then never share)")
        result = describe(args.root, args.episodes, progress=lambda s: print(s, file=sys.stderr),
                          also_current=args.also_current)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = json.dumps(result, indent=1)
    if args.out:
        args.out.write_text(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
