"""A sweep's root folder: what each run folder was started for, whether it may be resumed, and the
index (index.csv, index.json) of every run planned there (docs/decisions.md D28)."""
from __future__ import annotations

import csv
import io
import json
import threading
import time
from pathlib import Path

from ... import results
from ...config import make_config
from .grid import RunSpec, SweepError

INDEX_COLUMNS = ["run", "algo", "env", "seed", "steps", "set", "status", "action", "attempts", "exit_code",
                 "message", "log", "host", "pid", "backend", "wall_s", "final_return", "best_return", "updated"]


def resolved_settings(spec: RunSpec) -> dict:
    """The values a run will use (config for presets, hyper-parameters for peers)."""
    from .. import peers
    if spec.algo in peers.PEERS:
        return {"hyperparameters": peers.hyperparameters(spec.algo, spec.small, spec.overrides, env_id=spec.env)}
    return {"config": make_config(spec.algo, env_id=spec.env, small=spec.small, **spec.overrides).to_dict()}


def _differences(saved: dict, planned: dict) -> list[str]:
    diffs = []
    for key in ("algo", "env", "seed", "steps", "small", "overrides"):
        if saved.get(key) != planned.get(key):
            diffs.append(f"{key} {planned.get(key)} here, {saved.get(key)} there")
    for part in ("config", "hyperparameters"):
        a, b = saved.get(part) or {}, planned.get(part) or {}
        diffs += [f"{k} {b[k]} here, {a[k]} there" for k in sorted(set(a) & set(b)) if a[k] != b[k]]
    return diffs


def folder_state(d: Path) -> str:
    """new (nothing there), done, resume (a state.pt to continue), restart (started, never saved a state)."""
    info = d / "run.json"
    if info.exists():
        try:
            if json.loads(info.read_text()).get("finished"):
                return "done"
        except (OSError, json.JSONDecodeError):
            pass
    if (d / "state.pt").exists():
        return "resume"
    return "restart" if info.exists() or (d / "evaluations.csv").exists() else "new"


def check_root(root: Path, specs: list[RunSpec], planned: dict) -> dict:
    """{folder: state} for the planned runs; refuses a ROOT whose folders hold other runs."""
    if root.exists() and not root.is_dir():
        raise SweepError(f"--out {root} is a file, not a folder; choose a folder for the sweep")
    states, clashes = {}, []
    for spec in specs:
        d = root / spec.folder
        saved_path = d / "sweep_run.json"
        state = folder_state(d)
        if saved_path.exists():
            try:
                saved = json.loads(saved_path.read_text())
            except (OSError, json.JSONDecodeError):
                saved = {}
            diffs = _differences(saved, planned[spec.folder])
            if diffs:
                clashes.append(f"{d} was run with other settings ({'; '.join(diffs[:3])})")
        elif state != "new":
            clashes.append(f"{d} holds a run that this sweep did not start (no sweep_run.json)")
        states[spec.folder] = state
    if clashes:
        more = f" (and {len(clashes) - 1} more)" if len(clashes) > 1 else ""
        raise SweepError(f"{root} holds runs of another grid: {clashes[0]}{more}; nothing was changed: use another "
                         "--out, or the settings those runs were started with")
    return states


def _scores(d: Path) -> tuple[float | None, float | None]:
    try:
        ev = results.read_run(d)["evaluations"]
        return ev["return_mean"][-1], max(ev["return_mean"])
    except (OSError, KeyError, ValueError, IndexError, json.JSONDecodeError):
        return None, None


# ---------------------------------------------------------------- the index
class Index:
    """ROOT/index.csv and ROOT/index.json: every run planned in ROOT (this grid and earlier
    ones), rewritten atomically at each change of status."""

    def __init__(self, root: Path, backend: str):
        self.root, self.backend, self.lock = root, backend, threading.Lock()
        self.rows: dict[str, dict] = {}
        path = root / "index.json"
        if path.exists():
            try:
                self.rows = {r["run"]: r for r in json.loads(path.read_text())["runs"]}
            except (OSError, json.JSONDecodeError, KeyError, TypeError):
                self.rows = {}

    def plan(self, spec: RunSpec, state: str) -> None:
        """Record a run of the plan with the state it is found in (done, resume, restart, new)."""
        row = self.rows.get(spec.folder, {})
        status = {"done": "done", "resume": "interrupted", "restart": "interrupted"}.get(state, "pending")
        if row.get("status") == "failed" and state != "done":
            status = "failed"
        row.update(run=spec.folder, algo=spec.algo, env=spec.env, seed=spec.seed, steps=spec.steps,
                   set=json.dumps(dict(spec.swept), sort_keys=True), status=status, backend=self.backend,
                   log=str((self.root / spec.folder / "train.log").resolve()))
        row.setdefault("attempts", 0)
        if state == "done":
            row["final_return"], row["best_return"] = _scores(self.root / spec.folder)
        self.rows[spec.folder] = row

    def update(self, folder: str, **values) -> None:
        """Change a run's row and write the index (thread-safe)."""
        with self.lock:
            self.rows[folder].update(values, updated=time.strftime("%Y-%m-%dT%H:%M:%S"))
            self.write()

    def write(self) -> None:
        """Write index.csv and index.json atomically."""
        rows = [self.rows[k] for k in sorted(self.rows)]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=INDEX_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in INDEX_COLUMNS})
        results.atomic_write_text(self.root / "index.csv", buf.getvalue())
        results.atomic_write_text(self.root / "index.json", json.dumps({"runs": rows}, indent=1, sort_keys=True) + "\n")


