"""The lab: tooling that works over many runs, built on the algorithm above it.

    cli           the `python -m ha3c_teach` commands: parse, then hand over
    train         `train`'s one path: its options into run requests, checked once, then run
    multiseed     many seeds in one process, one stacked update
    peers, zoo    the Stable-Baselines3 agents under the same protocol, with rl-baselines3-zoo's values
    sweep/        grids of runs: the spec and grid (grid), the root's index (index), a process pool or
                  Ray (backends); the command in sweep/__init__
    report/       statistics over runs: every interval and score (statistics), run folders into scores
                  (reading), the table and figures (tables), the paper's numbers (paper), what few seeds
                  can detect (power)
    plots         learning curves against the paper's numbers
    final_policy  what a run's saved policy does beyond its return
    bench/        update rates (bench/__init__), seeds stacked (seeds), runs side by side
                  (side_by_side), the paper's H.6 running time (running_time)

It imports the algorithm (the modules at the top of ``ha3c_teach``); the algorithm never
imports it.  The flat names of earlier releases (``lab.sweep_grid``, ``lab.bench_threads``, ...)
still work in `from ha3c_teach.lab import NAME`, giving the modules that now hold them.
"""
import importlib

# Earlier releases' flat module names, and where each module lives now.
_MOVED = {"sweep_grid": "sweep.grid", "sweep_index": "sweep.index", "sweep_backends": "sweep.backends",
          "bench_seeds": "bench.seeds", "bench_threads": "bench.side_by_side", "running_time": "bench.running_time",
          "power": "report.power"}


def __getattr__(name: str):
    """`from ha3c_teach.lab import bench_threads` (an earlier release's name) gives the module that holds it now."""
    if name in _MOVED:
        return importlib.import_module(f"{__name__}.{_MOVED[name]}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
