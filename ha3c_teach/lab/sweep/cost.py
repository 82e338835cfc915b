"""What a sweep would cost, read off the wall times of runs already made (`sweep --cost-from ROOT`).

A run's time goes into its warm-up (random actions, no updates) and its training.  Each run folder's
evaluations.csv holds the wall time at every evaluation (cumulative over resumes), so each interval
between two evaluations gives seconds per environment step, of the warm-up where no update was made
in it and of training where one was.  Runs on a shared machine are slowed, some intervals several
times over, by other work (and a run paused with SIGSTOP keeps its clock running), so a (preset, env,
sizes) gets two rates over its runs' intervals: the fastest, what the CPU gives a run when nothing else
is running beside the sweep, and the median, what these runs got.  The estimate is the range between.
Sizes are the config values an update's cost follows (`SIZES`: batch, widths, history, ...), so a
25K-step run at batch 256 never prices a run at batch 512.  A run of the sweep whose env was not
measured takes the rate of its preset at its sizes on another env, and says so (an update's cost
hardly follows the env: the networks' inputs are a small part of them); one never measured at its
sizes is left out of the totals, and named.

    core-hours of a run = (warm-up steps x warm-up rate + training steps x training rate) / 3600

with one core per run (each run of a sweep trains on one torch thread).  A machine of J cores needs
at least core-hours / J hours; a Ray cluster of C cores, core-hours / C.
"""
from __future__ import annotations

import csv
import json
import statistics
from dataclasses import dataclass, field
from pathlib import Path

from .grid import SweepError

SIZES = ("agent", "batch_size", "hidden_dim", "zs_dim", "encoder", "history", "k", "N", "conv_channels",
         "lstm_hidden", "policy_freq", "ofe_layers", "ofe_units", "amp", "eval_freq", "eval_episodes")


@dataclass
class Rate:
    """Seconds per environment step of one (algo, env), from `runs` run folders."""
    warmup_s: float | None                      # per step of the warm-up, median (None: no interval measured)
    train_fast: float | None                    # per step of training, the fastest interval
    train_s: float | None                       # per step of training, the median interval
    warmup_start: int                           # the measured runs' warm-up length (steps)
    intervals: int = 0                          # training intervals the median is taken over
    runs: int = 0
    cpus: set = field(default_factory=set)


def _intervals(csv_path: Path) -> list[tuple[int, float, bool]]:
    """(steps, seconds, trained) of each interval between two evaluations of one run."""
    with open(csv_path, newline="") as fh:
        rows = [(int(float(r["step"])), float(r["wall_s"]), int(float(r["training_steps"])))
                for r in csv.DictReader(fh) if r.get("wall_s") not in (None, "")]
    return [(s1 - s0, w1 - w0, n1 > n0) for (s0, w0, n0), (s1, w1, n1) in zip(rows, rows[1:]) if s1 > s0 and w1 >= w0]


def _run_algo(folder: Path, info: dict) -> str | None:
    """The algo a run folder was made by: its sweep_run.json's, else run.json's preset."""
    try:
        return json.loads((folder / "sweep_run.json").read_text())["algo"]
    except (OSError, ValueError, KeyError):
        return info.get("preset")


def sizes(config: dict | None) -> tuple | None:
    """The values of SIZES in a run's config (a field an older run did not record: its default); None for a
    peer, which has no Config."""
    if not config:
        return None
    from ...config import Config
    default = Config().to_dict()
    return tuple(config.get(k, default[k]) if config.get(k) is not None else default[k] for k in SIZES)


def planned_sizes(spec) -> tuple | None:
    """SIZES of the config a sweep's run will train with (None for a peer)."""
    from ...config import PRESETS, make_config
    if spec.algo not in PRESETS:
        return None
    return sizes(make_config(spec.algo, env_id=spec.env, small=spec.small, **spec.overrides).to_dict())


def measured_rates(roots) -> dict[tuple, Rate]:
    """{(algo, env, sizes): Rate} over every run folder (a run.json beside an evaluations.csv) under `roots`."""
    found: dict[tuple, list] = {}
    for root in map(Path, roots):
        if not root.is_dir():
            raise SweepError(f"--cost-from {root}: no such folder")
        for run_json in sorted(root.rglob("run.json")):
            folder = run_json.parent
            try:
                info = json.loads(run_json.read_text())
                pieces = _intervals(folder / "evaluations.csv")
            except (OSError, ValueError, KeyError):
                continue                                  # not a run folder, or one cut off: nothing to read
            algo, env = _run_algo(folder, info), info.get("env_id")
            if algo and env and pieces:
                found.setdefault((algo, env, sizes(info.get("config"))), []).append((info, pieces))
    rates = {}
    for key, runs in found.items():
        warm = [sec / steps for steps, sec, trained in (p for _, ps in runs for p in ps) if not trained]
        train = [sec / steps for steps, sec, trained in (p for _, ps in runs for p in ps) if trained]
        cpus = {s.get("cpu") or "CPU not recorded" for info, _ in runs for s in info.get("segments") or [{}]}
        start = int((runs[0][0].get("config") or {}).get("start_steps") or 0)
        rates[key] = Rate(statistics.median(warm) if warm else None, min(train) if train else None,
                          statistics.median(train) if train else None, start, len(train), len(runs), cpus)
    if not rates:
        raise SweepError(f"--cost-from {', '.join(map(str, roots))}: no run folder with evaluations and wall times")
    return rates


def _warmup_steps(algo: str, env: str, rate: Rate) -> int:
    """The warm-up of a run of `algo` on `env`: its preset's start_steps, else the measured runs'."""
    try:
        from ...config import make_config
        return int(make_config(algo, env_id=env).start_steps)
    except (ValueError, KeyError, TypeError):
        return rate.warmup_start


def estimate(specs, rates: dict) -> list[dict]:
    """One row per (algo, env, sizes) of the sweep's runs: runs, steps, the rate used and where it was measured,
    and hours per run at the fastest and the median rate (`fast`, `hours`; None where the algo was never
    measured at those sizes)."""
    groups: dict[tuple, list] = {}
    for s in specs:
        groups.setdefault((s.algo, s.env, planned_sizes(s)), []).append(s)
    rows = []
    for (algo, env, size), runs in groups.items():
        measured_on = env if (algo, env, size) in rates else next((e for a, e, z in rates if (a, z) == (algo, size)),
                                                                  None)
        rate = rates.get((algo, measured_on, size))
        other_sizes = rate is None and any(a == algo for a, _, _ in rates)
        row = {"algo": algo, "env": env, "runs": len(runs), "steps": runs[0].steps, "measured_on": measured_on,
               "rate": rate, "fast": None, "hours": None, "other_sizes": other_sizes}
        if rate is not None and rate.train_s is not None:
            warm = min(_warmup_steps(algo, env, rate), runs[0].steps)
            warm_s = rate.warmup_s if rate.warmup_s is not None else rate.train_s
            row["fast"], row["hours"] = ((warm * warm_s + (runs[0].steps - warm) * per_step) / 3600
                                         for per_step in (rate.train_fast, rate.train_s))
        rows.append(row)
    return rows


def format_estimate(name: str, rows: list[dict], roots, jobs: int) -> str:
    """The estimate as the command prints it: a line per (algo, env, sizes), then the totals, each as the
    range from the fastest interval's rate to the median's."""
    n = sum(r["runs"] for r in rows)
    lines = [f"cost of sweep{' ' + name if name else ''} ({n} runs), from the wall times of the runs in "
             f"{', '.join(map(str, roots))}; one core per run; each value from the fastest interval's rate "
             "to the median's:",
             f"  {'algo':10s} {'env':16s} {'runs':>4s} {'steps':>10s} {'s per 5K steps':>15s} {'h per run':>12s} "
             f"{'core-h':>15s}  measured"]
    fast = slow = long_fast = long_slow = 0.0
    missing: dict[str, list] = {}
    for r in rows:
        rate = r["rate"]
        if r["hours"] is None:
            missing.setdefault(r["algo"], []).append(r["env"])
            why = "measured only at other sizes (batch, widths)" if r["other_sizes"] else "not measured"
            lines.append(f"  {r['algo']:10s} {r['env']:16s} {r['runs']:4d} {r['steps']:10,d} {'-':>15s} {'-':>12s} "
                         f"{'-':>15s}  {why}")
            continue
        fast, slow = fast + r["fast"] * r["runs"], slow + r["hours"] * r["runs"]
        long_fast, long_slow = max(long_fast, r["fast"]), max(long_slow, r["hours"])
        where = (f"{rate.runs} run(s), {rate.intervals} intervals" if r["measured_on"] == r["env"]
                 else f"on {r['measured_on']} (this env not measured)")
        per_5k = f"{rate.train_fast * 5000:.0f}-{rate.train_s * 5000:.0f}"
        per_run = f"{r['fast']:.0f}-{r['hours']:.0f}"
        core_h = f"{r['fast'] * r['runs']:,.0f}-{r['hours'] * r['runs']:,.0f}"
        lines.append(f"  {r['algo']:10s} {r['env']:16s} {r['runs']:4d} {r['steps']:10,d} {per_5k:>15s} {per_run:>12s} "
                     f"{core_h:>15s}  {where}; {', '.join(sorted(rate.cpus))}")
    def wall(cores):            # hours on `cores`: the core-hours spread evenly, never less than the longest run
        return f"{max(fast / cores, long_fast):,.0f}-{max(slow / cores, long_slow):,.0f} h"
    lines.append(f"total: {fast:,.0f}-{slow:,.0f} core-hours; on {jobs} core(s) here at least {wall(jobs)}; on a "
                 f"Ray cluster (--backend ray) of 100 cores {wall(100)}, of 1,000 cores {wall(1000)} (no less than "
                 "the longest run)")
    if missing:
        lines.append("not in the total (no run of that algo measured at its sizes): " +
                     "; ".join(f"{algo} on {', '.join(envs)}" for algo, envs in missing.items()))
    return "\n".join(lines)
