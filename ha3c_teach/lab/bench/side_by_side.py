"""Runs side by side: N update loops at once against one alone, with torch's default threads
and with the package's rule (threads.py), at each preset's batch size (`bench --side-by-side N`).

Each loop is its own process, started together (each builds its agent, says it is ready,
and starts timing when all are), timing `seconds` of `HA3C.train_step` on a filled replay
with Hopper's sizes.  The table gives updates per second per process.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

HOWS = ("torch default", "shared (default)")


def worker(preset: str, batch: int, seconds: float, how: str) -> dict:
    """One timed loop (in a process of its own): waits for "go" on stdin after printing "ready"."""
    import torch
    from ... import threads
    from .. import bench
    pkg = sys.modules[__name__.partition(".")[0]]
    policy = threads.ThreadPolicy(threads.DEFAULT if how == HOWS[0] else None)
    with policy:
        agent, rb = bench._agent_and_replay(pkg, preset, batch, torch.device("cpu"), "off")
        agent.train_step(rb)                                           # the first update's allocations
        print("ready", flush=True)
        sys.stdin.readline()
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            agent.train_step(rb)
            n += 1
            policy.tick(n)                                             # as Trainer.safe_point: the rule as shipped
        rate = n / (time.perf_counter() - t0)
        return {"updates_per_s": round(rate, 2), "threads": policy.describe()}


def at_once(n: int, preset: str, batch: int, seconds: float, how: str) -> list[dict]:
    """n worker processes timed together -> their results."""
    code = ("import json, sys; from ha3c_teach.lab.bench import side_by_side as b; "
            "print(json.dumps(b.worker(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4])))")
    procs = [subprocess.Popen([sys.executable, "-c", code, preset, str(batch), str(seconds), how],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True) for _ in range(n)]
    for p in procs:                                                    # every agent built before the clock starts
        if p.stdout.readline().strip() != "ready":
            raise RuntimeError(f"a bench process failed before timing (exit {p.wait()})")
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = []
    for p in procs:
        text, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"a bench process failed (exit {p.returncode})")
        out.append(json.loads(text.strip().splitlines()[-1]))
    return out


def run(presets=("ha3c",), n: int = 2, batches=None, seconds: float = 10.0, progress=print) -> dict:
    """For each preset and batch (default: 64, the small budget's, and the preset's own): one
    process alone and n at once, with torch's default threads and with the package's rule."""
    from ... import threads
    from ...config import SMALL_BUDGET, make_config
    from ...results import machine
    from .running_time import cpu_name
    if n < 2:
        raise ValueError(f"--side-by-side {n} must be >= 2 (processes at once)")
    if n > max_side_by_side():
        raise ValueError(f"--side-by-side {n}: at most {max_side_by_side()} processes at once on this machine's "
                         f"{os.cpu_count() or 1} cores (twice its cores, at least 4); more would only time the wait "
                         "for a core")
    rows = []
    for preset in presets:
        for batch in batches or sorted({SMALL_BUDGET["batch_size"], make_config(preset).batch_size}):
            for how in HOWS:
                alone = at_once(1, preset, batch, seconds, how)[0]
                together = at_once(n, preset, batch, seconds, how)
                rows.append({"preset": preset, "batch": batch, "how": how, "alone": alone["updates_per_s"],
                             "alone_threads": alone["threads"]["now"],
                             "together": [r["updates_per_s"] for r in together],
                             "together_threads": [r["threads"]["min"] for r in together]})
                if progress:
                    progress(format_row(rows[-1]))
    return {"what": f"updates per second per process: one alone, then {n} at once", "n": n, "seconds": seconds,
            "torch_default_threads": threads.DEFAULT, "machine": dict(machine(), cpu=cpu_name()), "rows": rows}


def max_side_by_side() -> int:
    """The most processes `bench --side-by-side` starts at once: twice the cores, at least 4."""
    return max(4, 2 * (os.cpu_count() or 1))


def format_row(r: dict) -> str:
    """One row of `bench --side-by-side`'s table."""
    together = ", ".join(f"{u:.1f}" for u in r["together"])
    slow = r["alone"] / (sum(r["together"]) / len(r["together"]))
    return (f"{r['preset']:8s} {r['batch']:5d} {r['how']:17s} {r['alone']:8.1f} ({r['alone_threads']} thr) "
            f"{together:>16s} ({'/'.join(map(str, r['together_threads']))} thr)  x{slow:.2f} slower side by side")


def format_table(res: dict) -> str:
    """`run`'s result as the table `bench --side-by-side` prints."""
    lines = [f"{res['what']}; {res['seconds']:.0f} s each; torch's default: {res['torch_default_threads']} threads; "
             f"{res['machine'].get('cpu', '')}",
             f"{'preset':8s} {'batch':>5s} {'threads':17s} {'alone':>8s} {'':7s} {'at once':>16s}"]
    return "\n".join(lines + [format_row(r) for r in res["rows"]])


# Whole runs: the case a user meets (two notebooks' training cells, two `train` commands at once).
TRAIN = ("train", "--algo", "ha3c", "--env", "InvertedPendulum-v4", "--small", "--eval-episodes", "1", "--no-progress",
         "--save-states", "0")


def runs_at_once(k: int, steps: int, folder) -> list[dict]:
    """k `train` processes (seeds 0..k-1, default threads) started together -> wall time (s, from start to
    exit) and threads (run.json: the count it started with and its changes) of each."""
    from pathlib import Path
    folder = Path(folder)
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-m", "ha3c_teach", *TRAIN, "--steps", str(steps), "--eval-freq", str(steps), "--seed", str(i),
                               "--out", str(folder / f"{k}_{i}")], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True) for i in range(k)]
    out = []
    for i, p in enumerate(procs):
        _, err = p.communicate()
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(f"a timed train process failed (exit {p.returncode}): {err.strip()[-300:]}")
        seg = json.loads((folder / f"{k}_{i}" / "run.json").read_text())["segments"][-1]
        out.append({"wall_s": round(wall, 2), "threads": seg["threads"], "changes": seg.get("thread_changes", [])})
    return out


def whole_runs(n: int, steps: int = 2500, repeats: int = 1, progress=print) -> dict:
    """For each repeat: one run alone, then 2..n at once; the slowest of k at once against the run alone."""
    import tempfile
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            alone = runs_at_once(1, steps, f"{tmp}/{r}")[0]
            for k in range(2, n + 1):
                together = runs_at_once(k, steps, f"{tmp}/{r}")
                rows.append({"repeat": r, "k": k, "alone_s": alone["wall_s"], "alone_threads": alone["threads"],
                             "together_s": [x["wall_s"] for x in together], "together": together,
                             "ratio": round(max(x["wall_s"] for x in together) / alone["wall_s"], 3)})
                if progress:
                    progress(format_run_row(rows[-1]))
    return {"what": f"wall seconds of `ha3c_teach {' '.join(TRAIN)} --steps {steps} --eval-freq {steps}`: one alone, then 2..{n} at once",
            "steps": steps, "rows": rows}


def format_run_row(r: dict) -> str:
    """One row of the whole-runs table: the counts as start(step:change,...)."""
    def thr(x):
        return str(x["threads"]) + "".join(f"->{c[1]}@{c[0]}" for c in x["changes"])
    return (f"repeat {r['repeat']}: alone {r['alone_s']:6.1f} s ({r['alone_threads']} thr); {r['k']} at once "
            f"{', '.join(f'{s:.1f}' for s in r['together_s'])} s ({'; '.join(thr(x) for x in r['together'])} thr)  "
            f"slowest x{r['ratio']:.2f} the run alone")
