"""`python -m ha3c_teach train`: one path from the options to the runs.

`plan` turns the options into run requests once: the defaults set here alone (`DEFAULTS`), the
threads, device and precision resolved once, `--out` and a resume checked once.  A request is a
`loop.Trainer` (one per seed: one seed is a list of one), a Trainer rebuilt from a state.pt (a
resume), or a Stable-Baselines3 peer's (what builds its `peers.PeerRun`).  `run` then runs them: one Trainer in its
own loop, many seeds stacked by `multiseed.train_seeds`, a peer in its library's loop.
"""
from __future__ import annotations

import os
import re
import shlex
import signal
import sys
from dataclasses import dataclass, fields
from pathlib import Path

from ..config import Config, make_config

# The options' defaults, in one place: the paper's agent on the paper's first task, at Table 1's 300K steps.
DEFAULTS = dict(algo="ha3c", env="Hopper-v4", steps=300_000, seed=0)
# What a run writes into its folder: an --out holding any of them is not written into.
RUN_FILES = ("run.json", "state.pt", "evaluations.csv", "model.pt", "visited_states.npz")


@dataclass
class Plan:
    """What `train` was asked for: the runs (Trainers, or one peer run), the folder holding them, and
    whether they are a many-seeds run (--seeds, or the resume of one: a folder seed<s> per seed)."""
    trainers: list
    root: Path | None
    many: bool = False
    peer: object | None = None           # a peer's request: builds its peers.PeerRun (under the thread policy)
    threads: int | None = None
    stack: bool = True
    progress: bool = True


def set_threads(threads: int | None) -> None:
    """--threads: refused below 1, a warning above the cores, else the package's count for what follows."""
    if threads is None:
        return
    if threads < 1:
        raise ValueError(f"--threads {threads} must be >= 1 (or leave it out to share the cores with other runs)")
    cores = os.cpu_count() or 1
    if threads > cores:
        print(f"warning: --threads {threads} is more than this machine's {cores} cores; the extra threads wait "
              "for cores and slow the run", file=sys.stderr)
    from .. import threads as thread_rule
    thread_rule._set(threads)                  # the package's choice, not a caller's: a later run may share again


def plan(args) -> Plan:
    """The run requests of `train`'s options, every option checked here and nowhere else."""
    from ..model_io import pick_device
    from ..tblog import check_log_dir
    set_threads(args.threads)
    device = pick_device(args.device)                          # refuse an unusable device before any work
    check_log_dir(args.tensorboard)                            # and a --tensorboard that is a file
    command = "python -m ha3c_teach " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    overrides = {f.name: getattr(args, f.name) for f in fields(Config)}
    if (args.algo or "").startswith("sb3:"):                   # a peer from Stable-Baselines3 (peers.py)
        return Plan([], args.out, peer=_peer(args, overrides, device, command), threads=args.threads)
    for flag, value in (("--save-every", args.save_every), ("--save-states", args.save_states)):
        if value < 0:
            raise ValueError(f"{flag} {value} must be >= 0")
    common = dict(progress=not args.no_progress, save_states=args.save_states, save_every=args.save_every,
                  handle_signals=True, device=device, tensorboard=args.tensorboard, threads=args.threads)
    many = args.seeds is not None or (args.resume is not None and bool(seed_folders(args.resume)))
    if many:                                                   # the seeds run together: train_seeds owns the signals
        common.update(progress=False, handle_signals=False)
    if args.resume is not None:
        trainers, root = _resumed(args, overrides, many, common, command), args.resume
    else:
        trainers, root = _new(args, overrides, many, common, command, device), args.out
    return Plan(trainers, root, many=many, threads=args.threads, stack=not args.no_stack, progress=not args.no_progress)


def _options(common: dict, many: bool, name: str) -> dict:
    """One Trainer's options; a seed of a many-seeds run logs to its own TensorBoard folder, DIR/seed<s>."""
    if not many or common.get("tensorboard") is None:
        return common
    return dict(common, tensorboard=Path(common["tensorboard"]) / name)


def _new(args, overrides: dict, many: bool, common: dict, command: str, device) -> list:
    """New runs: one Trainer per seed, after the config, its memory and --out are checked."""
    from ..agent import resolve_amp
    from ..loop import Trainer
    from .multiseed import check_seeds_fit
    from .sweep.grid import parse_seeds
    if many and args.seed is not None:
        raise ValueError("give --seed or --seeds, not both")
    algo, env = args.algo or DEFAULTS["algo"], args.env or DEFAULTS["env"]
    steps = DEFAULTS["steps"] if args.steps is None else args.steps
    seeds = parse_seeds(args.seeds) if many else [DEFAULTS["seed"] if args.seed is None else args.seed]
    cfg = resolve_amp(make_config(algo, env_id=env, small=args.small, **overrides), device)
    _say_if_bf16_is_emulated(cfg, device)
    if many:
        check_seeds_fit(env, cfg, len(seeds))
    check_out(args.out, tuple(f"seed{s}" for s in seeds) if many else (".",))
    _say_if_no_training_is_evaluated(cfg, steps)
    budget = budget_label(algo, env, steps, args.small, cfg)
    folder = (lambda s: None if args.out is None else args.out / f"seed{s}") if many else (lambda s: args.out)
    return [Trainer(env, cfg, steps=steps, seed=s, out=folder(s), preset=algo, budget=budget, command=command,
                    **_options(common, many, f"seed{s}")) for s in seeds]


def _resumed(args, overrides: dict, many: bool, common: dict, command: str) -> list:
    """Runs rebuilt from their state.pt: DIR's, or each seed folder's; an option that contradicts one is refused."""
    from ..loop import Trainer
    from ..model_io import load_state
    folders = seed_folders(args.resume) if many else [args.resume]
    if many:
        if not folders:
            raise FileNotFoundError(f"--resume {args.resume}: no seed*/state.pt in it (a many-seeds run keeps one "
                                    "folder per seed)")
        if args.seeds is not None or args.seed is not None or args.small or any(v is not None for v in overrides.values()):
            raise ValueError(f"--resume {args.resume} continues the seeds and configuration it was started with: "
                             "drop --seeds, --seed, --small and the hyper-parameter options")
        missing = [f.name for f in folders if not (f / "state.pt").exists()]
        if missing:
            raise FileNotFoundError(f"--resume {args.resume}: {', '.join(missing)} saved no state.pt (stopped before its "
                                    "first save); move it away to resume the others, or start again")
    trainers = []
    for folder in folders:
        saved = load_state(folder / "state.pt")
        clash = _resume_clash(args, saved, overrides)
        if clash or args.small:
            raise ValueError(f"--resume {args.resume} was started with another configuration: "
                             f"{', '.join(clash) or '--small'}; drop these options or start a new run")
        t = Trainer.resume(folder, steps=args.steps, state=saved, threads_override=args.threads_override,
                           **_options(common, many, folder.name))
        t.command = (saved.get("command") or "") + f"  [resumed: {command}]"
        trainers.append(t)
    return trainers


def _peer(args, overrides: dict, device, command: str):
    """A peer run's request (`--algo sb3:...`): its --out checked as a preset's, never resumed; what it returns
    builds the run (the library's model and envs), which `run` calls under the thread policy that trains it."""
    from functools import partial
    from .peers import PEERS, PeerRun
    check_out(args.out, resumable=False)
    if args.algo not in PEERS:
        raise ValueError(f"unknown peer {args.algo!r}; choose one of {', '.join(PEERS)}")
    if args.resume is not None:
        raise ValueError(f"--resume: {args.algo} runs do not resume (the library keeps no resumable state here); "
                         "start the run again with --out")
    return partial(PeerRun, args.algo, args.env or DEFAULTS["env"],
                   DEFAULTS["steps"] if args.steps is None else args.steps,
                   seed=DEFAULTS["seed"] if args.seed is None else args.seed, out=args.out, small=args.small,
                   overrides={k: v for k, v in overrides.items() if v is not None}, device=device,
                   progress=not args.no_progress, tensorboard=args.tensorboard, command=command)


# ----------------------------------------------------------------------------------------------- run them
def run(p: Plan) -> int:
    """Run the plan's requests; the exit code: 0 done, 130 stopped (resumable), 2 a seed's loss went non-finite."""
    if p.peer is not None:
        return _run_peer(p)
    if p.many:
        return _run_seeds(p)
    trainer, out = p.trainers[0], p.root
    rows = trainer.run()
    last = rows[-1] if rows else None
    if trainer.stopped:
        print(f"stopped at step {trainer.t}; continue with: python -m ha3c_teach train --resume {out}")
        return 130
    msg = f"done: {trainer.steps} steps, {trainer.agent.training_steps} updates, {trainer.wall_s:.0f} s"
    if last:
        msg += f", last evaluation {last['return_mean']:.1f} ± {last['return_std']:.1f}"
        if last["step"] == 0:
            msg += " (at step 0: the untrained policy)"
    if out:
        msg += f"; results in {out}"
    print(msg)
    return 0


def _run_seeds(p: Plan) -> int:
    from .multiseed import train_seeds
    trainers = p.trainers
    handlers = {sig: signal.signal(sig, lambda *_: [t.request_stop() for t in trainers])
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        counts = train_seeds(trainers, progress=p.progress, stack=p.stack)
    finally:
        for sig, h in handlers.items():
            signal.signal(sig, h)
    for t in trainers:
        last = t.evaluations[-1] if t.evaluations else None
        state = "stopped" if t.stopped else "done"
        print(f"seed {t.seed}: {state} at step {t.t}, {t.agent.training_steps} updates"
              + (f", last evaluation {last['return_mean']:.1f} ± {last['return_std']:.1f}" if last else ""))
    if counts["non_finite"]:
        print(f"error: seed(s) {', '.join(map(str, counts['non_finite']))} stopped on a non-finite loss (their run.json "
              "says where); the other seeds finished", file=sys.stderr)
        return 2
    if any(t.stopped for t in trainers):
        if p.root is not None:
            print(f"continue with: python -m ha3c_teach train --resume {p.root}")
        return 130
    if p.root is not None:
        print(f"results in {p.root}/seed<s>")
    return 0


def _run_peer(p: Plan) -> int:
    from ..threads import ThreadPolicy
    with ThreadPolicy(p.threads, moves=False):    # decided at the start: SB3's loop is not ours to tick
        run_ = p.peer()
        rows = run_.run()
    if run_.stopped:
        print(f"stopped at step {run_.t}; {run_.algo} runs do not resume: start again with a new --out")
        return 130
    last = rows[-1]
    print(f"done: {run_.steps} steps, {run_.info()['training_steps']} updates, {run_.wall_s:.0f} s, last evaluation "
          f"{last['return_mean']:.1f} ± {last['return_std']:.1f}" + (f"; results in {p.root}" if p.root else ""))
    return 0


# ------------------------------------------------------------------------------------------- the checks
def budget_label(algo: str, env: str, steps: int, small: bool, cfg: Config) -> str:
    """Says plainly whether a run used the paper's budget (Table 5 values, >= 300K steps), and
    in which precision: "paper, fp32", "paper, bf16", "small (--small): ..., fp32", ...
    cfg's amp is already decided (agent.resolve_amp)."""
    precision = "bf16" if cfg.amp == "bf16" else "fp32"
    if small:
        return f"small (--small): not the paper's budget, {precision}"
    paper = make_config(algo, env_id=env)
    changed = sorted(k for k, v in cfg.to_dict().items() if paper.to_dict()[k] != v and k != "amp")   # said apart
    if not changed and steps >= 300_000:
        return f"paper, {precision}"
    parts = ([f"{steps} steps"] if steps < 300_000 else []) + [f"{k}={getattr(cfg, k)}" for k in changed]
    return "reduced, not the paper's budget: " + ", ".join(parts) + f"; {precision}"


def check_out(out, folders=(".",), resumable: bool = True) -> None:
    """Refuse, in one line, an --out that names no folder, is a file, lies inside a run folder, or holds files that
    the run would overwrite in out/<folder> for each of `folders` ("." for a one-seed run, seed<s> for --seeds),
    or a one-seed run where seed folders would go, or seed folders where a one-seed run would.  resumable=False
    (a peer's run): a run already there is not offered a --resume."""
    if out is None:
        return
    if out == "":
        raise ValueError("--out '' names no folder (it would be the current one); give a folder for the run")
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file, not a folder; choose a folder for the run")
    if not resumable and ((out / "run.json").exists() or (out / "state.pt").exists()):
        raise FileExistsError(f"{out} already holds a run; choose another --out")
    inside = next((d for d in out.resolve().parents if (d / "run.json").exists()), None)
    if inside is not None:
        raise FileExistsError(f"--out {out} lies inside the run folder {inside}, whose report would count both; "
                              "choose a folder outside it")
    for folder in folders:
        d = out / folder
        if ((d / "run.json").exists() or (d / "state.pt").exists()) and folders == (".",):
            raise FileExistsError(f"{d} already holds a run; continue it with --resume {out}, or choose another --out")
        if (d / "run.json").exists() or (d / "state.pt").exists():
            raise FileExistsError(f"{out} already holds runs of these seeds ({d.name}); continue them with --resume "
                                  f"{out}, or choose another --out")
        held = [name for name in RUN_FILES if (d / name).exists()]
        if held:
            raise FileExistsError(f"{d} holds {held[0]}, which is not this package's run and which the run would "
                                  "overwrite; choose another --out (or move the file)")
    if folders == (".",) and seed_folders(out):
        raise FileExistsError(f"{out} holds the seed folders of a many-seeds run; choose another --out")
    if folders != (".",) and any((out / name).exists() for name in RUN_FILES):
        raise FileExistsError(f"{out} holds a one-seed run, inside which --seeds would write its seed folders; "
                              "choose another --out")


def seed_folders(root: Path) -> list[Path]:
    """The seed<s> folders of a many-seeds run that hold a resumable state (none for a one-seed run)."""
    if (root / "state.pt").exists():
        return []
    folders = [p for p in root.glob("seed*") if re.fullmatch(r"seed\d+", p.name) and
               ((p / "state.pt").exists() or (p / "run.json").exists())]
    return sorted(folders, key=lambda p: int(p.name[4:]))


def _resume_clash(args, saved: dict, overrides: dict) -> list[str]:
    """The options of `train --resume` that contradict the saved run, as '--opt value (saved: ...)'."""
    from ..envs import resolve_env_id
    given = {"env": (args.env and resolve_env_id(args.env), saved["env_id"]), "algo": (args.algo, saved["preset"]),
             "seed": (args.seed, saved["seed"])}
    given.update({k: (v, saved["config"][k]) for k, v in overrides.items() if v is not None})
    return [f"--{k.replace('_', '-')} {v} (saved: {w})" for k, (v, w) in given.items() if v is not None and v != w]


def _say_if_no_training_is_evaluated(cfg, steps: int) -> None:
    """One line when --eval-freq is above --steps: the run's only evaluation is the untrained policy's, at step 0."""
    if cfg.eval_freq > steps:
        print(f"warning: --eval-freq {cfg.eval_freq} is more than --steps {steps}: the only evaluation is the untrained "
              "policy's, at step 0; give --eval-freq <= --steps to evaluate what was learnt", file=sys.stderr)


def _say_if_bf16_is_emulated(cfg, device) -> None:
    """One line when bf16 autocast was asked for on hardware without native bf16 (run.json records it too)."""
    from ..agent import native_bf16
    if cfg.amp == "bf16" and not native_bf16(device):
        print(f"warning: --amp bf16 on {device}, which has no native bf16 (no AVX512-BF16 or AMX here): torch emulates "
              "it, slower than fp32; run.json records bf16_hardware: emulated", file=sys.stderr)
