"""Sweeps: the Cartesian product of presets x envs x seeds x swept config values, one
run folder per combination, run by a process pool on this machine or as Ray tasks.

    python -m ha3c_teach sweep --algos ha3c,no_aug --envs Hopper-v4 --seeds 0,1,2 \\
        --steps 25000 --set k=4,6,12 --out runs/k_sweep

Layout of ROOT (docs/decisions.md D28):

    ROOT/index.csv, ROOT/index.json       every run ever planned in ROOT: what, where, status
    ROOT/<env>/<algo>[_<key>=<v>...]/seed<s>/
        sweep_run.json                     what this folder was started for (its identity)
        train.log                          stdout and stderr of every attempt
        run.json, evaluations.csv, ...     what `train --out` writes (results.py)

Each run is one `python -m ha3c_teach train` process with one torch thread, so a run
in a sweep is exactly the run that command gives, resumable from its state.pt like
any other.  Re-running a sweep skips finished runs, resumes interrupted ones from their
state.pt, retries failed ones, and refuses (one line, before anything starts) a ROOT
whose folders were started with other settings.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import sys
from pathlib import Path

from .backends import check_ray, run_local, run_ray, try_lock
from .grid import SweepError, build_grid, load_spec, validate
from .index import Index, check_root, resolved_settings


# -------------------------------------------------------------- the command
def default_jobs() -> int:
    """Runs at a time by default: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def add_parser(sub, add_config_options) -> None:
    """The `sweep` command's options."""
    import argparse
    s = sub.add_parser("sweep", help="run presets x envs x seeds x config values, one run folder each",
                       description="Runs the Cartesian product of --algos, --envs, --seeds and each --set's values, "
                                   "one `train` process (one torch thread) per run, and keeps ROOT/index.csv. "
                                   "Re-running it skips finished runs, resumes interrupted ones and retries failed ones.")
    s.add_argument("--spec", type=Path, default=None, metavar="FILE",
                   help="a sweep spec (JSON; e.g. sweeps/sensitivity_5_3.json); options given here override it")
    s.add_argument("--algos", default=None, help="comma-separated presets and peers (sb3:sac, sb3:td3, sb3:tqc, sb3:crossq)")
    s.add_argument("--envs", default=None, help="comma-separated Gymnasium env ids")
    s.add_argument("--seeds", default=None, help="comma-separated seeds, or a range: 0-9")
    s.add_argument("--steps", type=int, default=None, help="environment steps of every run")
    s.add_argument("--out", type=Path, default=None, metavar="ROOT", help="the sweep's folder")
    s.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2",
                   help="sweep a config field over values (repeatable: the product of all --set)")
    s.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local (default): a process pool on this machine; ray: Ray tasks")
    s.add_argument("--address", default=None, help="with --backend ray: an existing cluster (e.g. auto, or "
                   "ray://HOST:10001); by default a local Ray instance is started")
    s.add_argument("--jobs", type=int, default=None, help=f"runs at a time (default: the cores, {default_jobs()} here)")
    s.add_argument("--small", action="store_true", default=None, help="every run with train's --small budget")
    s.add_argument("--save-every", type=int, default=10_000, help="env steps between resumable states (default 10000)")
    s.add_argument("--save-states", type=int, default=5000, help="visited states per run (default 5000; 0: none)")
    s.add_argument("--device", default="auto", help="as train's --device (default auto)")
    s.add_argument("--tensorboard", action="store_true", help="each run logs TensorBoard scalars to its folder's "
                   "tensorboard/ (train's --tensorboard; extra tensorboard)")
    s.add_argument("--dry-run", action="store_true", help="print the plan and change nothing")
    s.add_argument("--cost-from", action="append", type=Path, default=[], metavar="ROOT",
                   help="print what the sweep would cost in core-hours, from the wall times of the runs under ROOT "
                        "(repeatable; sweep/cost.py), and change nothing")
    s.add_argument("--no-progress", action="store_true", help="no progress bar (still a line per finished run)")
    s.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")
    add_config_options(s)


def _jobs(args) -> int:
    """--jobs, or the cores; refused below 1."""
    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise SweepError(f"--jobs {jobs} must be >= 1")
    return jobs


def cmd_sweep(args) -> int:
    """`sweep`: plan, validate and run the grid; exit 0 done, 1 some failed, 130 interrupted."""
    from tqdm.auto import tqdm
    grid = build_grid(args)
    if args.cost_from:                           # an estimate: no ROOT, no backend, nothing written
        from . import cost
        jobs = _jobs(args)
        validate(grid)
        print(cost.format_estimate(grid.name, cost.estimate(grid.runs(), cost.measured_rates(args.cost_from)),
                                   args.cost_from, jobs))
        return 0
    spec_out = load_spec(args.spec).get("out") if args.spec else None
    root = args.out or (Path(spec_out) if spec_out else None)
    if root is None:
        raise SweepError("--out ROOT is required: the folder that holds the sweep's runs")
    jobs = _jobs(args)
    if args.backend == "ray":
        check_ray(args.address)                  # in seconds, before any plan, index or progress bar
    for flag, value in (("--save-every", args.save_every), ("--save-states", args.save_states)):
        if value < 0:
            raise SweepError(f"{flag} {value} must be >= 0")
    validate(grid)
    specs = grid.runs()
    planned = json.loads(json.dumps({s.folder: {**s.identity(), **resolved_settings(s)} for s in specs}))
    states = check_root(root, specs, planned)
    counts = {k: sum(v == k for v in states.values()) for k in ("done", "resume", "restart", "new")}
    head = (f"sweep{' ' + grid.name if grid.name else ''}: {len(specs)} runs in {root} ({counts['done']} done, {counts['resume']} to resume, "
            f"{counts['restart'] + counts['new']} to start), {args.backend} backend, {jobs} at a time")
    print(head, flush=True)
    left = None
    if (counts["resume"] or counts["done"]) and args.backend == "local":     # runs of this root to price from
        from .cost import time_left
        left = time_left([s for s in specs if states[s.folder] != "done"], root, jobs)
    if args.dry_run:
        for s in specs:
            print(f"  {states[s.folder]:8s} {s.folder}")
        if left:
            print(left)
        return 0
    if left:
        print(left, flush=True)
    root.mkdir(parents=True, exist_ok=True)
    driver_lock = open(root / ".sweep.lock", "a")
    if not try_lock(driver_lock):
        raise SweepError(f"another sweep is running on {root}; wait for it or stop it first")
    index = Index(root, args.backend)
    for s in specs:
        index.plan(s, states[s.folder])
    index.write()
    opts = {"device": args.device, "save_every": args.save_every, "save_states": args.save_states,
            "tensorboard": bool(args.tensorboard)}
    todo = [s for s in specs if states[s.folder] != "done"]
    tasks = [{"folder": s.folder, "dir": str((root / s.folder).resolve()), "identity": planned[s.folder],
              "spec": {**s.__dict__, "swept": list(s.swept), "options": list(s.options)}, "opts": opts} for s in todo]
    bar = tqdm(total=len(specs), initial=counts["done"], desc="sweep", unit="run", disable=args.no_progress,
               file=sys.stderr, dynamic_ncols=True)
    tally = {"done": 0, "failed": 0, "interrupted": 0, "busy": 0, "pending": 0}
    failed_logs = []

    def on_start(folder, proc):
        index.update(folder, status="running", host=socket.gethostname(), pid=proc.pid,
                     attempts=int(index.rows[folder].get("attempts") or 0) + 1)

    def on_done(task, res):
        folder = task["folder"]
        status = res.get("status", "failed")
        tally[status] = tally.get(status, 0) + 1
        row = {k: res.get(k) for k in ("status", "action", "exit_code", "message", "host", "wall_s",
                                       "final_return", "best_return") if k in res}
        if args.backend == "ray" and res.get("status") not in ("busy", "pending"):
            row["attempts"] = int(index.rows[folder].get("attempts") or 0) + 1
        index.update(folder, **row)
        if status in ("done", "failed"):
            bar.update(1)
        score = "" if res.get("final_return") is None else f", last evaluation {res['final_return']:.1f}"
        if status == "done":
            line = f"done    {folder} ({res.get('action')}, {res.get('wall_s', 0):.0f} s{score})"
        elif status == "failed":
            failed_logs.append(res.get("log"))
            line = f"FAILED  {folder}: {res.get('message')}; log: {res.get('log')}"
        else:
            line = f"{status:7s} {folder}: {res.get('message', '')}"
        tqdm.write(line, file=sys.stdout)
        sys.stdout.flush()

    old_term = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        if args.backend == "ray":
            run_ray(tasks, jobs, args.address, on_done)
        else:
            run_local(tasks, jobs, on_start, on_done)
    except KeyboardInterrupt:
        bar.close()
        print(f"sweep interrupted: the running runs saved their state; re-run the same command to continue "
              f"(index: {root / 'index.csv'})")
        return 130
    finally:
        signal.signal(signal.SIGTERM, old_term)
        bar.close()
        driver_lock.close()
    summary = (f"sweep finished: {len(specs)} runs, {counts['done']} skipped as done, {tally['done']} trained, "
               f"{tally['failed']} failed")
    if tally["busy"]:
        summary += f", {tally['busy']} busy in another process"
    print(summary + f"; index: {root / 'index.csv'}")
    if tally["failed"] or tally["busy"]:
        if tally["failed"]:
            print("re-run the same command to retry the failed runs; their logs: " + ", ".join(map(str, failed_logs)))
        return 1
    return 0


def _raise_interrupt(*_):
    raise KeyboardInterrupt

