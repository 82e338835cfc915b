"""What a sweep would cost, read off the wall times of runs already made (`sweep --cost-from ROOT`).

A run's time goes into its warm-up (random actions, no updates) and its training.  Each run folder's
evaluations.csv holds the wall time at every evaluation (cumulative over resumes), so each interval
between two evaluations gives seconds per environment step, of the warm-up where no update was made
in it and of training where one was.  Runs on a shared machine are slowed, some intervals several
times over, by other work (and a run paused with SIGSTOP keeps its clock running), so a (preset, env,
settings) gets two rates over its runs' intervals: the fastest, what the CPU gives a run when nothing
else is running beside the sweep, and the median, what these runs got.  The estimate is the range.

Settings are the config values an update's and an evaluation's cost follow (`SIZES` for a preset:
batch, widths, history, evaluations; `PEER_SIZES` for an `sb3:` peer), so a 25K-step run at batch 256
never prices a run at batch 512.  A run of the sweep whose env was not measured takes the rate of its
algo at its settings on another env, and says so (an update's cost follows the env only through the
networks' first layers); one never measured at its settings is left out of the totals, and named.

    core-hours of a run = (warm-up steps x warm-up rate + training steps x training rate) / 3600

with the warm-up of the run's own config (start_steps, a peer's learning_starts) and one core per run
(each run of a sweep trains on one torch thread).  A machine of J cores needs at least core-hours / J
hours, a Ray cluster of C cores core-hours / C, and neither less than the longest run.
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
PEER_SIZES = ("batch_size", "train_freq", "gradient_steps", "policy_kwargs")    # with eval_freq, eval_episodes


@dataclass
class Rate:
    """Seconds per environment step of one (algo, env, settings), from `runs` run folders."""
    warmup_s: float | None                      # per step of the warm-up, median (None: no interval measured)
    train_fast: float | None                    # per step of training, the fastest interval
    train_s: float | None                       # per step of training, the median interval
    intervals: int = 0                          # training intervals measured
    runs: int = 0
    cpus: set = field(default_factory=set)


def _intervals(csv_path: Path) -> list[tuple[int, float, bool]]:
    """(steps, seconds, trained) of each interval between two evaluations of one run."""
    with open(csv_path, newline="") as fh:
        rows = [(int(float(r["step"])), float(r["wall_s"]), int(float(r["training_steps"])))
                for r in csv.DictReader(fh) if r.get("wall_s") not in (None, "")]
    return [(s1 - s0, w1 - w0, n1 > n0) for (s0, w0, n0), (s1, w1, n1) in zip(rows, rows[1:]) if s1 > s0 and w1 >= w0]


def _key(values: dict, names) -> tuple:
    return tuple(json.dumps(values.get(k), sort_keys=True) for k in names)


def measured_settings(info: dict) -> tuple:
    """The settings key of a finished or running run, from its run.json (a field an older run did not record:
    its default)."""
    config = info.get("config") if isinstance(info.get("config"), dict) else {}
    if "peer" in info:                          # an sb3: peer: its hyper-parameters and its loop's evaluations
        return ("peer",) + _key({**(info.get("hyperparameters") or {}), **config},
                                PEER_SIZES + ("eval_freq", "eval_episodes"))
    from ...config import Config
    default = Config().to_dict()
    return ("preset",) + _key({k: config[k] if config.get(k) is not None else default[k] for k in SIZES}, SIZES)


def planned(spec) -> tuple[tuple | None, int | None]:
    """(settings key, warm-up steps) of a sweep's run as it will train; (None, None) where they cannot be known
    here (a peer whose library is not installed)."""
    from ...config import PRESETS, make_config
    if spec.algo in PRESETS:
        cfg = make_config(spec.algo, env_id=spec.env, small=spec.small, **spec.overrides)
        return measured_settings({"config": cfg.to_dict()}), cfg.start_steps
    from .. import peers
    try:
        hp = peers.hyperparameters(spec.algo, spec.small, spec.overrides, env_id=spec.env)
    except (RuntimeError, KeyError):
        return None, None
    info = {"peer": True, "hyperparameters": hp, "config": peers.loop_settings(spec.small, spec.overrides)}
    return measured_settings(info), int(hp.get("learning_starts") or 0)


def _run_algo(folder: Path, info: dict) -> str | None:
    """The algo a run folder was made by: its sweep_run.json's, else run.json's preset."""
    try:
        return json.loads((folder / "sweep_run.json").read_text())["algo"]
    except (OSError, ValueError, KeyError, TypeError):
        return info.get("preset")


def measured_rates(roots) -> dict[tuple, Rate]:
    """{(algo, env, settings): Rate} over every run folder (a run.json beside an evaluations.csv) under `roots`;
    a folder whose files cannot be read is passed over."""
    found: dict[tuple, list] = {}
    for root in map(Path, roots):
        if not root.is_dir():
            raise SweepError(f"--cost-from {root}: no such folder")
        for run_json in sorted(root.rglob("run.json")):
            folder = run_json.parent
            try:
                info = json.loads(run_json.read_text())
                pieces = _intervals(folder / "evaluations.csv")
                key = (_run_algo(folder, info), info.get("env_id"), measured_settings(info))
                cpus = {(s.get("cpu") if isinstance(s, dict) else None) or "CPU not recorded"
                        for s in info.get("segments") or [{}]}
            except (OSError, ValueError, KeyError, TypeError, AttributeError):
                continue                                  # not a run folder, or one cut off: nothing to read
            if key[0] and key[1] and pieces:
                found.setdefault(key, []).append((cpus, pieces))
    rates = {}
    for key, runs in found.items():
        pieces = [p for _, ps in runs for p in ps]
        warm = [sec / steps for steps, sec, trained in pieces if not trained]
        train = [sec / steps for steps, sec, trained in pieces if trained]
        rates[key] = Rate(statistics.median(warm) if warm else None, min(train) if train else None,
                          statistics.median(train) if train else None, len(train), len(runs),
                          set().union(*(c for c, _ in runs)))
    if not rates:
        raise SweepError(f"--cost-from {', '.join(map(str, roots))}: no run folder with evaluations and wall times")
    return rates


def _trained(rates: dict) -> dict:
    """The rates that can price a run: those with a training interval (a run still in its warm-up prices nothing)."""
    return {k: r for k, r in rates.items() if r.train_s is not None}


def _lookup(trained: dict, algo: str, env: str, settings) -> tuple[str | None, Rate | None]:
    """(the env measured, its rate) for a run of algo on env at settings: env's own, else another env's."""
    measured_on = env if (algo, env, settings) in trained else next(
        (e for a, e, z in trained if (a, z) == (algo, settings)), None)
    return measured_on, trained.get((algo, measured_on, settings))


def _hours(rate: Rate, warm: int, train: int) -> tuple[float, float]:
    """(fastest, median) hours of `warm` warm-up steps and `train` training steps at `rate`."""
    warm_s = rate.warmup_s if rate.warmup_s is not None else rate.train_s
    return tuple((warm * warm_s + train * per_step) / 3600 for per_step in (rate.train_fast, rate.train_s))


def _wall(fast: float, slow: float, long_fast: float, long_slow: float, cores: int) -> str:
    """Hours on `cores` as a range: the core-hours spread evenly, never less than the longest run."""
    return f"{_h(max(fast / cores, long_fast))}-{_h(max(slow / cores, long_slow))} h"


def time_left(specs, root: Path, jobs: int) -> str | None:
    """One line for a sweep that goes on: the hours its runs not done still need, priced from ROOT's own runs
    (a run resumed from its steps done); None where ROOT holds nothing to price from."""
    from ...envs import resolve_env_id
    try:
        rates = _trained(measured_rates([root]))
    except SweepError:
        return None
    fast = slow = long_fast = long_slow = 0.0
    unpriced = 0
    for s in specs:
        try:
            info = json.loads((Path(root) / s.folder / "run.json").read_text())
            done = int(info.get("steps_done") or 0)
        except (OSError, ValueError, TypeError, AttributeError):
            info, done = {}, 0                     # not started, or its run.json unreadable: all of it is left
        if isinstance(info, dict) and info.get("finished"):
            continue
        settings, warm = planned(s)
        _, rate = _lookup(rates, s.algo, resolve_env_id(s.env), settings)
        if rate is None:
            unpriced += 1
            continue
        left_warm = max(0, min(warm, s.steps) - done)
        f, m = _hours(rate, left_warm, max(0, s.steps - max(done, min(warm, s.steps))))
        fast, slow, long_fast, long_slow = fast + f, slow + m, max(long_fast, f), max(long_slow, m)
    if slow == 0:
        return None
    tail = f"; {unpriced} run(s) not priced" if unpriced else ""
    return (f"time left, from the wall times of this root's runs (sweep/cost.py): {_h(fast)}-{_h(slow)} core-hours, "
            f"at least {_wall(fast, slow, long_fast, long_slow, jobs)} at {jobs} at a time{tail}")


def estimate(specs, rates: dict) -> list[dict]:
    """One row per (algo, env, settings) of the sweep's runs: runs, steps, the rate used and where it was measured,
    and hours per run at the fastest and the median rate (`fast`, `hours`; None where the algo was never
    trained at those settings)."""
    from ...envs import resolve_env_id
    trained = _trained(rates)
    groups: dict[tuple, list] = {}
    for s in specs:
        groups.setdefault((s.algo, resolve_env_id(s.env), *planned(s)), []).append(s)
    rows = []
    for (algo, env, settings, warmup), runs in groups.items():
        measured_on, rate = _lookup(trained, algo, env, settings)
        row = {"algo": algo, "env": env, "runs": len(runs), "steps": runs[0].steps, "measured_on": measured_on,
               "rate": rate, "fast": None, "hours": None,
               "why": None if rate else ("its settings unknown here (the peer's library is not installed)"
                                         if settings is None else "measured only with other settings (batch, widths, "
                                         "evaluations)" if any(a == algo for a, _, _ in trained) else "not measured")}
        if rate is not None:
            warm = min(warmup, runs[0].steps)
            row["fast"], row["hours"] = _hours(rate, warm, runs[0].steps - warm)
        rows.append(row)
    return rows


def _h(x: float) -> str:
    """Hours as the table prints them: whole hours from 10 on, two significant digits below."""
    return f"{x:,.0f}" if x >= 10 else f"{x:.2g}"


def format_estimate(name: str, rows: list[dict], roots, jobs: int) -> str:
    """The estimate as the command prints it: a line per (algo, env, settings), then the totals, each as the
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
            lines.append(f"  {r['algo']:10s} {r['env']:16s} {r['runs']:4d} {r['steps']:10,d} {'-':>15s} {'-':>12s} "
                         f"{'-':>15s}  {r['why']}")
            continue
        fast, slow = fast + r["fast"] * r["runs"], slow + r["hours"] * r["runs"]
        long_fast, long_slow = max(long_fast, r["fast"]), max(long_slow, r["hours"])
        where = (f"{rate.runs} run(s), {rate.intervals} intervals" if r["measured_on"] == r["env"]
                 else f"on {r['measured_on']} (this env not measured)")
        per_5k = f"{rate.train_fast * 5000:.0f}-{rate.train_s * 5000:.0f}"
        lines.append(f"  {r['algo']:10s} {r['env']:16s} {r['runs']:4d} {r['steps']:10,d} {per_5k:>15s} "
                     f"{_h(r['fast']) + '-' + _h(r['hours']):>12s} "
                     f"{_h(r['fast'] * r['runs']) + '-' + _h(r['hours'] * r['runs']):>15s}  "
                     f"{where}; {', '.join(sorted(rate.cpus))}")
    if slow == 0:
        lines.append("total: nothing priced (no run of the sweep's algos trained at their settings under "
                     f"{', '.join(map(str, roots))})")
    else:
        def wall(cores):
            return _wall(fast, slow, long_fast, long_slow, cores)
        lines.append(f"total: {_h(fast)}-{_h(slow)} core-hours; on {jobs} core(s) here at least {wall(jobs)}; on a "
                     f"Ray cluster (--backend ray) of 100 cores {wall(100)}, of 1,000 cores {wall(1000)} (no less "
                     "than the longest run)")
    if missing:
        lines.append("not in the total (no run of that algo trained at its settings): " +
                     "; ".join(f"{algo} on {', '.join(envs)}" for algo, envs in missing.items()))
    return "\n".join(lines)
