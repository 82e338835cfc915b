"""How many torch CPU threads a run uses (docs/decisions.md D37).

torch's default is one thread per core.  Alone, that is the fastest choice; two such runs
side by side each spin threads on cores the other needs, and both slow down about tenfold
(docs/speed.md gives the measurement).  So a run that is not told otherwise takes the
cores that the other runs of this package on the machine do not hold, decided once, when
it starts:

    threads = max(1, torch's default - threads held by the runs of this package now)

and keeps that count to its end and on resume (the count changes how float sums are split,
so a count that moved during a run would make the same seed give other results).

Each training process registers in REGISTRY while it trains: a file of its own, locked,
with the threads it uses inside; a file whose lock is free belongs to a process that has
ended and is removed.  The registry is an optimisation, never a condition: where it cannot
work (no `fcntl`, as on Windows; a folder that is not this user's own; a read-only temp
folder; a lock that is taken) the run says so in one line and takes torch's default.

A run told its threads (`train --threads N`, `Trainer(threads=N)`, or a caller that set
`torch.set_num_threads` itself, as the notebooks do) keeps them, and registers them.
"""
from __future__ import annotations

import contextlib
import os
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
_last_set: int | None = None                # the threads this module set last (not a caller's choice)
_warned: set[str] = set()


class RegistryUnusable(OSError):
    """The registry cannot be used; the message says why, in one line."""


def _set(n: int) -> None:
    global _last_set
    torch.set_num_threads(n)
    _last_set = n


def _say_once(msg: str) -> None:
    if msg not in _warned:
        _warned.add(msg)
        print(f"threads: {msg}; this run takes torch's default ({DEFAULT}) without counting other runs",
              file=sys.stderr)


def registry_dir() -> Path:
    """REGISTRY, or ha3c_teach-runs-<uid> in $XDG_RUNTIME_DIR (where set: a folder only this user
    may use) or else in the temp folder.  Read when first needed, not at import."""
    if REGISTRY is not None:
        return Path(REGISTRY)
    base = os.environ.get("XDG_RUNTIME_DIR")
    if not base or not os.path.isdir(base):
        base = tempfile.gettempdir()
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(base) / f"ha3c_teach-runs-{uid}"


def own_folder(path: Path) -> Path:
    """`path` as a folder that this user owns and only this user may read or write (made with
    mode 0700 where missing); RegistryUnusable when it is a symlink, not a folder, someone
    else's, or open to others."""
    if fcntl is None:
        raise RegistryUnusable("no fcntl on this system (Windows)")
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = os.lstat(path)
    except OSError as e:
        raise RegistryUnusable(f"cannot make the run registry {path} ({e.strerror or e})") from None
    if not stat.S_ISDIR(st.st_mode):
        raise RegistryUnusable(f"the run registry {path} is not a folder (a symlink or a file)")
    if st.st_uid != os.getuid():
        raise RegistryUnusable(f"the run registry {path} belongs to another user (uid {st.st_uid})")
    if st.st_mode & 0o077:                                # ours, but open to others (made by an older version)
        try:
            os.chmod(path, 0o700, follow_symlinks=False)
        except (OSError, NotImplementedError):
            raise RegistryUnusable(f"the run registry {path} is open to other users "
                                   f"(mode {stat.S_IMODE(st.st_mode):o})") from None
    return path


def _open_lock(path: Path, create: bool) -> int:
    """An fd of the lock file `path`, never through a symlink."""
    flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    return os.open(path, flags | (os.O_CREAT | os.O_EXCL if create else 0), 0o600)


def held_threads(registry: Path | None = None) -> tuple[int, int]:
    """(runs, threads they hold) among the processes registered in `registry` now, this process's
    own entry left out; the files of ended runs are removed."""
    registry = own_folder(Path(registry) if registry is not None else registry_dir())
    runs = held = 0
    for f in registry.glob("*.lock"):
        if f == Registration.path:
            continue
        try:
            fd = _open_lock(f, create=False)
        except OSError:
            continue                                       # removed meanwhile, or a symlink: not a run's
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:                                    # held: a run is training
            what = os.pread(fd, 32, 0).decode(errors="replace").strip()
            runs += 1
            held += int(what) if what.isdigit() else 1
        else:
            f.unlink(missing_ok=True)                      # free: its process has ended
        finally:
            os.close(fd)
    return runs, held


def rule_threads(registry: Path | None = None) -> int:
    """The rule: torch's default less the threads the other runs hold, at least 1."""
    return max(1, DEFAULT - held_threads(registry)[1])


@contextlib.contextmanager
def _decision_lock(folder: Path, wait_s: float = 2.0):
    """Held while a run counts the others and registers, so that two runs starting at once do not
    both count none.  Tried without blocking for up to `wait_s`, then gone on without."""
    fd = None
    try:
        fd = os.open(folder / ".decide", os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
        deadline = time.monotonic() + wait_s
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
    the machine).  Never blocks, never raises: where the registry cannot be used it says why
    once (`why_not`) and the process simply is not counted."""
    count, fd, path, why_not, threads = 0, None, None, None, None

    @classmethod
    def acquire(cls, threads: int | None, registry: Path | None = None) -> int:
        """Register this process as using `threads` threads, or (None) as many as the rule gives
        now; returns them.  A process already registered keeps the count it registered."""
        if cls.count == 0:
            cls.why_not, cls.threads = None, threads if threads is not None else DEFAULT
            try:
                folder = own_folder(Path(registry) if registry is not None else registry_dir())
                with _decision_lock(folder):
                    if threads is None:
                        cls.threads = rule_threads(folder)
                    cls._register(folder, cls.threads)
            except OSError as e:
                cls.why_not = str(e) if isinstance(e, RegistryUnusable) else f"cannot register the run ({e})"
                _say_once(cls.why_not)
        cls.count += 1
        return cls.threads if threads is None else threads

    @classmethod
    def _register(cls, folder: Path, threads: int) -> None:
        name = f"{os.getpid()}-{secrets.token_hex(4)}"
        tmp = folder / f".{name}.tmp"                      # not a *.lock until it is locked and written
        fd = _open_lock(tmp, create=True)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.pwrite(fd, str(int(threads)).encode(), 0)
            os.replace(tmp, folder / f"{name}.lock")
        except OSError:
            os.close(fd)
            tmp.unlink(missing_ok=True)
            raise
        cls.fd, cls.path = fd, folder / f"{name}.lock"

    @classmethod
    def release(cls) -> None:
        """Drop one of this process's runs; the last one removes its entry."""
        if cls.count <= 0:
            return
        cls.count -= 1
        if cls.count == 0 and cls.fd is not None:
            if cls.path is not None:
                cls.path.unlink(missing_ok=True)
            os.close(cls.fd)
            cls.fd = cls.path = None


class ThreadPolicy:
    """The threads of one run, decided when it starts: `threads` given (kept), the caller's
    choice (kept), or the rule's count (module docstring).  Use as a context manager around
    the training.  `describe()` is what run.json records."""

    def __init__(self, threads: int | None = None, registry: Path | None = None, resumed: bool = False):
        if threads is not None and threads < 1:
            raise ValueError(f"threads={threads} must be >= 1 (or None to share the cores with the other runs)")
        self.registry = registry
        if threads is not None:
            self.rule, self.given = ("kept on resume" if resumed else "given"), threads
        elif torch.get_num_threads() not in (DEFAULT, _last_set):
            self.rule, self.given = "set by the caller (torch.set_num_threads)", torch.get_num_threads()
        else:
            self.rule, self.given = "shared", None
        self.threads: int | None = None
        self.why_not: str | None = None

    @property
    def shared(self) -> bool:
        """True when the rule decides the count (no threads given, none set by the caller)."""
        return self.given is None

    def __enter__(self) -> "ThreadPolicy":
        self._before = torch.get_num_threads()
        n = Registration.acquire(self.given, self.registry)
        self.why_not = Registration.why_not
        self.threads = n
        if self.shared:
            _set(n)
        elif n != torch.get_num_threads():
            torch.set_num_threads(n)
        return self

    def __exit__(self, *exc) -> None:
        Registration.release()
        if self.shared:
            _set(self._before)                             # the process as it was before the run

    def describe(self) -> dict:
        """run.json's threads: the rule, why, the count (now = min = max) and torch's default."""
        why = {"given": "--threads (or Trainer(threads=...))",
               "kept on resume": "the count the run started with (state.pt), so that it computes as in one go",
               "shared": f"torch's default ({DEFAULT}, one per core) less the threads held by the other runs of "
                         "ha3c_teach on this machine, at least 1, decided when the run started "
                         "(docs/decisions.md D37)"}
        n = self.threads if self.threads is not None else torch.get_num_threads()
        d = {"rule": self.rule, "why": why.get(self.rule, "the caller set torch's threads before the run"),
             "now": n, "min": n, "max": n, "torch_default": DEFAULT}
        if self.why_not:
            d["registry"] = f"not used: {self.why_not}"
        return d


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
