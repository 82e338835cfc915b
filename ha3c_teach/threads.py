"""How many torch CPU threads a run uses (docs/decisions.md D41, which amends D37).

torch's default is one thread per core.  Alone, that is the fastest choice; two such runs
side by side each spin threads on cores the other needs, and both slow down about tenfold
(docs/speed.md gives the measurements).  So a run that is not told otherwise shares the cores
with the other runs of this package on the machine:

    threads = max(1, (torch's default - threads of the runs with a count of their own)
                     // (1 + the other runs that share))

and decides again every RECHECK_S seconds, at a safe point of its loop: a run alone takes every
core, gives one back when a second run arrives, and takes it again when that run ends.  The
count may change during a run only where that does not change what the run computes: where this
CPU computes the run's update with the same bits at 1 thread and at torch's default, which the
run asks first (thread_probe.py; on this package's AMD EPYC HA3C's, TD3's and TD7's are at Hopper's
and Humanoid's sizes but not at walker-run's, whose actor's gradient differs, and TD3+OFE's with its
batch norm is not), and run.json's segments record every change, as (step, threads).
The SAC family's update is not the same bits (`count_may_move`): its runs, the runs the probe
refuses, and loops that cannot stop to decide again (the sb3: peers) decide once when they start
and keep that count.

Each training process registers in REGISTRY while it trains: a file of its own, locked, with
its threads inside ("2 shared", or "1" for a count of its own); a file whose lock is free
belongs to a process that has ended and is removed.  Only this user's regular files are read.
The registry is an optimisation, never a condition: where it cannot work (no `fcntl`, as on
Windows; a folder that is someone else's; a read-only temp folder) the run says so in one line
and takes torch's default.

A run told its threads (`train --threads N`, `Trainer(threads=N)`, or a caller that set
`torch.set_num_threads` itself, as the notebooks do) keeps them, on resume too, and registers
them.  When the last run of a process ends, the process's threads are as they were before, and a
command run inside a process (`cli.main`) leaves them, and the caller's choice, as it found them.
"""
from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
import sys
import tempfile
import time
from pathlib import Path

import torch

try:                                          # POSIX only; without it there is no registry
    import fcntl
except ImportError:                           # pragma: no cover - Windows
    fcntl = None

DEFAULT = torch.get_num_threads()           # torch's own choice, read before anyone changes it
REGISTRY: Path | None = None                # None: registry_dir() finds it when first needed
RECHECK_S = 2.0                             # a sharing run decides its count again this often
DECIDE_WAIT_S = 2.0                         # the longest a starting run waits for another's decision
_COUNT = re.compile(r"([1-9][0-9]{0,3})( shared)?")   # what a registration holds (ASCII digits only)
_last_set: int | None = None                # the threads this module set last (not a caller's choice)
_warned: set[str] = set()


def count_may_move(cfg) -> bool:
    """True for the families whose update tests/test_threads.py finds the same bits at every count
    (HA3C, its variants, TD3, TD7); the SAC family's is not, so its runs keep the count they start with."""
    return getattr(cfg, "agent", None) != "sac"


class RegistryUnusable(OSError):
    """The registry cannot be used; the message says why, in one line."""


def _set(n: int) -> None:
    global _last_set
    torch.set_num_threads(n)
    _last_set = n


@contextlib.contextmanager
def as_found():
    """torch's threads, and whether this module set them, put back as they were on leaving: a command
    run inside a Python process (`cli.main([...])`, as the tests and notebooks call it) leaves that
    process's threads as it found them, whatever `--threads` it was given."""
    global _last_set
    before, last = torch.get_num_threads(), _last_set
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)
        _last_set = last


def _say_once(msg: str, fallback: bool = True) -> None:
    if msg not in _warned:
        _warned.add(msg)
        tail = f"; this run takes torch's default ({DEFAULT}) without counting other runs" if fallback else ""
        print(f"threads: {msg}{tail}", file=sys.stderr)


def _usable_base(base: str) -> bool:
    """True when `base` is a folder of this user's that this process may write into."""
    try:
        st = os.stat(base)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and os.access(base, os.W_OK | os.X_OK)


def registry_dir() -> Path:
    """REGISTRY, or ha3c_teach-runs-<uid> in $XDG_RUNTIME_DIR (where set to a folder of this user's
    that it may write into) or else in the temp folder.  Read when first needed, not at import."""
    if REGISTRY is not None:
        return Path(REGISTRY)
    base = os.environ.get("XDG_RUNTIME_DIR")
    if not base or not _usable_base(base):
        base = tempfile.gettempdir()
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(base) / f"ha3c_teach-runs-{uid}"


def own_folder(path: Path) -> Path:
    """`path` as a folder that this user owns and only this user may use (made with mode 0700
    where missing); RegistryUnusable when it is a symlink, not a folder, or someone else's.  A
    folder of ours left open to others (by an older version) is closed (fchmod on its fd) and
    emptied unread, since anyone could have planted its entries; said in one line."""
    if fcntl is None:
        raise RegistryUnusable("no fcntl on this system (Windows)")
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as e:
        raise RegistryUnusable(f"cannot make the run registry {path} ({e.strerror or e})") from None
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as e:
        if e.errno in (errno.ELOOP, errno.ENOTDIR):
            raise RegistryUnusable(f"the run registry {path} is not a folder (a symlink or a file)") from None
        raise RegistryUnusable(f"cannot open the run registry {path} ({e.strerror or e})") from None
    try:
        st = os.fstat(fd)
        if st.st_uid != os.getuid():
            raise RegistryUnusable(f"the run registry {path} belongs to another user (uid {st.st_uid})")
        if st.st_mode & 0o077:
            try:
                os.fchmod(fd, 0o700)
                for name in os.listdir(fd):
                    os.unlink(name, dir_fd=fd)
            except OSError as e:
                raise RegistryUnusable(f"the run registry {path} is open to other users (mode "
                                       f"{stat.S_IMODE(st.st_mode):o}) and cannot be emptied ({e.strerror or e})") from None
            _say_once(f"the run registry {path} was open to other users (mode {stat.S_IMODE(st.st_mode):o}): "
                      "closed to them, and its entries removed unread", fallback=False)
    finally:
        os.close(fd)
    return path


def _open_lock(path: Path, create: bool) -> int:
    """An fd of the lock file `path`, never through a symlink."""
    flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0)
    return os.open(path, flags | (os.O_CREAT | os.O_EXCL if create else 0), 0o600)


def registrations(registry: Path | None = None) -> list[tuple[int, bool]]:
    """(threads, shared) of each other process registered in `registry` now, this process's own
    entry left out.  Only this user's regular files count (fstat of the opened file); the files
    of ended runs are removed; a count that is not plain digits counts as 1 thread."""
    registry = own_folder(Path(registry) if registry is not None else registry_dir())
    found = []
    for f in registry.glob("*.lock"):
        if f == Registration.path:
            continue
        try:
            fd = _open_lock(f, create=False)
        except OSError:
            continue                                       # removed meanwhile, or a symlink: not a run's
        try:
            st = os.fstat(fd)
            if st.st_uid != os.getuid() or not stat.S_ISREG(st.st_mode):
                continue                                   # not this user's: neither read nor removed
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:                                # held: a run is training
                m = _COUNT.fullmatch(os.pread(fd, 32, 0).decode("ascii", errors="replace").strip())
                found.append((int(m[1]), bool(m[2])) if m else (1, False))
            else:
                f.unlink(missing_ok=True)                  # free: its process has ended
        finally:
            os.close(fd)
    return found


def held_threads(registry: Path | None = None) -> tuple[int, int]:
    """(runs, threads they hold) among the other processes registered in `registry` now."""
    found = registrations(registry)
    return len(found), sum(n for n, _ in found)


def rule_threads(registry: Path | None = None) -> int:
    """The rule (module docstring): the cores the runs with counts of their own leave, shared
    evenly with the other sharing runs, at least 1."""
    found = registrations(registry)
    fixed = sum(n for n, shared in found if not shared)
    return max(1, (DEFAULT - fixed) // (1 + sum(shared for _, shared in found)))


@contextlib.contextmanager
def _decision_lock(folder: Path):
    """Held while a run counts the others and registers, so that two runs starting at once do not
    both count none.  Tried without blocking for up to DECIDE_WAIT_S, then gone on without."""
    fd = None
    try:
        fd = os.open(folder / ".decide", os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
        deadline = time.monotonic() + DECIDE_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.01)
    except OSError:
        pass
    try:
        yield
    finally:
        if fd is not None:
            os.close(fd)                                   # releases the lock


class Registration:
    """This process's entry in the registry, held while at least one of its runs trains
    (reference-counted: many Trainers of one process, as `train --seeds` makes, are one run of
    the machine).  The first run's start saves torch's threads; the last run's end restores
    them.  Never blocks, never raises: where the registry cannot be used it says why once
    (`why_not`) and the process simply is not counted."""
    count, fd, path, folder, why_not, threads, shared, before, checked = 0, None, None, None, None, None, False, None, 0.0

    @classmethod
    def acquire(cls, threads: int | None, registry: Path | None = None, moves: bool = True) -> int:
        """Register this process as using `threads` threads, or (None) the rule's count, sharing
        the cores from then on where `moves` (else registered as a count of its own); returns the
        count.  A process already registered keeps its registration."""
        if cls.count == 0:
            cls.before, cls.why_not, cls.shared = torch.get_num_threads(), None, threads is None and moves
            cls.threads = DEFAULT if threads is None else threads
            try:
                cls.folder = own_folder(Path(registry) if registry is not None else registry_dir())
                with _decision_lock(cls.folder):
                    if threads is None:
                        cls.threads = rule_threads(cls.folder)
                    cls._register(cls.folder)
            except OSError as e:
                cls.why_not = str(e) if isinstance(e, RegistryUnusable) else f"cannot register the run ({e})"
                _say_once(cls.why_not)
            cls.checked = time.monotonic()
        cls.count += 1
        return cls.threads if threads is None else threads

    @classmethod
    def _register(cls, folder: Path) -> None:
        name = f"{os.getpid()}-{secrets.token_hex(4)}"
        tmp = folder / f".{name}.tmp"                      # not a *.lock until it is locked and written
        fd = _open_lock(tmp, create=True)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            cls.fd = fd
            cls._write()
            os.replace(tmp, folder / f"{name}.lock")
        except OSError:
            cls.fd = None
            os.close(fd)
            tmp.unlink(missing_ok=True)
            raise
        cls.path = folder / f"{name}.lock"

    @classmethod
    def _write(cls) -> None:
        text = f"{int(cls.threads)}{' shared' if cls.shared else ''}"
        os.pwrite(cls.fd, text.ljust(16).encode(), 0)      # one width: a reader never sees a torn count

    @classmethod
    def refresh(cls) -> int:
        """The count of a sharing process, decided again by the rule at most every RECHECK_S
        (torch's threads set and the registration rewritten when it changes); others: as is."""
        if cls.count and cls.shared and cls.fd is not None and time.monotonic() - cls.checked >= RECHECK_S:
            cls.checked = time.monotonic()
            try:
                n = rule_threads(cls.folder)
                if n != cls.threads:
                    cls.threads = n
                    cls._write()
            except OSError:
                pass                                       # the registry went away: keep the count
            if torch.get_num_threads() != cls.threads:
                _set(cls.threads)
        return cls.threads

    @classmethod
    def release(cls) -> None:
        """Drop one of this process's runs; the last one removes its entry and restores the threads."""
        if cls.count <= 0:
            return
        cls.count -= 1
        if cls.count == 0:
            if cls.fd is not None:
                if cls.path is not None:
                    cls.path.unlink(missing_ok=True)
                os.close(cls.fd)
                cls.fd = cls.path = None
            if cls.before is not None and torch.get_num_threads() != cls.before:
                torch.set_num_threads(cls.before)          # the process as it was before its first run


class ThreadPolicy:
    """The threads of one run: `threads` given (kept), the caller's choice (kept), or the rule's
    count (module docstring), which `tick` decides again.  Use as a context manager around the
    training.  `describe()` is what run.json records; `changes` the (step, threads) changes."""

    def __init__(self, threads: int | None = None, registry: Path | None = None, resumed: bool = False,
                 moves: bool = True):
        if threads is not None and threads < 1:
            raise ValueError(f"threads={threads} must be >= 1 (or None to share the cores with the other runs)")
        self.registry, self.moves = registry, moves
        if threads is not None:
            self.rule, self.given = ("kept on resume" if resumed else "given"), threads
        elif torch.get_num_threads() not in (DEFAULT, _last_set):
            self.rule, self.given = "set by the caller (torch.set_num_threads)", torch.get_num_threads()
        else:
            self.rule, self.given = "shared", None
        self.threads: int | None = None
        self.why_not: str | None = None
        self.changes: list[list[int]] = []

    @property
    def shared(self) -> bool:
        """True when the rule decides the count (no threads given, none set by the caller)."""
        return self.given is None

    @property
    def moving(self) -> bool:
        """True when the rule decides the count again while the run trains (and not only at its start)."""
        return self.shared and self.moves

    def __enter__(self) -> "ThreadPolicy":
        n = Registration.acquire(self.given, self.registry, self.moves)
        self.why_not = Registration.why_not
        self.threads = self.first = n
        if n != torch.get_num_threads():
            _set(n)
        return self

    def tick(self, step: int) -> int:
        """At a safe point of the run (env step `step`): a sharing run's count, decided again at
        most every RECHECK_S; a change is recorded in `changes`."""
        if self.moving and self.threads is not None:
            n = Registration.refresh()
            if n != self.threads:
                self.threads = n
                self.changes.append([int(step), n])
        return self.threads

    def __exit__(self, *exc) -> None:
        Registration.release()

    def describe(self) -> dict:
        """run.json's threads: the rule, why, the count now, its least and most, torch's default."""
        why = {"given": "--threads (or Trainer(threads=...))",
               "kept on resume": "the count the run started with (state.pt)",
               "shared": f"torch's default ({DEFAULT}, one per core) shared with the other runs of ha3c_teach on this "
                         "machine, at least 1, " + (f"decided again every {RECHECK_S:g} s; the count does not change "
                         "the results" if self.moves else "decided when the run started and kept (this family's "
                         "results depend on the count, or its loop cannot stop to decide again)") +
                         " (docs/decisions.md D41)"}
        n = self.threads if self.threads is not None else torch.get_num_threads()
        seen = [self.first if self.threads is not None else n] + [c[1] for c in self.changes]
        d = {"rule": self.rule, "why": why.get(self.rule, "the caller set torch's threads before the run"),
             "now": n, "min": min(seen), "max": max(seen), "torch_default": DEFAULT}
        if self.why_not:
            d["registry"] = f"not used: {self.why_not}"
        return d


def resume_threads(saved: int | None, asked: int | None, override: bool = False) -> tuple[int | None, bool]:
    """(threads, resumed) for a resume: a run that shared (saved None) shares again, or takes
    `asked`; a saved count is kept, and another `asked` one is refused unless `override`."""
    if saved is None:
        return asked, False
    if asked is None or asked == saved:
        return saved, True
    if not override:
        raise ValueError(f"--threads {asked}: this run keeps the {saved} threads it started with (state.pt); "
                         f"add --threads-override to continue it on {asked}")
    return asked, False


def apply_shared() -> int:
    """The same rule once, for code that builds an agent without a Trainer (`model_io.make_agent`):
    unless the caller set torch's threads, set the threads it gives now (without registering a
    run); returns them."""
    if ThreadPolicy().shared:
        try:
            _set(rule_threads())
        except OSError as e:
            _say_once(str(e))
    return torch.get_num_threads()
