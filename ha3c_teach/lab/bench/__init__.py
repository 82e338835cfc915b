"""The benchmark: `python -m ha3c_teach bench [--json]`.

Measures, in one run and on one device: the fp32 matmul peak; updates per
second, GFLOP per update (counted by torch's FlopCounterMode) and the fraction of
the peak for presets at two batch sizes; replay bytes per stored transition for
several k; the time per env step spent outside the env (acting with a window plus
storage); and the time to sample a batch of k-order windows as a share of one
update.  Timings report the minimum and the median over repeats.  It prints; it
asserts nothing.
"""
from __future__ import annotations

import importlib
import statistics
import time

import numpy as np
import torch

from ...history import RollingWindow
from ...replay import KOrderReplay

DIMS = {"Hopper": (11, 3), "Humanoid": (376, 17)}


def _sync(device):
    if device.type == "cuda":
        torch.cuda.synchronize()


def _time(fn, repeats: int, device) -> tuple[float, float]:
    """(min, median) seconds of fn() over repeats, after one warm-up call."""
    fn()
    _sync(device)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        _sync(device)
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


def matmul_peak(device, sizes=(512, 1024, 2048), repeats: int = 5) -> float:
    """Best fp32 GFLOP/s of square matmuls (2 n^3 flops each)."""
    best = 0.0
    for n in sizes:
        a, b = torch.randn(n, n, device=device), torch.randn(n, n, device=device)
        t_min, _ = _time(lambda: a @ b, repeats, device)
        best = max(best, 2 * n**3 / t_min / 1e9)
    return best


def filled_replay(state_dim, action_dim, k, n, device, lap=True) -> KOrderReplay:
    """A k-order replay of n random transitions (for timing updates)."""
    rb = KOrderReplay(state_dim, action_dim, k, capacity=n + n // 10 + 10, lap=lap, device=device)
    rng = np.random.default_rng(0)
    s = rng.normal(size=state_dim)
    for t in range(n):
        s2 = rng.normal(size=state_dim)
        rb.add(s, rng.uniform(-1, 1, action_dim), 1.0, s2, False, t % 500 == 499)
        s = s2
    return rb


def _agent_and_replay(pkg, preset: str, batch: int, device, amp: str):
    """An agent of `pkg` (this package, or a baseline copy) for Hopper's sizes, and a filled replay."""
    d, A = DIMS["Hopper"]
    cfg = pkg.config.make_config(preset, env_id="Hopper-v4", batch_size=batch, amp=amp)
    agent = _module(pkg, "families", "agent").build_agent(d, A, cfg, device=device)
    return agent, _module(pkg, "lab.bench", "bench").filled_replay(d, A, cfg.window, 5000, device, lap=cfg.lap)


def _module(pkg, *names):
    """pkg's module of the first name that exists (a baseline commit may predate today's layout)."""
    for name in names:
        try:
            return importlib.import_module(f"{pkg.__name__}.{name}")
        except ModuleNotFoundError:
            continue
    raise ModuleNotFoundError(f"{pkg.__name__} has none of {names}")


def _gflop(agent, rb, per: int) -> float:
    from torch.utils.flop_counter import FlopCounterMode
    with FlopCounterMode(display=False) as fc:
        for _ in range(per):
            agent.train_step(rb)
    return fc.get_total_flops() / per / 1e9


def update_rate(preset: str, batch: int, device, repeats: int, amp: str = "off", baseline=None) -> dict:
    """Updates per second of `preset` at `batch`, averaged over one actor period (t_pol steps,
    one actor update).  With `baseline` (a package from `load_baseline`), the same preset of the
    baseline code is timed too, its repeats interleaved with this code's, so that both see the
    same load; `speedup` is the ratio of the medians."""
    import sys
    agent, rb = _agent_and_replay(sys.modules[__name__.partition(".")[0]], preset, batch, device, amp)
    per = agent.cfg.policy_freq
    out = {"preset": preset, "batch": batch, "gflop_per_update": round(_gflop(agent, rb, per), 3)}
    runs = [(agent, rb, "")]
    if baseline is not None:
        b_agent, b_rb = _agent_and_replay(baseline, preset, batch, device, amp)
        out["baseline_gflop_per_update"] = round(_gflop(b_agent, b_rb, per), 3)
        runs.append((b_agent, b_rb, "baseline_"))
    times = {prefix: [] for _, _, prefix in runs}
    for a, r, _ in runs:                                   # warm-up
        a.train_step(r)
    for _ in range(repeats):
        for a, r, prefix in runs:
            t = time.perf_counter()
            for _ in range(per):
                a.train_step(r)
            _sync(device)
            times[prefix].append(time.perf_counter() - t)
    for prefix, ts in times.items():
        out[prefix + "updates_per_s"] = round(per / statistics.median(ts), 2)
        out[prefix + "updates_per_s_best"] = round(per / min(ts), 2)
    if baseline is not None:
        out["speedup"] = round(out["updates_per_s"] / out["baseline_updates_per_s"], 3)
    out["_agent"], out["_rb"] = agent, rb
    return out


def load_baseline(ref: str):
    """The package as committed at git `ref`, imported beside this one as `ha3c_baseline`.

    The package imports itself only relatively, so a copy under another name is a second,
    independent package; `bench --baseline REF` times both in one process.  Needs a git
    checkout of the project (raises ValueError with one line otherwise)."""
    import io
    import subprocess
    import sys
    import tarfile
    import tempfile
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    p = subprocess.run(["git", "-C", str(root), "archive", "--format=tar", ref, "ha3c_teach"],
                       capture_output=True)
    if p.returncode != 0:
        msg = p.stderr.decode(errors="replace").strip().splitlines()
        raise ValueError(f"--baseline {ref}: cannot read the package at that git revision "
                         f"({msg[0] if msg else 'not a git checkout'})")
    tmp = Path(tempfile.mkdtemp(prefix="ha3c_baseline_"))
    with tarfile.open(fileobj=io.BytesIO(p.stdout)) as tar:
        tar.extractall(tmp, filter="data")
    (tmp / "ha3c_teach").rename(tmp / "ha3c_baseline")
    sys.path.insert(0, str(tmp))
    try:
        pkg = importlib.import_module("ha3c_baseline")
        for names in (("config",), ("agent",), ("families", "agent"), ("lab.bench", "bench")):
            _module(pkg, *names)
    finally:
        sys.path.remove(str(tmp))
    return pkg


def run(repeats: int = 10, device: str | None = None, presets=("ha3c", "no_aug", "td7", "td3"), batches=(256, 512),
        amp: str = "off", baseline: str | None = None) -> dict:
    """Every benchmark of `bench` (update rates, FLOP use, replay memory, acting cost), as one dict."""
    from ...model_io import pick_device
    dev = pick_device(device)
    base_pkg = load_baseline(baseline) if baseline else None
    out = {"device": torch.cuda.get_device_name(dev) if dev.type == "cuda" else f"cpu ({torch.get_num_threads()} threads)",
           "torch": torch.__version__, "threads": torch.get_num_threads(), "amp": amp, "baseline": baseline}
    peak = matmul_peak(dev)
    out["peak_gflops"] = round(peak, 1)
    updates, ha3c512 = [], None
    for preset in presets:
        for batch in batches:
            r = update_rate(preset, batch, dev, repeats, amp, baseline=base_pkg)
            agent, rb = r.pop("_agent"), r.pop("_rb")
            r["peak_fraction"] = round(r["gflop_per_update"] * r["updates_per_s"] / peak, 3)
            updates.append(r)
            if preset == presets[0] and batch == max(batches):     # used for the sampling and acting costs
                ha3c512 = (agent, rb, batch, r)
    out["updates"] = updates
    out["replay_bytes_per_transition"] = [
        {"env": env, "k": k, "bytes": round(KOrderReplay(*DIMS[env], k, capacity=10_000).bytes_per_transition(), 1)}
        for env in DIMS for k in (1, 6, 24)]
    agent, rb, batch, r = ha3c512
    s_min, s_med = _time(lambda: rb.sample(batch), repeats * 5, dev)
    out["sample_ms"] = round(s_med * 1e3, 3)
    out["sample_share_of_update"] = round(s_med * r["updates_per_s"], 3)
    a_min, a_med = acting_cost(agent, rb, repeats, dev)
    out["act_ms_per_step"] = round(a_med * 1e3, 3)
    out["act_ms_per_step_best"] = round(a_min * 1e3, 3)
    return out


def acting_cost(agent, rb, repeats: int, device, n: int = 50) -> tuple[float, float]:
    """(min, median) seconds per env step spent outside the env: acting with exploration on the
    window, storing the transition and pushing the new state, over blocks of n steps."""
    win = RollingWindow(agent.cfg.window, agent.state_dim, device=device)
    obs = np.random.default_rng(0).normal(size=agent.state_dim).astype(np.float32)
    win.reset(obs)

    def one_step():
        a = agent.act(win.current(), explore=True)
        rb.add(obs, a, 1.0, obs, False, False)
        win.push(obs)

    t_min, t_med = _time(lambda: [one_step() for _ in range(n)], repeats, device)
    return t_min / n, t_med / n


def format_table(res: dict) -> str:
    """`run`'s result as the table `bench` prints."""
    lines = [f"device: {res['device']} | torch {res['torch']} | threads {res['threads']} | amp {res['amp']} | "
             f"fp32 matmul peak {res['peak_gflops']:.1f} GFLOP/s (fractions below are of this fp32 peak)",
             "", f"{'preset':8s} {'batch':>5s} {'updates/s (median)':>19s} {'best':>7s} {'GFLOP/update':>13s} {'of peak':>8s}"]
    if res.get("baseline"):
        lines[-1] += f" {'baseline ' + res['baseline'][:10]:>20s} {'GFLOP':>7s} {'speed-up':>9s}"
    for u in res["updates"]:
        lines.append(f"{u['preset']:8s} {u['batch']:5d} {u['updates_per_s']:19.1f} {u['updates_per_s_best']:7.1f} "
                     f"{u['gflop_per_update']:13.3f} {u['peak_fraction']:8.1%}")
        if "speedup" in u:
            lines[-1] += (f" {u['baseline_updates_per_s']:20.1f} {u['baseline_gflop_per_update']:7.3f} "
                          f"{u['speedup']:8.2f}x")
    lines += ["", "replay bytes per stored transition: " + ", ".join(
        f"{r['env']} k={r['k']}: {r['bytes']:.0f}" for r in res["replay_bytes_per_transition"])]
    lines.append(f"act + store per env step: {res['act_ms_per_step']:.3f} ms (median), {res['act_ms_per_step_best']:.3f} ms (best)")
    lines.append(f"sample one {res['updates'][0]['preset']} batch: {res['sample_ms']:.3f} ms = {res['sample_share_of_update']:.1%} of one update")
    return "\n".join(lines)
