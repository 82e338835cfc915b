"""The pieces a run was made in: its provenance across resumes.

A run that stops and is resumed, perhaps on another machine or with newer code, is made of
segments, one per process that trained it (the start, then each resume).  Each segment records
what made it, so a reader of one run.json can see that it was made in four pieces on two CPUs:

    started      UTC time the piece began (ISO 8601)
    host         the machine's name;  machine: platform, processor and cores (results.machine)
    cpu          the CPU's model name;  cpu_capability: the kernels torch chose (AVX2, AVX512, ...)
    commit       the package's git commit (with +dirty);  torch: torch's version
    device, threads
    step_from, step_to                      the env steps the piece covered
    training_steps_from, training_steps_to  the updates it made
    wall_s       its wall-clock seconds;  ended: running, finished, stopped (interrupted, a
                 non-finite loss) or, for a piece killed after its last save, the save it got to

The segments tile the run: each begins where the last saved state of the one before ended, since
a resume restarts from that state (steps done after it by a killed process are done again and
counted in the segment that redid them).  A run started before segments were recorded gets its
first segment rebuilt from its run.json at the first resume ("reconstructed": true).
"""
from __future__ import annotations

import datetime
import os
import platform
import socket

import torch

from . import results


def cpu_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what the platform says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def cpu_capability() -> str | None:
    """The CPU kernels torch dispatches to here (e.g. AVX2, AVX512; 'DEFAULT' under ATEN_CPU_CAPABILITY=default)."""
    try:
        return torch.backends.cpu.get_cpu_capability()
    except (AttributeError, RuntimeError):
        return None


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def open_segment(*, commit: str | None, device: str, threads: int | None, step: int, training_steps: int) -> dict:
    """A new segment, begun now at env step `step` by this process."""
    return {"started": _now(), "host": socket.gethostname(), "machine": results.machine(), "cpu": cpu_model(),
            "cpu_capability": cpu_capability(), "commit": commit, "torch": str(torch.__version__), "pid": os.getpid(),
            "device": str(device), "threads": threads, "step_from": int(step), "step_to": int(step),
            "training_steps_from": int(training_steps), "training_steps_to": int(training_steps),
            "wall_s": 0.0, "ended": "running"}


def advance(segment: dict, *, step: int, training_steps: int, wall_s: float, ended: str | None = None) -> dict:
    """The segment brought up to now (a copy): where it has got to, its wall time, and how it ended."""
    out = {**segment, "step_to": int(step), "training_steps_to": int(training_steps), "wall_s": round(wall_s, 2)}
    if ended is not None:
        out["ended"] = ended
    return out


def from_run_json(info: dict, state_loop: dict) -> dict:
    """The first segment of a run begun before segments were recorded, rebuilt from its run.json (written by the
    one process that made it) and the saved state's counters (where the resume starts from)."""
    machine = info.get("machine") or {}
    threads = info.get("threads")
    return {"started": None, "host": None, "machine": machine, "cpu": None, "cpu_capability": None,
            "commit": info.get("git_commit"), "torch": (info.get("packages") or {}).get("torch"), "pid": None,
            "device": info.get("device"), "threads": threads.get("now") if isinstance(threads, dict) else threads,
            "step_from": 0, "step_to": int(state_loop["t"]), "training_steps_from": 0, "training_steps_to": None,
            "wall_s": round(float(state_loop.get("wall_s", 0.0)), 2), "ended": f"saved at step {int(state_loop['t'])}",
            "reconstructed": True}


def describe(segments: list[dict]) -> str:
    """One line: how many pieces, on which CPUs, from which commits, e.g.
    '4 segments on 2 CPUs known (AMD EPYC x3, Intel Xeon x1), 2 commits, 31.2 h of wall time'; a segment whose CPU
    was not recorded (a reconstructed first one) is counted apart, not as one more CPU."""
    if not segments:
        return "no segments recorded"
    cpus: dict = {}
    for s in segments:
        if s.get("cpu"):                                # a reconstructed first segment's CPU was not recorded
            cpus[s["cpu"]] = cpus.get(s["cpu"], 0) + 1
    unknown = sum(1 for s in segments if not s.get("cpu"))
    commits = {(s.get("commit") or "unknown").replace("+dirty", "") for s in segments}
    hours = sum(float(s.get("wall_s") or 0.0) for s in segments) / 3600
    n = len(segments)
    where = ", ".join(f"{k} x{v}" for k, v in cpus.items())
    if unknown:
        where += ("; " if where else "") + f"{unknown} segment{'s' * (unknown != 1)} whose CPU was not recorded"
    return (f"{n} segment{'s' * (n != 1)} on {len(cpus)} CPU{'s' * (len(cpus) != 1)} known ({where}), "
            f"{len(commits)} commit{'s' * (len(commits) != 1)}, {hours:.1f} h of wall time")
