"""Run folders read into scores: the groups a report compares and each run's score at one step.

A group is one env and one algorithm label (`run_label`: a sweep's label, else the preset) over
runs of the same configuration (`results.group_by_config`); `collect` scores every run of a group
at one env step, its final and its highest evaluation up to it, and `average_highest_return` is
the paper's aggregate of the highest ones (docs/decisions.md D18).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...results import group_by_config


def run_label(run: dict) -> str:
    """The algorithm a run belongs to: a sweep's label (preset plus swept values), else the preset."""
    from ..sweep.grid import RunSpec, algo_tag, swept_items
    saved = Path(run["dir"]) / "sweep_run.json"
    if saved.exists():
        try:
            d = json.loads(saved.read_text())
            return RunSpec(d["algo"], d["env"], d["seed"], d["steps"], d["small"],
                           swept_items(d.get("set", {})), ()).label
        except (OSError, KeyError, ValueError, TypeError):
            pass
    return algo_tag(run["info"]["preset"])


def average_highest_return(best: np.ndarray) -> dict:
    """D18: mean and std over seeds of each seed's highest evaluation mean."""
    best = np.asarray(best, float)
    return {"mean": float(best.mean()), "std": float(best.std(ddof=0)), "n": int(best.size)}


def _reach(last: list) -> float:
    """A group's latest evaluation step that at least half of its runs reached (one short run does not pull it back)."""
    return sorted(last, reverse=True)[(len(last) - 1) // 2]


def collect(runs: list[dict], step: int | None = None) -> dict:
    """{(env, label): {"step", "seeds", "final", "best", "dirs", "excluded", "reach"}} for the groups of
    `results.group_by_config` (by env, `run_label` and the whole configuration; a repeated seed is refused):
    per run, at the step S (by default, per env, the earliest of its groups' reaches (`_reach`), so that all
    algorithms of an env are scored at one step), the final score (the evaluation mean at the last evaluation
    <= S) and the highest one.  Runs that stop before S are "excluded"; ValueError when no run reaches S."""
    groups = group_by_config([r for r in runs if r["evaluations"].get("step")], run_label)
    last = {key: [max(r["evaluations"]["step"]) for r in rs] for key, rs in groups.items()}
    env_step: dict = {}
    for (env, _), ls in last.items():
        env_step[env] = min(env_step.get(env, float("inf")), _reach(ls))
    out = {}
    for key, rs in sorted(groups.items()):
        s = int(env_step[key[0]]) if step is None else int(step)
        keep = [r for r, l in zip(rs, last[key]) if l >= s]
        excluded = [r["dir"] for r, l in zip(rs, last[key]) if l < s]
        if not keep:
            continue
        upto = [np.asarray(r["evaluations"]["return_mean"])[np.asarray(r["evaluations"]["step"]) <= s] for r in keep]
        final, best = [float(x[-1]) for x in upto], [float(x.max()) for x in upto]
        out[key] = {"step": s, "seeds": [r["info"].get("seed") for r in keep], "final": np.asarray(final),
                    "best": np.asarray(best), "dirs": [r["dir"] for r in keep], "excluded": excluded,
                    "reach": int(_reach(last[key]))}
    if groups and not out:
        raise ValueError(f"--step {step} is beyond every run: the last evaluations are at steps "
                         + ", ".join(f"{v:.0f}" for v in sorted({v for ls in last.values() for v in ls})))
    return out
