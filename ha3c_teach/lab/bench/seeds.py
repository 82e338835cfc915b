"""`python -m ha3c_teach bench --seeds S`: the update throughput of S seeds in one process
(stacked, multiseed.py) against the same S seeds as S separate processes.

Three layouts of the same work (S agents with Hopper's sizes, each on its own filled
replay), measured one after the other on this machine, in updates per second summed
over the seeds:

* ``processes``: S processes at once, each one seed with max(1, threads // S) torch threads
  (what a sweep with --jobs S does);
* ``stacked``: one process with `threads` threads, one stacked update for all S seeds;
* ``one after the other``: one process, the S seeds' updates in turn (`--no-stack`).

It prints; it asserts nothing.  Only the updates are timed (they are most of a run's time:
`bench --running-time`).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import torch

from .. import bench


def _agents(preset: str, seeds: int, batch: int, device, amp: str):
    """S agents with Hopper's sizes, each with its own filled replay (`bench._agent_and_replay`)."""
    pkg = sys.modules[__name__.partition(".")[0]]          # the package (ha3c_teach), not its lab
    return tuple(zip(*[bench._agent_and_replay(pkg, preset, batch, device, amp) for _ in range(seeds)]))


def _rate(fn, updates_per_call: int, seconds: float) -> float:
    """Updates per second of fn() (after two warm-up calls), over at least `seconds`."""
    fn(), fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        if time.perf_counter() - t0 >= seconds:
            return n * updates_per_call / (time.perf_counter() - t0)


def one_process(preset: str, seeds: int, batch: int, stacked: bool, seconds: float, device="cpu", amp="off") -> float:
    """Updates per second summed over `seeds` agents in one process, stacked or one after the other."""
    from ..multiseed import Stacked
    agents, replays = _agents(preset, seeds, batch, device, amp)
    if stacked and seeds > 1:
        runner = Stacked(agents)
        return _rate(lambda: runner.train_step(replays), seeds, seconds)
    return _rate(lambda: [a.train_step(r) for a, r in zip(agents, replays)], seeds, seconds)


def processes(preset: str, seeds: int, batch: int, threads: int, seconds: float, amp="off") -> float:
    """S single-seed processes started together; the sum of their rates."""
    per = max(1, threads // seeds)
    code = ("import sys, torch; torch.set_num_threads(int(sys.argv[1])); from ha3c_teach.lab.bench import seeds as bench_seeds; "
            "print(bench_seeds.one_process(sys.argv[2], 1, int(sys.argv[3]), False, float(sys.argv[4]), amp=sys.argv[5]))")
    env = dict(os.environ, OMP_NUM_THREADS=str(per))
    procs = [subprocess.Popen([sys.executable, "-c", code, str(per), preset, str(batch), str(seconds), amp],
                              stdout=subprocess.PIPE, text=True, env=env) for _ in range(seeds)]
    rates = []
    for p in procs:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"a bench process failed (exit {p.returncode})")
        rates.append(float(out.strip().splitlines()[-1]))
    return sum(rates)


def run(presets=("ha3c",), seeds: int = 4, batches=(256,), seconds: float = 20.0, device="cpu", amp="off",
        progress=print) -> dict:
    """`bench --seeds S`: stacked, in turn and separate processes, per preset and batch."""
    from ...model_io import pick_device
    from ...results import machine
    from .running_time import cpu_name
    device = pick_device(device)
    if seeds < 2:
        raise ValueError(f"--seeds {seeds}: compare at least 2 seeds")
    threads = torch.get_num_threads()
    rows = []
    for preset in presets:
        for batch in batches:
            row = {"preset": preset, "batch": batch, "seeds": seeds}
            row["processes"] = processes(preset, seeds, batch, threads, seconds, amp) if device.type == "cpu" else None
            row["stacked"] = one_process(preset, seeds, batch, True, seconds, device, amp)
            row["one_after_the_other"] = one_process(preset, seeds, batch, False, seconds, device, amp)
            rows.append(row)
            if progress:
                progress(f"  {preset} batch {batch}: " + ", ".join(f"{k} {v:.1f}" for k, v in row.items()
                                                                    if isinstance(v, float)))
    return {"what": "updates per second summed over the seeds", "threads": threads, "device": str(device),
            "amp": amp, "seconds_per_measurement": seconds, "machine": dict(machine(), cpu=cpu_name()), "torch": torch.__version__,
            "rows": rows}


def format_table(res: dict) -> str:
    """`run`'s result as a table."""
    lines = [f"{res['what']}; {res['threads']} threads, {res['device']}, {res['machine'].get('cpu', '')}",
             f"{'preset':10s} {'batch':>5s} {'seeds':>5s} {'processes':>10s} {'stacked':>8s} {'in turn':>8s} "
             f"{'stacked/processes':>18s}"]
    for r in res["rows"]:
        ratio = f"x{r['stacked'] / r['processes']:.2f}" if r["processes"] else "-"
        procs = f"{r['processes']:.1f}" if r["processes"] else "-"
        lines.append(f"{r['preset']:10s} {r['batch']:5d} {r['seeds']:5d} {procs:>10s} {r['stacked']:8.1f} "
                     f"{r['one_after_the_other']:8.1f} {ratio:>18s}")
    return "\n".join(lines)


if __name__ == "__main__":                       # a quick look: python -m ha3c_teach.lab.bench.seeds
    print(json.dumps(run(seconds=5.0), indent=1))
