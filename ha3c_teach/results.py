"""Run folders: what a training run writes, with its provenance, and how to read it back.

A run folder holds
  run.json          config, preset, env id and version, seed, budget, package
                    versions, git commit, device, threads, wall time;
  evaluations.csv   one row per evaluation (step, return_mean, return_std, ...);
  model.pt          the final networks (a dict of tensors; load with weights_only=True);
  visited_states.npz  a subsample of the states reached and their rewards (for UMAP).
"""
from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path

EVAL_COLUMNS = ["step", "return_mean", "return_std", "return_min", "return_max", "best_return_mean",
                "training_steps", "wall_s"]
# The optional suites' packages are None where they are not installed.
PACKAGES = ("torch", "gymnasium", "mujoco", "numpy", "ha3c_teach", "box2d", "dm_control", "shimmy")


def package_versions() -> dict:
    """Python's and the main packages' versions (None where not installed), for run.json."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit() -> str | None:
    """The commit of the package's source tree, with '+dirty' when it has local changes."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return commit.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def machine() -> dict:
    """Platform, processor and core count, for run.json."""
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count()}


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temporary file in the same folder, fsync, then rename: a reader (or a
    resume) sees either the previous file or the new one, never half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    """`atomic_write_bytes` for text."""
    atomic_write_bytes(path, text.encode())


def write_run_json(run_dir: Path, info: dict) -> None:
    """Write run.json atomically, keys sorted."""
    atomic_write_text(Path(run_dir) / "run.json", json.dumps(info, indent=2, sort_keys=True) + "\n")


def write_evaluations(run_dir: Path, rows: list[dict]) -> None:
    """Write evaluations.csv atomically (the columns EVAL_COLUMNS)."""
    lines = [",".join(EVAL_COLUMNS)]
    for row in rows:
        lines.append(",".join(_fmt(row.get(c)) for c in EVAL_COLUMNS))
    atomic_write_text(Path(run_dir) / "evaluations.csv", "\n".join(lines) + "\n")


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def read_run(run_dir: str | Path) -> dict:
    """Returns {'info': run.json as a dict, 'evaluations': {column: list of floats}}."""
    run_dir = Path(run_dir)
    info = json.loads((run_dir / "run.json").read_text())
    with open(run_dir / "evaluations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    cols = {c: [float(r[c]) if r[c] != "" else float("nan") for r in rows] for c in (rows[0].keys() if rows else EVAL_COLUMNS)}
    return {"info": info, "evaluations": cols, "dir": str(run_dir)}


def find_runs(root: str | Path, warn=None) -> list[dict]:
    """Every run folder (one holding run.json and evaluations.csv) under root, sorted.  A folder
    whose files cannot be read (a run cut off while writing, a hand edit) is left out with one
    line through `warn` (default: a warning on stderr) naming the file, so the others still count."""
    runs = []
    for p in sorted(Path(root).rglob("run.json")):
        if not (p.parent / "evaluations.csv").exists():
            continue
        try:
            runs.append(read_run(p.parent))
        except (OSError, ValueError, KeyError, UnicodeDecodeError) as e:    # JSONDecodeError is a ValueError
            msg = f"skipped {p.parent}: {type(e).__name__}: {e} (the other runs are read)"
            (warn or (lambda m: print(f"warning: {m}", file=sys.stderr)))(msg)
    return runs


def load_runs(paths) -> list[dict]:
    """Every run folder under each of `paths` (`find_runs`); FileNotFoundError when there is none."""
    runs = [r for p in paths for r in find_runs(p)]
    if not runs:
        raise FileNotFoundError(f"no run folders (run.json + evaluations.csv) under {', '.join(map(str, paths))}")
    return runs
