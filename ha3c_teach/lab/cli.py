"""Command line: ``python -m ha3c_teach train|plot ...``.  Thin: parse, then call the modules."""
from __future__ import annotations

import argparse
import sys
from dataclasses import MISSING, fields
from pathlib import Path

from .. import threads
from ..config import PRESETS, Config
from .train import DEFAULTS


def _out_path(text: str):
    """--out's value: a Path, or "" kept as such for cmd_train to refuse in one line (Path("") is the current folder)."""
    return Path(text) if text.strip() else ""


def _add_config_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("hyper-parameters (defaults: the preset's values; HA3C's are the paper's Table 5)")
    for f in fields(Config):
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not MISSING else None
        help_ = f"{f.metadata.get('help', '')} (HA3C default: {default})"
        if f.type in (bool, "bool"):
            g.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_)
        else:
            typ = {"int": int, "float": float, "str": str}.get(f.type if isinstance(f.type, str) else f.type.__name__)
            g.add_argument(flag, dest=f.name, type=typ, default=None, help=help_)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `python -m ha3c_teach` and its commands."""
    p = argparse.ArgumentParser(prog="python -m ha3c_teach", description="HA3C, taught and reimplemented.")
    p.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train an agent on a Gymnasium env and write a run folder")
    t.add_argument("--algo", default=None, help=f"preset: {', '.join(PRESETS)} (default {DEFAULTS['algo']}); or a peer run "
                   "from Stable-Baselines3 (extra sb3): sb3:sac, sb3:td3, sb3:tqc, sb3:crossq")
    t.add_argument("--env", default=None, help=f"Gymnasium env id with bounded Box actions (default {DEFAULTS['env']}): MuJoCo "
                   "(Hopper-v5, ...), Box2D (BipedalWalkerHardcore-v3, extra box2d), DeepMind Control "
                   "(dm_control/walker-run-v0 or dmc:walker-run, extra dmc); a suffix -P (positions only) or -V "
                   "(velocities only) hides part of the state, e.g. Pendulum-v1-P, Walker2d-v4-V (docs/suites.md)")
    t.add_argument("--steps", type=int, default=None, help=f"total environment steps of the run (default {DEFAULTS['steps']}); "
                   "with --resume, a larger total extends the run")
    t.add_argument("--seed", type=int, default=None, help=f"(default {DEFAULTS['seed']})")
    t.add_argument("--seeds", default=None, metavar="LIST",
                   help="several independent seeds in this one process, e.g. 0-4 or 0,3,7: one folder per seed, "
                        "OUT/seed<s>, and one stacked update for all seeds at a time (multiseed.py); continue them "
                        "with --resume OUT")
    t.add_argument("--no-stack", action="store_true",
                   help="with --seeds: update the seeds one after the other instead of stacked (the same results "
                        "up to float rounding; for timing comparisons)")
    t.add_argument("--resume", type=Path, default=None, metavar="DIR", help="continue the run saved in DIR")
    t.add_argument("--save-every", type=int, default=10_000,
                   help="env steps between resumable states (DIR/state.pt; default 10000); a state is also saved on "
                        "Ctrl-C / SIGTERM")
    t.add_argument("--out", type=_out_path, default=None, help="run folder (evaluations.csv, run.json, model.pt)")
    t.add_argument("--device", default="auto", help="auto (the default: CUDA when present, else CPU), cpu, cuda, cuda:1, ...")
    t.add_argument("--small", action="store_true",
                   help="small budget for notebooks and tests (start steps 1000, batch 64, eval every 1000 "
                        "steps over 3 episodes); labelled 'small' in run.json, not the paper's budget")
    t.add_argument("--threads", type=int, default=None, help="torch CPU threads, kept to the run's end and on resume.  "
                   "By default a run shares the cores with the other runs of this package on the machine (at least 1 "
                   "thread each) and decides again every 2 s: a run alone takes every core, two started together on "
                   "2 cores take one each (measured: docs/speed.md); run.json records the threads, why and each "
                   "change (docs/decisions.md D41)")
    t.add_argument("--threads-override", action="store_true",
                   help="with --resume: continue a run started with --threads N on the other count that --threads "
                        "gives (without it, such a resume is refused)")
    t.add_argument("--save-states", type=int, default=5000,
                   help="visited states to subsample into visited_states.npz (default 5000; 0: none)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--tensorboard", type=Path, default=None, metavar="DIR", help="log losses, returns, update rate and "
                   "value-clip bounds per training step to DIR for TensorBoard (extra tensorboard)")
    t.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")
    _add_config_options(t)

    b = sub.add_parser("bench", help="measure update rates, FLOP use, replay memory and acting cost")
    b.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    b.add_argument("--repeats", type=int, default=10, help="timed repeats per measurement (default 10; min and median reported)")
    b.add_argument("--device", default="auto", help="auto (the default: CUDA when present, else CPU), cpu, cuda, ...")
    b.add_argument("--threads", type=int, default=None, help="torch CPU threads (by default as train: the cores shared with "
                   "the other runs of this package)")
    b.add_argument("--presets", default="ha3c,no_aug,td7,td3", help="comma-separated presets")
    b.add_argument("--amp", default="off", help="off (fp32, the default), or bf16 to time the bf16 autocast path")
    b.add_argument("--running-time", action="store_true",
                   help="instead: hours per 1M env steps for each preset in --presets and each installed "
                        "Stable-Baselines3 peer (paper H.6), from timed parts of the loop")
    b.add_argument("--seeds", type=int, default=None, metavar="S",
                   help="instead: update throughput of S seeds stacked in one process (train --seeds) against S "
                        "separate processes and against one process updating them in turn (bench/seeds.py)")
    b.add_argument("--side-by-side", type=int, default=None, metavar="N",
                   help="instead: updates per second of N processes at once against one alone, with torch's default "
                        "threads and with the package's (threads.py), at each preset's batch size and the small "
                        "budget's 64 (bench/side_by_side.py)")
    b.add_argument("--whole-runs", type=int, default=None, metavar="STEPS",
                   help="with --side-by-side N: instead, the wall time of whole default `train` runs of STEPS steps "
                        "(ha3c, InvertedPendulum-v4, --small): one alone, then 2..N started together, --repeats times; "
                        "prints the slowest against the run alone (bench/side_by_side.py)")
    b.add_argument("--env", default="HalfCheetah-v4", help="env of --running-time (default HalfCheetah-v4, the paper's)")
    b.add_argument("--out", type=Path, default=None, help="also write the result to this JSON file")
    b.add_argument("--baseline", default=None, metavar="GIT_REF",
                   help="also time the package as committed at GIT_REF (e.g. a tag or commit), interleaved with "
                        "this code in one process, and report the speed-up")
    b.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")

    i = sub.add_parser("info", help="parameter count of each network of a preset, sized for an env")
    i.add_argument("--algo", default="ha3c", help=f"preset: {', '.join(PRESETS)} (default ha3c)")
    i.add_argument("--env", default="Hopper-v4", help="Gymnasium env id (default Hopper-v4)")
    i.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    i.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")
    _add_config_options(i)

    pl = sub.add_parser("plot", help="plot learning curves of run folders against the paper's numbers")
    pl.add_argument("runs", type=Path, nargs="+", help="run folders or folders holding them")
    pl.add_argument("--out", type=Path, default=Path("learning_curves.png"),
                    help="the image file (default learning_curves.png; a folder: learning_curves.png in it)")
    pl.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")

    nb = sub.add_parser("notebooks", help="write the course's notebooks, their solutions and a README into a folder "
                        "(what an instructor hands out; then: jupyter lab DIR)")
    nb.add_argument("dir", help="the folder to write into (made if missing); run again, it updates the files no one "
                    "changed there and keeps the changed ones, with the new version beside each (NAME.new.ipynb)")
    nb.add_argument("--force", action="store_true", help="move the changed files into a dated backup-... folder in DIR "
                    "first, and write the new versions in their place")
    nb.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")

    from . import report

    from . import sweep
    sweep.add_parser(sub, _add_config_options)
    report.add_parser(sub)
    from ..course import classroom
    classroom.add_parser(sub)
    return p


def cmd_train(args) -> int:
    """`train`: one run, many seeds (`--seeds`), a peer (`sb3:...`) or a resume (train.py)."""
    from . import train
    return train.run(train.plan(args))


def cmd_bench(args) -> int:
    """`bench`: update rates and the other measurements (`--running-time`, `--seeds`, `--side-by-side`)."""
    from ..threads import ThreadPolicy
    from .train import set_threads
    set_threads(args.threads)
    if args.repeats < 1:
        raise ValueError(f"--repeats {args.repeats} must be >= 1")
    if args.out is not None and (args.out.is_dir() or not args.out.parent.is_dir()):
        raise ValueError(f"--out {args.out}: give a file in an existing folder for the JSON result")
    if args.side_by_side is not None:
        import json
        from .bench import side_by_side as bench_threads
        if args.whole_runs is not None:
            res = bench_threads.whole_runs(args.side_by_side, steps=args.whole_runs, repeats=args.repeats,
                                           progress=None if args.json else print)
            if args.out is not None:
                args.out.write_text(json.dumps(res, indent=1) + "\n")
            if args.json:
                print(json.dumps(res, indent=1))
            return 0
        res = bench_threads.run(tuple(args.presets.split(",")), n=args.side_by_side, seconds=max(2.0, args.repeats),
                                progress=None if args.json else print)
        _write_result(args.out, res)
        print(json.dumps(res, indent=1) if args.json else bench_threads.format_table(res))
        return 0
    with ThreadPolicy(args.threads, moves=False):    # as train, decided once: the timings see one count
        return _bench(args)


def _write_result(out: Path | None, res: dict) -> None:
    """bench --out: the result as JSON in that file (a folder is refused, before the bench runs, by cmd_bench)."""
    if out is not None:
        import json
        from ..results import atomic_write_text
        atomic_write_text(out, json.dumps(res, indent=1) + "\n")


def _bench(args) -> int:
    import json
    from . import bench
    if args.seeds is not None:
        from .bench import seeds as bench_seeds
        res = bench_seeds.run(tuple(args.presets.split(",")), seeds=args.seeds, batches=(256, 512),
                              seconds=max(2.0, 2.0 * args.repeats), device=args.device,
                              amp=args.amp, progress=None if args.json else print)
        _write_result(args.out, res)
        print(json.dumps(res, indent=1) if args.json else bench_seeds.format_table(res))
        return 0
    if args.running_time:
        from .bench import running_time
        presets = tuple(p for p in args.presets.split(",") if not p.startswith("sb3:"))
        peers = tuple(p for p in args.presets.split(",") if p.startswith("sb3:"))
        res = running_time.measure(presets, peers, env_id=args.env, repeats=args.repeats, device=args.device,
                                   progress=None if args.json else print)
        _write_result(args.out, res)
        print(json.dumps(res, indent=1) if args.json else running_time.format_table(res))
        return 0
    res = bench.run(repeats=args.repeats, device=args.device, presets=tuple(args.presets.split(",")), amp=args.amp,
                    baseline=args.baseline)
    _write_result(args.out, res)
    print(json.dumps(res, indent=1) if args.json else bench.format_table(res))
    return 0


def cmd_info(args) -> int:
    """`info`: the parameter count of each network of a preset."""
    import json
    from ..agent import parameter_counts
    from ..model_io import make_agent
    overrides = {f.name: getattr(args, f.name) for f in fields(Config)}
    agent = make_agent(args.env, args.algo, **overrides)
    counts = parameter_counts(agent)
    info = {"preset": args.algo, "env": args.env, "state_dim": agent.state_dim, "action_dim": agent.action_dim,
            "history": agent.cfg.history, "k": agent.cfg.k if agent.cfg.window > 1 else None, "N": agent.cfg.N,
            "parameters": counts}
    if args.json:
        print(json.dumps(info, indent=1))
    else:
        print(f"{args.algo} on {args.env} (state {agent.state_dim}, action {agent.action_dim}, history {agent.cfg.history}, "
              f"window {agent.cfg.window}):")
        for name, n in counts.items():
            print(f"  {name:26s} {n:>10,d}")
    return 0


def cmd_plot(args) -> int:
    """`plot`: learning curves of run folders against the paper's numbers."""
    from .plots import plot_runs_to_file
    print(f"wrote {plot_runs_to_file(args.runs, args.out)}")
    return 0


def cmd_notebooks(args) -> int:
    """`notebooks DIR`: write the course into a folder (shipped.write_course)."""
    from ..shipped import describe, write_course
    print("\n".join(describe(write_course(args.dir, force=args.force), args.dir)))
    return 0


def cmd_sweep(args) -> int:
    """`sweep`: a grid of runs (sweep/)."""
    from .sweep import cmd_sweep
    return cmd_sweep(args)


def cmd_report(args) -> int:
    """`report`: the statistics of run folders (report/)."""
    from .report import cmd_report
    return cmd_report(args)


def cmd_class(args) -> int:
    """`class`: the instructor's nbgrader course folder (course/classroom.py)."""
    from ..course.classroom import cmd_class
    return cmd_class(args)


def main(argv=None) -> int:
    """Run one command; bad input gives one line on stderr and exit code 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with threads.as_found():           # --threads is this command's, not the calling process's
            return {"train": cmd_train, "plot": cmd_plot, "bench": cmd_bench, "info": cmd_info,
                    "sweep": cmd_sweep, "report": cmd_report, "notebooks": cmd_notebooks,
                    "class": cmd_class}[args.command](args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileExistsError, FileNotFoundError, NotADirectoryError, RuntimeError) as e:
        if args.debug:
            raise
        print(f"error: {e}", file=sys.stderr)
        return 2
