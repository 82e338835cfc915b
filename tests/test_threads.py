"""The thread rule (threads.py, D41): a run shares the cores with the other runs of the package and decides
again while it trains (a run alone takes every core, gives one back when another arrives, takes it again when
that one ends), which is safe because the count does not change what an update computes; runs with threads of
their own keep them, on resume too; ended runs stop counting; the process's threads are restored when its last
run ends.  The registry trusts only this user's files: another user's entry, a folder that was open to others,
a count that is not plain digits, a symlink are never believed; a folder it cannot use gives one line and
torch's default, and a failed start leaves nothing held."""
import errno
import fcntl
import json
import os
import stat
import subprocess
import sys
import tempfile
import threading
import time

import pytest
import torch

from ha3c_teach import threads

# Another process's registration: threads.py's own Registration, in a process of its own.  torch is stood in
# for (this process computes nothing), so that it starts in milliseconds on a busy machine.
HOLDER = """
import importlib.util, sys, types
sys.modules['torch'] = types.SimpleNamespace(get_num_threads=lambda: 1, set_num_threads=lambda n: None)
spec = importlib.util.spec_from_file_location('threads_copy', sys.argv[1])
t = importlib.util.module_from_spec(spec); spec.loader.exec_module(t)
t.REGISTRY, t.DEFAULT, t.RECHECK_S = sys.argv[2], int(sys.argv[3]), 0.0
print(t.Registration.acquire(None if sys.argv[4] == 'shared' else int(sys.argv[4])), flush=True)
for line in sys.stdin:                         # each line: decide again, print the count
    print(t.Registration.refresh(), flush=True)
t.Registration.release()
"""
OTHER_UID = 12345


@pytest.fixture
def registry(tmp_path, monkeypatch):
    monkeypatch.setattr(threads, "REGISTRY", tmp_path / "runs")
    monkeypatch.setattr(threads, "DEFAULT", 4)           # as on a 4-core machine, whatever this one has
    monkeypatch.setattr(threads, "_warned", set())
    before = torch.get_num_threads()
    torch.set_num_threads(4)                              # torch's "default" there: no caller's choice
    yield tmp_path / "runs"
    torch.set_num_threads(before)
    assert threads.Registration.count == 0, "a test left this process registered"


class Holder:
    """A real registration in another process: `Holder(registry, "shared")` or `Holder(registry, 1)`."""

    def __init__(self, registry, what, default=None):
        self.p = subprocess.Popen([sys.executable, "-c", HOLDER, threads.__file__, str(registry),
                                   str(default or threads.DEFAULT), str(what)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.threads = int(self.p.stdout.readline())

    def refresh(self) -> int:
        self.p.stdin.write("\n")
        self.p.stdin.flush()
        self.threads = int(self.p.stdout.readline())
        return self.threads

    def end(self):
        self.p.stdin.close()
        assert self.p.wait(timeout=60) == 0


def planted(registry, text, locked=True, owner=None):
    """A *.lock file holding `text` (locked by this test through an fd of its own: flock locks of two open files
    conflict, in one process too); returns (path, fd or None)."""
    registry.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = registry / f"9{len(list(registry.iterdir()))}-planted.lock"
    path.write_bytes(text.encode())
    if owner is not None:
        os.chown(path, owner, owner)
    fd = None
    if locked:
        fd = os.open(path, os.O_RDONLY)
        fcntl.flock(fd, fcntl.LOCK_EX)
    return path, fd


def tiny_trainer(out=None, steps=60, **kw):
    from ha3c_teach.config import make_config
    from ha3c_teach.loop import Trainer
    cfg = make_config("td3", env_id="InvertedPendulum-v4", small=True, start_steps=20, batch_size=16, hidden_dim=8,
                      eval_freq=30, eval_episodes=1)
    return Trainer("InvertedPendulum-v4", cfg, steps=steps, out=out, progress=False, save_states=0, **kw)


root_only = pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0,
                               reason="a file of another user can be made by root only")


# ------------------------------------------------------------------ the rule
def test_real_registrations_of_other_processes_are_counted_and_forgotten_when_they_end(registry):
    stale, _ = planted(registry, "3", locked=False)       # a run that died without cleaning up
    assert threads.held_threads(registry) == (0, 0) and not stale.exists()
    fixed = Holder(registry, 1)                          # e.g. a sweep's run with --threads 1
    sharing = Holder(registry, "shared")
    try:
        assert (fixed.threads, sharing.threads) == (1, 3)    # 4 cores less the fixed one, shared by one run
        assert threads.held_threads(registry) == (2, 4)
        assert threads.rule_threads(registry) == 1           # (4 - 1) // 2 sharing runs
    finally:
        fixed.end()
    assert sharing.refresh() == 4 and threads.held_threads(registry) == (1, 4)
    assert threads.rule_threads(registry) == 2               # 4 // 2
    sharing.end()
    assert threads.held_threads(registry) == (0, 0) and threads.rule_threads(registry) == 4


def test_a_sharing_run_gives_threads_back_when_another_arrives_and_takes_them_again_after(registry, monkeypatch):
    monkeypatch.setattr(threads, "RECHECK_S", 0.0)
    with threads.ThreadPolicy() as policy:
        assert policy.rule == "shared" and torch.get_num_threads() == 4 and policy.tick(5) == 4
        other = Holder(registry, "shared")               # the second run takes half
        assert other.threads == 2
        assert policy.tick(10) == 2 and torch.get_num_threads() == 2   # the first gives two back
        assert other.refresh() == 2                                  # and the second sees it keeps 2
        other.end()
        assert policy.tick(20) == 4 and torch.get_num_threads() == 4   # alone again: every core
        d = policy.describe()
    assert policy.changes == [[10, 2], [20, 4]]
    assert (d["rule"], d["now"], d["min"], d["max"]) == ("shared", 4, 2, 4) and "decided again" in d["why"]
    assert threads.held_threads(registry) == (0, 0)


def test_the_count_is_decided_again_only_every_recheck_s(registry, monkeypatch):
    monkeypatch.setattr(threads, "RECHECK_S", 3600.0)
    with threads.ThreadPolicy() as policy:
        other = Holder(registry, "shared")
        try:
            assert policy.tick(10) == 4 and not policy.changes
        finally:
            other.end()


def test_a_family_whose_results_depend_on_the_count_decides_once_and_keeps_it(registry, monkeypatch, tmp_path):
    from ha3c_teach.config import make_config
    monkeypatch.setattr(threads, "RECHECK_S", 0.0)
    assert not threads.count_may_move(make_config("sac")) and threads.count_may_move(make_config("no_aug"))
    with threads.ThreadPolicy(moves=False) as policy:
        assert policy.threads == 4 and policy.rule == "shared" and "kept" in policy.describe()["why"]
        other = Holder(registry, "shared")
        try:
            assert other.threads == 1                     # it counts as a run with 4 of its own: (4 - 4), at least 1
            assert policy.tick(10) == 4 and not policy.changes
        finally:
            other.end()


def _weights_after_updates(schedules, preset="ha3c", updates=6):
    """For each schedule: sha256 of every tensor of a `preset` agent (Hopper's sizes, batch 256) after `updates`
    updates from one start, the threads set before each update from the schedule in turn."""
    import copy
    import hashlib
    import ha3c_teach as pkg
    from ha3c_teach import thread_probe
    from ha3c_teach.lab import bench
    torch.manual_seed(0)
    agent, rb = bench._agent_and_replay(pkg, preset, 256, torch.device("cpu"), "off")
    start = copy.deepcopy((agent.state_dict(), rb.state_dict()))
    before, out = torch.get_num_threads(), []
    for schedule in schedules:
        agent.load_state_dict(start[0])
        rb.load_state_dict(start[1])
        try:
            for i in range(updates):
                torch.set_num_threads(schedule[i % len(schedule)])
                agent.train_step(rb)
        finally:
            torch.set_num_threads(before)
        out.append(hashlib.sha256(b"".join(thread_probe.state_bytes(agent))).hexdigest())
    return out


@pytest.mark.parametrize("preset", ["ha3c", "td7", "td3_ofe"])
def test_a_count_moves_only_where_this_cpu_computes_the_update_with_the_same_bits_at_every_count(preset):
    """What lets the count move during a run: where the probe (thread_probe.py) finds the same bits at 1 thread and
    at torch's default, a comparison of its own (bench's sizes, six updates, the count switched between updates)
    finds them too, here and with torch's plain kernels; where it does not, the run decides its count once.  The
    verdict is this CPU's, so the test holds on any CPU."""
    from ha3c_teach import thread_probe
    from ha3c_teach.config import make_config
    cfg = make_config(preset, env_id="Hopper-v4")
    if not (threads.count_may_move(cfg) and thread_probe.same_bits_at_every_count(cfg, 11, 3)):
        pytest.skip(f"this CPU computes {preset}'s update with other bits at another count: its runs decide once")
    hashes = _weights_after_updates([[1], [2], [2, 1, 1]], preset)
    assert len(set(hashes)) == 1, f"the probe missed that the thread count changes {preset}'s update"
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import test_threads as t; "
            "from ha3c_teach import thread_probe as p, make_config as m; "
            f"same = p.same_bits_at_every_count(m({preset!r}, env_id='Hopper-v4'), 11, 3); "
            f"print(t.torch.backends.cpu.get_cpu_capability(), same, *(t._weights_after_updates([[1], [2], [2, 1]], "
            f"{preset!r}) if same else []))")
    p = subprocess.run([sys.executable, "-c", code, os.path.dirname(__file__)], capture_output=True, text=True,
                       timeout=600, env=dict(os.environ, ATEN_CPU_CAPABILITY="default"))
    capability, same, *plain = p.stdout.split() or ["none", "none"]
    assert capability == "DEFAULT" and same in ("True", "False"), p.stdout + p.stderr[-2000:]
    assert same == "False" or (len(plain) == 3 and len(set(plain)) == 1), p.stdout


@pytest.mark.parametrize("preset,state_dim,action_dim,sizes", [
    ("ha3c", 24, 6, dict(small=True, hidden_dim=32, zs_dim=16, conv_channels=8, batch_size=16)),   # walker-run's
    ("td7", 24, 6, {}),
    ("ha3c", 11, 3, {}),                                                                           # Hopper's
])
def test_the_probes_verdict_holds_over_many_updates(preset, state_dim, action_dim, sizes, monkeypatch):
    """The probe runs every branch of the update (two actor updates, `thread_probe.updates`): its verdict at 1
    thread and torch's default is the one that twelve updates give.  With two updates it missed HA3C's actor
    (policy_freq 3) and let a walker-run run's count move although its evaluations then differed."""
    from ha3c_teach import thread_probe
    from ha3c_teach.config import make_config
    if threads.DEFAULT <= 1:
        pytest.skip("torch's default is one thread here: a count cannot move")
    cfg = make_config(preset, env_id="Hopper-v4", **sizes)
    assert thread_probe.updates(cfg) >= 2 * cfg.policy_freq
    thread_probe._same_bits.cache_clear()
    verdict = thread_probe.same_bits_at_every_count(cfg, state_dim, action_dim)
    monkeypatch.setattr(thread_probe, "updates", lambda cfg: 12)
    one, many = thread_probe.weights_after(cfg, state_dim, action_dim, [1, threads.DEFAULT])
    same = one == many
    assert verdict == same, f"the probe says {verdict}, twelve updates say {same}"


def test_the_probe_finds_the_bits_that_differ(monkeypatch):
    """The probe's comparison can fail: a kernel that adds in another order at another count is caught."""
    from ha3c_teach import thread_probe
    from ha3c_teach.config import make_config
    real = torch.nn.functional.linear

    def linear_by_count(x, w, b=None):              # a sum whose rounding depends on the thread count
        y = real(x, w, b)
        return y + 1e-7 * (torch.get_num_threads() - 1) * y.detach()
    monkeypatch.setattr(torch.nn.functional, "linear", linear_by_count)
    monkeypatch.setattr(threads, "DEFAULT", 2)
    thread_probe._same_bits.cache_clear()
    try:
        assert not thread_probe.same_bits_at_every_count(make_config("td3", env_id="Hopper-v4", hidden_dim=16), 11, 3)
    finally:
        thread_probe._same_bits.cache_clear()


def test_a_run_whose_count_moves_computes_as_one_that_kept_it_and_records_the_moves(registry, tmp_path, monkeypatch):
    monkeypatch.setattr(threads, "RECHECK_S", 0.0)
    from ha3c_teach.loop import Trainer
    from ha3c_teach.thread_probe import same_bits_at_every_count
    kept = tiny_trainer(out=tmp_path / "kept", threads=4)
    if not same_bits_at_every_count(kept.cfg, kept.agent.state_dim, kept.agent.action_dim):
        pytest.skip("this CPU computes the tiny td3's update with other bits at another count: it decides once")
    kept.run()
    moved = tiny_trainer(out=tmp_path / "moved")
    others, real = [], moved.advance

    def advance():
        if moved.t == 30 and not others:
            others.append(Holder(registry, "shared"))    # a run arrives in the middle
        if moved.t == 45 and len(others) == 1:
            others[0].end()                              # and ends
            others.append(None)
        return real()
    moved.advance = advance
    moved.run()
    for a, b in zip(kept.agent.actor.parameters(), moved.agent.actor.parameters()):
        assert torch.equal(a, b)
    seg = json.loads((tmp_path / "moved" / "run.json").read_text())["segments"][-1]
    assert seg["threads"] == 4 and seg["thread_changes"] == [[30, 2], [45, 4]]
    assert "thread_changes" not in json.loads((tmp_path / "kept" / "run.json").read_text())["segments"][-1]
    again = Trainer.resume(tmp_path / "moved", steps=80, progress=False, save_states=0)
    assert again.threads is None and not again.threads_resumed          # a sharing run shares again
    again.run()
    assert json.loads((tmp_path / "moved" / "run.json").read_text())["threads"]["rule"] == "shared"


def test_a_count_of_its_own_is_kept_on_resume_and_another_is_refused_unless_overridden(registry, tmp_path, capsys):
    from ha3c_teach.lab.cli import main
    from ha3c_teach.loop import Trainer
    tiny_trainer(out=tmp_path / "run", steps=40, threads=1).run()
    assert Trainer.resume(tmp_path / "run", steps=50).threads == 1
    with pytest.raises(ValueError, match="--threads 2: this run keeps the 1 threads it started with.*--threads-override"):
        Trainer.resume(tmp_path / "run", steps=50, threads=2)
    before = (tmp_path / "run" / "run.json").read_bytes()
    assert main(["train", "--resume", str(tmp_path / "run"), "--steps", "50", "--threads", "2", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--threads-override" in err[0]
    assert (tmp_path / "run" / "run.json").read_bytes() == before                # nothing written
    assert main(["train", "--resume", str(tmp_path / "run"), "--steps", "50", "--threads", "2", "--no-progress",
                 "--threads-override", "--save-states", "0"]) == 0
    rec = json.loads((tmp_path / "run" / "run.json").read_text())
    assert rec["threads"]["rule"] == "given" and rec["threads"]["now"] == 2 and rec["steps_done"] == 50


def test_given_threads_are_kept_and_a_callers_choice_is_respected(registry):
    other = Holder(registry, 4)
    try:
        with threads.ThreadPolicy(3) as policy:
            assert torch.get_num_threads() == 3 and policy.rule == "given"
            assert threads.held_threads(registry) == (1, 4)      # its own entry is left out of its count
        torch.set_num_threads(1)                          # as the notebooks do, before training
        with threads.ThreadPolicy() as policy:
            assert torch.get_num_threads() == 1 and policy.rule.startswith("set by the caller")
            assert policy.tick(10) == 1 and not policy.changes
    finally:
        other.end()
    with pytest.raises(ValueError, match="threads=0"):
        threads.ThreadPolicy(0)


def test_threads_are_restored_when_the_process_s_last_run_ends_not_its_first(registry):
    other = Holder(registry, 2)
    try:
        a, b = threads.ThreadPolicy(), threads.ThreadPolicy()      # two seeds of one process
        a.__enter__(), b.__enter__()
        assert torch.get_num_threads() == 2 and len(list(registry.glob("*.lock"))) == 2
        a.__exit__(None, None, None)                               # the first seed ends
        assert torch.get_num_threads() == 2 and threads.held_threads(registry) == (1, 2)
        b.__exit__(None, None, None)
        assert torch.get_num_threads() == 4                        # as before the first run
    finally:
        other.end()
    with threads.ThreadPolicy(1, resumed=True):                    # a resumed run with a count of its own
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 4
    assert threads.ThreadPolicy().rule == "shared"                 # the next default run is not "the caller's"


def test_the_start_waits_for_another_run_s_decision_at_most_decide_wait_s(registry, monkeypatch):
    registry.mkdir(mode=0o700, parents=True)
    fd = os.open(registry / ".decide", os.O_RDWR | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)                        # another run is deciding...

    held = []

    def other_decides():
        time.sleep(0.5)
        held.append(planted(registry, "2 shared")[1])     # ...registers as sharing, then lets go
        os.close(fd)
    monkeypatch.setattr(threads, "DECIDE_WAIT_S", 10.0)
    helper = threading.Thread(target=other_decides)
    helper.start()
    t0 = time.monotonic()
    with threads.ThreadPolicy() as policy:
        waited = time.monotonic() - t0
        assert policy.threads == 2, "the start did not wait for the other run's decision"
    helper.join()
    os.close(held[0])
    assert 0.4 < waited < 8
    fd2 = os.open(registry / ".decide", os.O_RDWR)
    fcntl.flock(fd2, fcntl.LOCK_EX)                       # a decision that never ends: gone on without, in time
    monkeypatch.setattr(threads, "DECIDE_WAIT_S", 0.3)
    try:
        t0 = time.monotonic()
        with threads.ThreadPolicy():
            assert 0.25 < time.monotonic() - t0 < 5
    finally:
        os.close(fd2)


# ------------------------------------------------------- only this user's files are believed
@root_only
def test_another_users_entry_in_our_folder_is_neither_believed_nor_removed(registry):
    path, fd = planted(registry, "64", owner=OTHER_UID)
    try:
        assert threads.held_threads(registry) == (0, 0)
        with threads.ThreadPolicy() as policy:
            assert policy.threads == 4
    finally:
        os.close(fd)
    assert threads.held_threads(registry) == (0, 0) and path.exists()      # unlocked, still not ours to remove


def test_a_folder_that_was_open_to_others_is_closed_and_emptied_unread(registry, capsys):
    path, fd = planted(registry, "64", owner=OTHER_UID if os.getuid() == 0 else None)
    os.symlink("/etc/passwd", registry / "1-x.lock")
    os.chmod(registry, 0o777)                             # as an older version left it: anyone could plant files
    try:
        with threads.ThreadPolicy() as policy:
            assert policy.threads == 4 and torch.get_num_threads() == 4     # "64" made it 1 thread
            assert [p.name for p in registry.glob("*.lock")] == [threads.Registration.path.name]
    finally:
        os.close(fd)
    assert stat.S_IMODE(registry.stat().st_mode) == 0o700 and os.path.exists("/etc/passwd")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "open to other users" in err[0] and "removed unread" in err[0]


@pytest.mark.parametrize("text", ["²", "٣", "64abc", "", "0", " 2 shared x", "99999"])
def test_a_count_that_is_not_plain_digits_counts_as_one_thread_and_never_raises(registry, text):
    _, fd = planted(registry, text)
    try:
        assert threads.held_threads(registry) == (1, 1)
        with threads.ThreadPolicy() as policy:
            assert policy.threads == 3                    # 4 cores less the 1 it counts as
    finally:
        os.close(fd)


def test_a_symlinked_folder_is_not_used_and_a_symlinked_lock_file_is_never_followed(registry, tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir(mode=0o700)
    link = tmp_path / "link"
    link.symlink_to(target)
    with pytest.raises(threads.RegistryUnusable, match="not a folder"):
        threads.own_folder(link)
    registry.mkdir(mode=0o700, parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (registry / f"{os.getpid()}-planted.lock").symlink_to(victim)
    with threads.ThreadPolicy():
        assert threads.held_threads(registry) == (0, 0)            # a symlink is no run
    assert victim.read_text() == "precious"
    with pytest.raises(OSError) as e:
        threads._open_lock(registry / f"{os.getpid()}-planted.lock", create=False)
    assert e.value.errno == errno.ELOOP


def test_an_xdg_runtime_dir_this_user_cannot_write_into_falls_back_to_the_temp_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(threads, "REGISTRY", None)
    mine = tmp_path / "mine"
    mine.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(mine))
    assert threads.registry_dir().parent == mine
    closed = tmp_path / "closed"                          # e.g. another user's /run/user/N after su
    closed.mkdir(mode=0o500)
    if os.getuid() == 0:
        os.chown(closed, OTHER_UID, OTHER_UID)            # root writes anywhere: the folder is another user's
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(closed))
    assert threads.registry_dir().parent == __import__("pathlib").Path(tempfile.gettempdir())


# ------------------------------------------------------- a registry that cannot be used
def test_another_users_folder_is_not_used(registry, monkeypatch, capsys):
    registry.mkdir(mode=0o700, parents=True)
    real = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: real + 1)   # the folder now belongs to someone else
    with threads.ThreadPolicy() as policy:
        assert torch.get_num_threads() == 4
    assert not list(registry.iterdir())                   # nothing written into it
    assert "another user" in policy.describe()["registry"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another user" in err[0] and "torch's default" in err[0]


def test_an_unwritable_registry_does_not_stop_training(registry, tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")                                # mkdir under a file fails, for root too
    monkeypatch.setattr(threads, "REGISTRY", blocker / "runs")
    trainer = tiny_trainer(steps=40)
    trainer.run()
    assert trainer.t == 40 and threads.Registration.count == 0
    assert trainer.info(final=True)["threads"]["registry"].startswith("not used: cannot make the run registry")
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("threads:")]
    assert len(err) == 1


def test_without_fcntl_the_package_imports_and_trains(registry, monkeypatch, capsys):
    monkeypatch.setattr(threads, "fcntl", None)           # as on Windows
    trainer = tiny_trainer(steps=40)
    trainer.run()
    assert trainer.t == 40 and "no fcntl" in trainer.info(final=True)["threads"]["registry"]
    from ha3c_teach.model_io import make_agent
    make_agent("InvertedPendulum-v4", "td3", hidden_dim=8)
    code = ("import sys; sys.modules['fcntl'] = None; import ha3c_teach.threads as t, ha3c_teach.loop, "
            "ha3c_teach.model_io; assert t.fcntl is None; print('ok')")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.stdout.strip() == "ok", p.stderr[-2000:]


def test_a_failed_start_leaves_nothing_held(registry, tmp_path):
    from ha3c_teach.lab.multiseed import train_seeds
    trainer = tiny_trainer(out=tmp_path / "a")

    def boom():
        raise RuntimeError("env broke at reset")
    trainer._start_episode = boom
    with pytest.raises(RuntimeError, match="env broke"):
        trainer.run()
    assert threads.Registration.count == 0 and not list(registry.glob("*.lock"))
    good, bad = tiny_trainer(out=tmp_path / "b"), tiny_trainer(out=tmp_path / "c")
    bad._start_episode = boom
    with pytest.raises(RuntimeError, match="env broke"):
        train_seeds([good, bad], progress=False)
    assert threads.Registration.count == 0 and not list(registry.glob("*.lock"))


# ------------------------------------------------------------- where runs record it
def test_train_records_the_threads_it_used_and_why(registry, tmp_path):
    from ha3c_teach.lab.cli import main
    common = ["train", "--algo", "td3", "--env", "InvertedPendulum-v4", "--no-progress", "--save-states", "0",
              "--small", "--steps", "20", "--hidden-dim", "8"]
    assert main(common + ["--threads", "1", "--out", str(tmp_path / "given")]) == 0
    assert main(common + ["--out", str(tmp_path / "shared")]) == 0      # after a given run: shares again
    shared = json.loads((tmp_path / "shared" / "run.json").read_text())["threads"]
    given = json.loads((tmp_path / "given" / "run.json").read_text())["threads"]
    assert shared["rule"] == "shared" and shared["now"] == 4 and "decided again" in shared["why"]
    assert given["rule"] == "given" and given["now"] == 1 and "--threads" in given["why"]


def test_make_agent_follows_the_same_rule(registry):
    from ha3c_teach.model_io import make_agent
    other = Holder(registry, "shared")
    try:
        make_agent("InvertedPendulum-v4", "td3", hidden_dim=8)
        assert torch.get_num_threads() == 2
    finally:
        other.end()


def test_a_command_run_in_process_leaves_the_callers_threads(tmp_path):
    """`cli.main(['train', ..., '--threads', N])` inside a process (a notebook, a test) gives the process back
    its threads and its caller's choice: a later run in it keeps the caller's count instead of sharing by the
    rule, whose count follows the machine's other runs (two such runs of one config then differ in the bits
    wherever the count changes them, as TD3+OFE's batch norm does)."""
    from ha3c_teach.lab.cli import main
    torch.set_num_threads(1)
    small = ["--env", "Pendulum-v1", "--algo", "td3", "--steps", "30", "--small", "--start-steps", "10",
             "--hidden-dim", "8", "--no-progress", "--save-states", "0"]
    assert main(["train", *small, "--threads", "2", "--out", str(tmp_path / "t")]) == 0
    assert json.loads((tmp_path / "t" / "run.json").read_text())["torch_threads"] == 2
    assert torch.get_num_threads() == 1
    assert threads.ThreadPolicy().rule == "set by the caller (torch.set_num_threads)"
