"""Finished runs copied into a folder that ships (data/), with an index of their provenance.

    python -m ha3c_teach.lab.ship SRC DST

Every finished run folder under SRC (a sweep root, env/algo/seed<s>/, or a folder of run folders) is copied to
the same place under DST with what a reader needs: run.json (config, versions, commit and every segment of a
resumed run), evaluations.csv, visited_states.npz and sweep_run.json where present.  model.pt and state.pt, the
large files, stay behind: replay a policy before shipping (`lab.final_policy`).  A run not finished is named and
left out; one already shipped is copied again (its files are the source's, newer or not).  DST/RUNS.md lists the
shipped runs: preset, seed, steps, budget, commit, wall time, machine, the pieces the run was made in
(`segments.describe`) and the command.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from ..results import find_runs
from ..segments import describe

SHIPPED = ("run.json", "evaluations.csv", "visited_states.npz", "sweep_run.json")


def ship(src: Path, dst: Path, say=print) -> list[Path]:
    """Copy every finished run under src to dst (SHIPPED files only), write dst/RUNS.md; the folders written."""
    src, dst = Path(src), Path(dst)
    if not src.is_dir():
        raise FileNotFoundError(f"{src}: no such folder")
    if dst.resolve() == src.resolve() or src.resolve() in dst.resolve().parents:
        raise ValueError(f"{dst} is inside {src}: ship into a folder of its own")
    written = []
    for run in find_runs(src, warn=lambda m: say(f"warning: {m}")):
        folder = Path(run["dir"])
        rel = folder.relative_to(src)
        if not run["info"].get("finished"):
            say(f"skip {rel} (not finished: step {run['info'].get('steps_done')} of {run['info'].get('steps')})")
            continue
        out = dst / rel
        out.mkdir(parents=True, exist_ok=True)
        for name in SHIPPED:
            if (folder / name).exists():
                shutil.copy2(folder / name, out / name)
        written.append(out)
        say(f"shipped {rel}")
    write_index(dst)
    return written


def write_index(dst: Path) -> Path:
    """dst/RUNS.md: a row per run folder under dst, read from its run.json."""
    dst = Path(dst)
    rows = ["| run | preset | seed | steps | budget | commit | wall time | machine | pieces | command |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for p in sorted(dst.rglob("run.json")):
        i = json.loads(p.read_text())
        m = i.get("machine") or {}
        rows.append(f"| {p.parent.relative_to(dst)} | {i.get('preset')} | {i.get('seed')} | {i.get('steps')} | "
                    f"{i.get('budget')} | {str(i.get('git_commit'))[:10]} | {(i.get('wall_s') or 0) / 3600:.1f} h | "
                    f"{m.get('processor')}, {m.get('cpu_count')} cores, {i.get('device')}, {i.get('torch_threads')} "
                    f"thread(s) | {describe(i.get('segments') or [])} | `{i.get('command') or 'see data/README.md'}` |")
    index = dst / "RUNS.md"
    index.write_text(f"# Runs shipped in {dst}\n\nWritten by `python -m ha3c_teach.lab.ship` from each run.json.\n\n"
                     + "\n".join(rows) + "\n")
    return index


def main(argv=None) -> int:
    """The command line; bad input is one line, exit 2."""
    p = argparse.ArgumentParser(prog="python -m ha3c_teach.lab.ship", description=__doc__.split("\n\n")[0])
    p.add_argument("src", type=Path, help="a sweep root or a folder of run folders")
    p.add_argument("dst", type=Path, help="where the runs go (e.g. data/runs/NAME)")
    args = p.parse_args(argv)
    try:
        written = ship(args.src, args.dst)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{len(written)} run(s) shipped; index: {args.dst / 'RUNS.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
