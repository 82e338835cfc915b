"""How a sweep's runs are executed: one `train` process per run, by a local process pool or as
Ray tasks (docs/decisions.md D28)."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from ... import results
from .grid import RunSpec, _field_types
from .index import _scores, folder_state

try:                                             # flock: POSIX; Windows has msvcrt's byte locks instead
    import fcntl
except ImportError:
    fcntl = None
try:
    import msvcrt
except ImportError:
    msvcrt = None

# Files of a run that never saved a state: removed before it starts again (never a finished run's).
PARTIAL_FILES = ("run.json", "evaluations.csv", "model.pt", "model.zip", "visited_states.npz")
# The small files a Ray task sends back, for a driver that does not share the workers' filesystem.
RETURNED_FILES = ("sweep_run.json", "run.json", "evaluations.csv", "train.log")


# ------------------------------------------------------------ one run
def train_command(spec: RunSpec, out: Path, resume: bool, opts: dict) -> list[str]:
    """The `train` command line of one run of a sweep (a start or a resume)."""
    cmd = [sys.executable, "-m", "ha3c_teach", "train"]
    common = ["--steps", str(spec.steps), "--no-progress", "--threads", "1", "--device", opts["device"],
              "--save-every", str(opts["save_every"]), "--save-states", str(opts["save_states"])]
    if opts.get("tensorboard"):
        common += ["--tensorboard", str(out / "tensorboard")]
    if resume:
        return cmd + ["--resume", str(out)] + common
    cmd += ["--algo", spec.algo, "--env", spec.env, "--seed", str(spec.seed), "--out", str(out)] + common
    if spec.small:
        cmd.append("--small")
    types = _field_types()
    for k, v in sorted(spec.overrides.items()):
        flag = "--" + k.replace("_", "-")
        if types[k] == "bool":
            cmd.append(flag if v else "--no-" + k.replace("_", "-"))
        else:
            cmd += [flag, repr(v) if isinstance(v, float) else str(v)]
    return cmd


def _error_line(log: Path) -> str:
    try:
        with open(log, "rb") as fh:
            fh.seek(max(0, log.stat().st_size - 20_000))
            tail = fh.read().decode(errors="replace").splitlines()
    except OSError:
        return ""
    errors = [ln for ln in tail if ln.startswith("error:") or "Error" in ln.split(":")[0]]
    return (errors[-1] if errors else (tail[-1] if tail else "")).strip()[:300]


_UNLOCKED_SAID = []


def try_lock(fh) -> bool:
    """Take an exclusive lock on the open file `fh` without waiting; False when another process
    holds it.  flock where there is one (a train process started with the file open inherits the
    lock); msvcrt's lock on its first byte on Windows (held by this process, not its children);
    with neither, no lock at all, said once in one line."""
    if fcntl is not None:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True
    if msvcrt is not None:
        try:
            fh.seek(0)
            msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    if not _UNLOCKED_SAID:
        _UNLOCKED_SAID.append(True)
        print("sweep: no file locks on this system (neither fcntl nor msvcrt); two sweeps on one folder are not "
              "kept apart", file=sys.stderr)
    return True


def execute_run(task: dict, on_start=None) -> dict:
    """Run (or resume, or skip) one sweep run in task['dir']; the same function serves the
    local pool (in a thread) and Ray (as a remote task).  Holds an exclusive lock on the
    folder for as long as its train process lives (the process inherits it), so two sweeps
    never train one folder at once, even when a killed driver left its workers running."""
    from .. import peers
    d = Path(task["dir"])
    d.mkdir(parents=True, exist_ok=True)
    log = d / "train.log"
    result = {"folder": task["folder"], "host": socket.gethostname(), "log": str(log), "exit_code": None,
              "message": "", "wall_s": 0.0}
    lock = open(d / ".lock", "a")
    try:
        if not try_lock(lock):
            return {**result, "status": "busy", "action": "skipped",
                    "message": "another process is training this folder (an earlier sweep's worker?)"}
        state = folder_state(d)
        if state == "done":
            return {**result, "status": "done", "action": "skipped"}
        spec = RunSpec(**{**task["spec"], "swept": tuple(map(tuple, task["spec"]["swept"])),
                          "options": tuple(map(tuple, task["spec"]["options"]))})
        resume = state == "resume" and spec.algo not in peers.PEERS
        if not resume:
            for name in PARTIAL_FILES + ("state.pt",):
                (d / name).unlink(missing_ok=True)
        results.atomic_write_text(d / "sweep_run.json", json.dumps(task["identity"], indent=1, sort_keys=True) + "\n")
        cmd = train_command(spec, d, resume, task["opts"])
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
        t0 = time.time()
        with open(log, "a") as fh:
            fh.write(f"\n=== {time.strftime('%Y-%m-%d %H:%M:%S')} on {result['host']}: "
                     f"{'resume' if resume else 'start'}: {' '.join(cmd)}\n")
            fh.flush()
            # Own session: a Ctrl-C in the terminal reaches the driver only, which forwards one SIGINT.
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                    pass_fds=(lock.fileno(),) if fcntl else (), start_new_session=True)
            if on_start is not None:
                on_start(task["folder"], proc)
            try:
                code = proc.wait()
            except KeyboardInterrupt:                     # a Ray cancel: stop the run at its next safe point
                proc.send_signal(signal.SIGINT)
                code = proc.wait()
        final, best = _scores(d)
        result.update(exit_code=code, wall_s=round(time.time() - t0, 1), final_return=final, best_return=best,
                      action="resumed" if resume else ("restarted" if state == "restart" else "started"))
        if code == 0 and folder_state(d) == "done":
            result["status"] = "done"
        elif code == 130:                              # train's exit status after a SIGINT / SIGTERM: state saved
            result.update(status="interrupted", message="stopped; re-run the sweep to continue it")
        else:
            try:
                why = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit {code}"
            except ValueError:
                why = f"killed by signal {-code}"
            result.update(status="failed", message=f"{why}: {_error_line(log)}".rstrip(": "))
        if task.get("return_files"):
            result["files"] = {n: (d / n).read_bytes() for n in RETURNED_FILES if (d / n).exists()}
        return result
    finally:
        lock.close()


# --------------------------------------------------------------- backends
def run_local(tasks: list[dict], jobs: int, on_start, on_done) -> None:
    """A pool of `jobs` workers, each one `train` process at a time."""
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
    children: dict[str, subprocess.Popen] = {}
    stopping = threading.Event()

    def start(folder, proc):
        children[folder] = proc
        on_start(folder, proc)
        if stopping.is_set():
            proc.send_signal(signal.SIGINT)

    def one(task):
        if stopping.is_set():
            return {"folder": task["folder"], "status": "pending", "action": "not started", "message": "sweep stopped"}
        return execute_run(task, on_start=start)

    pool = ThreadPoolExecutor(max_workers=jobs)
    futures = {pool.submit(one, t): t for t in tasks}
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                on_done(futures[f], _result(f, futures[f]))
    except KeyboardInterrupt:
        stopping.set()
        for proc in list(children.values()):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)          # one request: the run saves its state and stops
        for f in futures:
            if not f.done():
                f.result() if f.running() else f.cancel()
        for f, t in futures.items():
            if f.done() and not f.cancelled():
                on_done(t, _result(f, t))
        pool.shutdown(wait=True)
        raise
    pool.shutdown(wait=True)


def _result(future, task) -> dict:
    try:
        return future.result()
    except Exception as e:                                   # a bug in the driver side of one run
        return {"folder": task["folder"], "status": "failed", "message": f"{type(e).__name__}: {e}",
                "log": str(Path(task["dir"]) / "train.log")}


RAY_HINT = ("start a cluster with `ray start --head` and pass the address it prints (HOST:6379, or auto on that "
            "machine), give a running cluster's (ray://HOST:10001), or leave --address out for a local Ray instance")


def check_ray(address: str | None, timeout: float = 3.0) -> None:
    """Refuse --backend ray without Ray, or an --address where nothing listens, in seconds
    (ray.init would wait there for minutes).  `auto` is checked by ray.init itself."""
    try:
        import ray  # noqa: F401
    except ImportError:
        raise RuntimeError("--backend ray needs Ray: pip install 'ha3c_teach[ray]'") from None
    if not address or address in ("auto", "local"):
        return
    host, sep, port = address.split("://", 1)[-1].rstrip("/").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise RuntimeError(f"--address {address}: not HOST:PORT, ray://HOST:PORT or auto; {RAY_HINT}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as e:
        raise RuntimeError(f"--address {address}: no Ray cluster answers there ({e.strerror or e}); {RAY_HINT}") from None


def run_ray(tasks: list[dict], jobs: int, address: str | None, on_done) -> None:
    """The same runs as Ray tasks (one CPU each) on a local instance or the cluster at
    `address`.  Every worker must see ROOT at the same path for runs to resume from their
    state.pt (a shared filesystem); the small result files come back to the driver anyway."""
    check_ray(address)
    import ray
    started_here = not ray.is_initialized()
    if started_here:
        kw = dict(address=address) if address else dict(num_cpus=jobs)
        try:
            ray.init(include_dashboard=False, log_to_driver=False, logging_level="ERROR", **kw)
        except ConnectionError as e:                    # e.g. --address auto with no cluster running
            raise RuntimeError(f"--address {address}: {str(e).splitlines()[0].rstrip('.')}; {RAY_HINT}") from None
    remote = ray.remote(num_cpus=1, max_retries=0)(execute_run)
    refs = {}
    try:
        for t in tasks:
            refs[remote.remote({**t, "return_files": True})] = t
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
            for ref in done:
                t = refs.pop(ref)
                try:
                    res = ray.get(ref)
                except Exception as e:                       # a worker that died, a task error
                    res = {"folder": t["folder"], "status": "failed", "message": f"{type(e).__name__}: {str(e)[:200]}",
                           "log": str(Path(t["dir"]) / "train.log")}
                _write_back(Path(t["dir"]), res.pop("files", {}))
                on_done(t, res)
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=False)
        for ref, t in refs.items():
            try:
                res = ray.get(ref, timeout=120)
                _write_back(Path(t["dir"]), res.pop("files", {}))
            except Exception:
                res = {"folder": t["folder"], "status": "interrupted", "message": "cancelled"}
            on_done(t, res)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _write_back(d: Path, files: dict) -> None:
    """Where the driver does not share the worker's filesystem, keep the returned files."""
    for name, data in files.items():
        path = d / name
        if not path.exists() or path.read_bytes() != data:
            d.mkdir(parents=True, exist_ok=True)
            results.atomic_write_bytes(path, data)


