"""The paper's numbers, read from its tables (`paper_results.json`, installed with the package), and set beside
this package's runs: `paper_row` finds the row of a run group's env, algorithm and step.

Every table gives the "average highest return" (D18) as mean ± standard deviation over seeds (10 in Tables 1
and 7, as the paper's text says); Table 1 at
300K and 3M steps on the MuJoCo -v4 tasks, Table 6 once per BipedalWalker env, Table 7 at 400K and 1M steps on
DeepMind Control tasks (`paper_reference`, docs/decisions.md D27).
"""
from __future__ import annotations

import json

# The paper's names of this package's presets and peers, as its tables write them.
PAPER_NAMES = {"ha3c": "HA3C", "td7": "TD7", "td3": "TD3", "no_aug": "No Aug.", "td3_ofe": "TD3+OFE",
               "sb3:sac": "SAC", "sb3:tqc": "TQC"}
PAPER_METRIC = "average highest return"        # every table's metric (docs/decisions.md D18)


def paper_results() -> dict:
    """The paper's Tables 1 and 6-10 (ha3c_teach/lab/paper_results.json, installed with the package)."""
    from importlib.resources import files
    return json.loads(files("ha3c_teach.lab").joinpath("paper_results.json").read_text())


def paper_numbers(env: str, step: str = "300K", table: str = "1") -> dict:
    """{algorithm: (mean, std)} from the paper's table for one env ("Hopper", ...)."""
    d = paper_results()
    t = next(t for t in d["tables"] if t["table"] == table)
    return {r["algorithm"]: (r["mean"], r["std"]) for r in t["rows"] if r["env"] == env and r["step"] == step}


def paper_reference(env_id: str) -> dict | None:
    """Where the paper reports an env id (docs/decisions.md D27): {"table", "env" (the table's
    name for it), "steps" (its time steps, earliest first), "version" (what the paper ran)},
    or None.  MuJoCo ids -> Table 1 (the paper ran -v4), BipedalWalker(-Hardcore)-v3 -> Table 6
    (one number per env at the end of its runs; the paper does not give the step),
    dm_control/<domain>-<task>-v0 and dmc:<domain>-<task> -> Table 7 (400K and 1M)."""
    import re
    from ...envs import DMC_NAMESPACE, resolve_env_id
    real = resolve_env_id(env_id)
    base = re.sub(r"-v\d+$", "", real.split("/")[-1])
    if real.startswith(DMC_NAMESPACE):
        table, env, version = "7", base, "DeepMind Control suite"
    elif base.startswith("BipedalWalker"):
        table, env, version = "6", "BipedalWalker-hardcore" if base == "BipedalWalkerHardcore" else base, "version not stated"
    else:
        table, env, version = "1", base, "the -v4 envs"
    t = next(t for t in paper_results()["tables"] if t["table"] == table)
    steps = list(dict.fromkeys(r["step"] for r in t["rows"] if r["env"] == env))
    if not steps:
        return None
    steps.sort(key=lambda s: float("inf") if s == "final" else float(s[:-1]) * (1e6 if s[-1] == "M" else 1e3))
    return {"table": table, "env": env, "steps": steps, "version": version}


def paper_label(algorithm: str, ref: dict, step: str) -> str:
    """E.g. 'paper HA3C, Table 7, average highest return at 400K steps: 713'-style text (without the number)."""
    when = "at the end of its runs (step not stated)" if step == "final" else f"at {step} steps"
    return f"paper {algorithm}, Table {ref['table']}, {PAPER_METRIC} {when}"


def step_count(step: str) -> int | None:
    """A table's step as a number of env steps: '300K' -> 300000, '3M' -> 3000000; 'final' (not stated) -> None."""
    if step == "final":
        return None
    return int(float(step[:-1]) * (1_000_000 if step[-1] == "M" else 1_000))


def paper_row(env_id: str, algorithm: str, step: int) -> dict | None:
    """The paper's number for runs of `algorithm` (a preset or peer name) on `env_id`, scored at `step` env steps:
    {"algorithm", "table", "env", "step", "mean", "std"}, or None where the paper reports none there (another
    algorithm, env or step: a comparison at 250K is not Table 1's)."""
    name = PAPER_NAMES.get(algorithm)
    ref = paper_reference(env_id) if name else None
    if ref is None:
        return None
    at = next((s for s in ref["steps"] if step_count(s) == step), None)
    row = paper_numbers(ref["env"], step=at, table=ref["table"]).get(name) if at else None
    if row is None:
        return None
    return {"algorithm": name, "table": ref["table"], "env": ref["env"], "step": at, "mean": row[0], "std": row[1]}
