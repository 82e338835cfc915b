"""`python -m ha3c_teach report ROOT_OR_RUNS... [--json] [--figures DIR]`: statistics over run folders.

Per algorithm and task (env):
  * the paper's "average highest return" (docs/decisions.md D18): for each seed the highest
    evaluation mean up to the step, then mean and standard deviation over seeds;
  * rliable's interquartile mean (IQM) and mean of the runs' scores, with stratified
    bootstrap confidence intervals (Agarwal et al., 2021, "Deep RL at the Edge of the
    Statistical Precipice");
  * the probability of improvement P(X > Y) between two algorithms, with its CI;
  * performance profiles (the fraction of runs scoring above each threshold tau);
  * with --normalise, the normalised score of a partially observed task (D39).
  * with --paper, the paper's number beside each group where its table has one; with --power,
    what each compared pair's seeds can detect.

The parts, one idea each: `statistics` (every interval and score; the notebooks import it rather
than computing intervals themselves, D30), `reading` (run folders into groups and scores),
`tables` (the printed table and the figures), `paper` (the paper's numbers beside them), `power`
(what a comparison over few seeds can detect); this module assembles them (`summarize`) and holds the command.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...results import load_runs
from .reading import average_highest_return, collect
from .statistics import (DEFAULT_REPS, difference_ci, interval_estimates, normalised_score, performance_profiles,
                         probability_of_improvement, t_interval)
from .paper import paper_row
from .power import what_seeds_detect
from .tables import format_table, write_figures


def summarize(runs: list[dict], step: int | None = None, score: str = "final", compare=None, reps: int = DEFAULT_REPS,
              level: float = 0.95, seed: int = 0, profile_taus: int = 41, normalise=None, paper: bool = False,
              power: bool = False) -> dict:
    """Everything `report` prints, as one JSON-able dict.  normalise: ((env, algorithm) of the memoryless
    run, (env, algorithm) of the full-state run): every other algorithm on the memoryless run's env gets
    its `normalised_score`.  paper: each group gets the paper's number where its table has one at the group's
    env, algorithm and step (`paper.paper_row`; else None).  power: each compared pair gets `detectable`
    (`power.what_seeds_detect`; with paper and score "best", the paper's own measure, also the seeds the
    paper's gap would need)."""
    if score not in ("final", "best"):
        raise ValueError(f"--score {score!r} must be final or best")
    groups = collect(runs, step)
    summary = {"score": score, "level": level, "reps": reps, "seed": seed,
               "score_definition": ("final: the evaluation mean at the last evaluation up to the step" if score == "final"
                                    else "best: the highest evaluation mean up to the step (D18)"),
               "groups": [], "probability_of_improvement": [], "profiles": {}}
    ests = interval_estimates({f"{e}|{a}": g[score] for (e, a), g in groups.items()}, reps=reps, level=level, seed=seed)
    rows = {key: paper_row(key[0], key[1], g["step"]) for key, g in groups.items()} if paper else {}   # read once
    for (env, algo), g in groups.items():
        if len(g[score]) < 2:                            # a bootstrap of one seed resamples it alone: no interval
            for e in ests[f"{env}|{algo}"].values():
                e.update(low=float("nan"), high=float("nan"))
        summary["groups"].append({"env": env, "algorithm": algo, "step": g["step"], "seeds": g["seeds"], "runs": g["dirs"],
                                  "excluded_short_runs": g["excluded"], "reach": g["reach"],
                                  "average_highest_return": average_highest_return(g["best"]),
                                  "final_return": {"mean": float(g["final"].mean()), "std": float(g["final"].std())},
                                  "mean_t": t_interval(g[score], level),
                                  **ests[f"{env}|{algo}"],
                                  **({"paper": rows[(env, algo)]} if paper else {})})
    envs = sorted({e for e, _ in groups})
    for env in envs:
        algos = sorted(a for e, a in groups if e == env)
        pairs = _pairs(algos, compare)
        for x, y in pairs:
            p = probability_of_improvement(groups[(env, x)][score], groups[(env, y)][score], reps, level, seed)
            if min(len(groups[(env, x)][score]), len(groups[(env, y)][score])) < 2:
                p = {**p, "low": float("nan"), "high": float("nan")}   # one seed resampled alone: no interval
            diff = dict(zip(("point", "low", "high"), difference_ci(groups[(env, x)][score], groups[(env, y)][score], level)))
            entry = {"env": env, "x": x, "y": y, **p, "welch_difference": diff}
            if power:
                px, py = rows.get((env, x)), rows.get((env, y))         # None without --paper
                gap = px["mean"] - py["mean"] if score == "best" and px and py else None   # the paper's own score
                entry["detectable"] = what_seeds_detect(groups[(env, x)][score], groups[(env, y)][score],
                                                        round(1 - level, 12), paper_gap=gap)
            summary["probability_of_improvement"].append(entry)
        summary["profiles"][env] = performance_profiles(
            {a: groups[(env, a)][score] for a in algos},
            taus=np.linspace(min(groups[(env, a)][score].min() for a in algos),
                             max(groups[(env, a)][score].max() for a in algos), profile_taus),
            reps=reps, level=level, seed=seed)
    summary["normalised_scores"] = normalised_scores(groups, normalise, score, level) if normalise else []
    return summary


def normalised_scores(groups: dict, normalise, score: str = "final", level: float = 0.95) -> list[dict]:
    """`normalised_score` of every algorithm on the memoryless run's env, against the two reference runs;
    groups is `collect`'s result."""
    memoryless, full = (tuple(x) for x in normalise)
    for key in (memoryless, full):
        if key not in groups:
            raise ValueError(f"--normalise: no runs of {key[1]} on {key[0]}; the runs are "
                             + ", ".join(f"{e}/{a}" for e, a in sorted(groups)))
    return [{"env": env, "algorithm": algo, "memoryless": "/".join(memoryless), "full": "/".join(full),
             **normalised_score(g[score], groups[memoryless][score], groups[full][score], level)}
            for (env, algo), g in groups.items() if env == memoryless[0] and (env, algo) != memoryless]


def _pairs(algos: list[str], compare) -> list[tuple[str, str]]:
    if compare:
        return [(x, y) for x, y in compare if x in algos and y in algos]
    if len(algos) > 5:
        return []
    return [(x, y) for i, x in enumerate(algos) for y in algos[i + 1:]]


# -------------------------------------------------------------- the command
def add_parser(sub) -> None:
    """The `report` command's options."""
    import argparse
    r = sub.add_parser("report", help="statistics over run folders: average highest return, rliable IQM / mean with "
                                      "bootstrap CIs, probability of improvement, performance profiles")
    r.add_argument("runs", type=Path, nargs="+", help="sweep roots, run folders, or folders holding them")
    r.add_argument("--step", type=int, default=None, help="score every run at this env step (default: per env, the "
                   "latest that each algorithm's runs reached, at least half of them; shorter runs are left out, with a note)")
    r.add_argument("--score", choices=("final", "best"), default="final",
                   help="the per-run score for IQM, mean, P(X > Y) and profiles: final (default: the last evaluation up "
                        "to the step) or best (the highest evaluation up to it)")
    r.add_argument("--compare", action="append", default=[], metavar="X,Y",
                   help="a pair for P(X > Y) (repeatable; default: every pair, where an env has at most 5 algorithms)")
    r.add_argument("--normalise", default=None, metavar="ENV/ALGO,ENV/ALGO",
                   help="the memoryless and the full-state run, e.g. Pendulum-v1-P/no_aug,Pendulum-v1/no_aug: every "
                        "other algorithm on the first env gets the normalised score 100 (x - memoryless) / (full - "
                        "memoryless) with a Fieller interval")
    r.add_argument("--reps", type=int, default=DEFAULT_REPS, help=f"bootstrap resamples (default {DEFAULT_REPS})")
    r.add_argument("--level", type=float, default=0.95, help="confidence level (default 0.95)")
    r.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (default 0)")
    r.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    r.add_argument("--figures", type=Path, default=Path("report"), metavar="DIR",
                   help="folder for the figures (default ./report)")
    r.add_argument("--no-figures", action="store_true", help="write no figures")
    r.add_argument("--paper", action="store_true", help="the paper's number beside each group, where its table has "
                   "one at the group's env, algorithm and step (Table 1: 300K or 3M steps)")
    r.add_argument("--power", action="store_true", help="for each compared pair, the smallest difference its seeds "
                   "detect (Welch's test at the report's level, 80%% power, the groups' own spreads) and, with "
                   "--paper, the seeds per agent the paper's gap would need")
    r.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")


def cmd_report(args) -> int:
    """`report`: the table (or JSON) and, with --figures, the figures."""
    if args.reps < 1:
        raise ValueError(f"--reps {args.reps} must be >= 1")
    if not 0 < args.level < 1:
        raise ValueError(f"--level {args.level} must lie in (0, 1)")
    if args.step is not None and args.step < 0:
        raise ValueError(f"--step {args.step} must be >= 0: an env step (0: the untrained policy's evaluation)")
    compare = []
    for item in args.compare:
        parts = [p.strip() for p in item.split(",")]
        if len(parts) != 2 or not all(parts) or parts[0] == parts[1]:
            raise ValueError(f"--compare {item}: give two different algorithms as X,Y (labels as the table prints them)")
        compare.append(tuple(parts))
    normalise = None
    if args.normalise:
        parts = [p.strip().rsplit("/", 1) for p in args.normalise.split(",")]
        if len(parts) != 2 or not all(len(p) == 2 and all(p) for p in parts) or parts[0] == parts[1]:
            raise ValueError(f"--normalise {args.normalise}: give the memoryless and the full-state run, two different "
                             "ones, as ENV/ALGO,ENV/ALGO, e.g. Pendulum-v1-P/no_aug,Pendulum-v1/no_aug")
        normalise = [tuple(p) for p in parts]
    if not args.no_figures and args.figures.exists() and not args.figures.is_dir():
        raise ValueError(f"--figures {args.figures} is a file; give a folder for the figures (or --no-figures)")
    runs = load_runs(args.runs)
    labels = {a for _, a in collect(runs, args.step)}
    missing = sorted({a for pair in compare for a in pair} - labels)
    if missing:
        raise ValueError(f"--compare: no runs labelled {missing[0]!r}; the labels are {', '.join(sorted(labels))}")
    summary = summarize(runs, step=args.step, score=args.score, compare=compare, reps=args.reps, level=args.level,
                        seed=args.seed, normalise=normalise, paper=args.paper, power=args.power)
    if not args.no_figures:
        summary["figures"] = write_figures(summary, args.figures)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(format_table(summary))
        if summary.get("figures"):
            print("figures: " + ", ".join(summary["figures"]))
    return 0
