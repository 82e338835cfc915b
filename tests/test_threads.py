"""The thread rule (threads.py, D37): a run takes the cores the other runs of the package do not
hold, decided once when it starts and kept to its end and on resume; runs with threads of their
own keep them; ended runs stop counting.  The registry is never a condition: another user's
folder, a symlink, a taken lock, an unwritable folder or a system without fcntl give one line and
torch's default, and a failed start leaves nothing held."""
import json
import os
import subprocess
import sys
import threading

import pytest
import torch

from ha3c_teach import threads

# Another process's run, as threads.Registration writes it (a lock held, its threads inside),
# in plain Python so that it starts in milliseconds.
HOLD = ("import fcntl, os, sys; os.makedirs(sys.argv[1], mode=0o700, exist_ok=True); "
        "name = sys.argv[3] if len(sys.argv) > 3 else f'{os.getpid()}-x.lock'; "
        "fd = os.open(os.path.join(sys.argv[1], name), os.O_RDWR | os.O_CREAT, 0o600); "
        "fcntl.flock(fd, fcntl.LOCK_EX); os.pwrite(fd, sys.argv[2].encode(), 0); print('held', flush=True); sys.stdin.read()")
TINY = dict(cfg=None, steps=60)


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


def hold(registry, what="4", name=None):
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(registry), what] + ([name] if name else []),
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    return p


def release(p):
    p.stdin.close()
    p.wait(timeout=30)


def tiny_trainer(out=None, steps=60, **kw):
    from ha3c_teach.config import make_config
    from ha3c_teach.loop import Trainer
    cfg = make_config("td3", env_id="InvertedPendulum-v4", small=True, start_steps=20, batch_size=16, hidden_dim=8,
                      eval_freq=30, eval_episodes=1)
    return Trainer("InvertedPendulum-v4", cfg, steps=steps, out=out, progress=False, save_states=0, **kw)


# ------------------------------------------------------------------ the rule
def test_runs_are_counted_while_they_hold_their_lock_and_forgotten_after(registry):
    registry.mkdir(mode=0o700, parents=True)
    (registry / "12345-ab.lock").write_text("3")          # a run that died without cleaning up
    assert threads.held_threads(registry) == (0, 0)
    assert not (registry / "12345-ab.lock").exists()
    a, b = hold(registry, "1"), hold(registry, "3")
    try:
        assert threads.held_threads(registry) == (2, 4)
        assert threads.rule_threads(registry) == 1        # 4 cores, 4 held: at least 1
    finally:
        release(a)
    assert threads.held_threads(registry) == (1, 3) and threads.rule_threads(registry) == 1
    release(b)
    assert threads.held_threads(registry) == (0, 0) and threads.rule_threads(registry) == 4


def test_a_run_decides_its_threads_when_it_starts_and_keeps_them(registry):
    keeper = hold(registry, "1")                          # e.g. a sweep's run with --threads 1
    try:
        with threads.ThreadPolicy() as policy:
            assert policy.rule == "shared" and torch.get_num_threads() == 3
            other = hold(registry, "2")                   # a run arriving later changes nothing here
            release(other)
            assert torch.get_num_threads() == 3
            d = policy.describe()
    finally:
        release(keeper)
    assert (d["rule"], d["now"], d["min"], d["max"]) == ("shared", 3, 3, 3) and "registry" not in d
    assert threads.held_threads(registry) == (0, 0)       # its own lock is gone with the run
    assert torch.get_num_threads() == 4                   # and the process is as before


def test_given_threads_are_kept_and_a_callers_choice_is_respected(registry):
    other = hold(registry)
    try:
        with threads.ThreadPolicy(3) as policy:
            assert torch.get_num_threads() == 3 and policy.rule == "given"
            assert threads.held_threads(registry) == (1, 4)      # its own entry is left out of its count
        torch.set_num_threads(1)                          # as the notebooks do, before training
        with threads.ThreadPolicy() as policy:
            assert torch.get_num_threads() == 1 and policy.rule.startswith("set by the caller")
    finally:
        release(other)
    with pytest.raises(ValueError, match="threads=0"):
        threads.ThreadPolicy(0)


def test_two_runs_of_one_process_are_one_registration(registry):
    with threads.ThreadPolicy() as a, threads.ThreadPolicy() as b:
        assert a.threads == b.threads == 4 and len(list(registry.glob("*.lock"))) == 1
    assert not list(registry.glob("*.lock"))


def test_the_count_never_changes_during_a_run_and_is_kept_on_resume(registry, tmp_path):
    """Determinism: the threads split float sums, so a count that moved mid-run would change results."""
    from ha3c_teach.loop import Trainer
    trainer = tiny_trainer(out=tmp_path / "run", steps=60)
    seen, others = set(), []
    real = trainer.advance

    def advance():
        seen.add(torch.get_num_threads())
        if trainer.t == 30 and not others:
            others.append(hold(registry, "2"))            # a run arrives in the middle
        return real()
    trainer.advance = advance
    try:
        trainer.run()
    finally:
        for p in others:
            release(p)
    assert seen == {4}
    rec = json.loads((tmp_path / "run" / "run.json").read_text())["threads"]
    assert (rec["now"], rec["min"], rec["max"]) == (4, 4, 4)
    keeper = hold(registry, "3")                          # on resume the machine is busier: the count is kept
    try:
        again = Trainer.resume(tmp_path / "run", steps=90, progress=False, save_states=0)
        again.run()
    finally:
        release(keeper)
    rec = json.loads((tmp_path / "run" / "run.json").read_text())["threads"]
    assert (rec["rule"], rec["now"]) == ("kept on resume", 4)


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


def test_our_open_folder_is_closed_and_a_symlinked_folder_is_not_used(registry, tmp_path):
    registry.mkdir(mode=0o700, parents=True)
    os.chmod(registry, 0o777)                             # our own, left open by an older version: closed
    assert threads.own_folder(registry) == registry and (registry.stat().st_mode & 0o777) == 0o700
    target = tmp_path / "elsewhere"
    target.mkdir(mode=0o700)
    link = tmp_path / "link"
    link.symlink_to(target)
    with pytest.raises(threads.RegistryUnusable, match="not a folder"):
        threads.own_folder(link)


def test_a_symlinked_lock_file_is_never_followed(registry, tmp_path):
    registry.mkdir(mode=0o700, parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (registry / f"{os.getpid()}.lock").symlink_to(victim)          # the old name of this process's file
    (registry / f"{os.getpid()}-planted.lock").symlink_to(victim)
    with threads.ThreadPolicy():
        assert threads.held_threads(registry) == (0, 0)            # a symlink is no run
    assert victim.read_text() == "precious"
    assert victim.exists()
    fd = None
    with pytest.raises(OSError):
        fd = threads._open_lock(registry / f"{os.getpid()}-planted.lock", create=False)
    assert fd is None


def test_a_taken_lock_never_blocks_the_start(registry):
    """Two processes with one PID (containers sharing /tmp): the other's file must not stall this one."""
    other = hold(registry, "2", name=f"{os.getpid()}.lock")
    done = []
    try:
        worker = threading.Thread(target=lambda: done.append(threads.ThreadPolicy().__enter__()), daemon=True)
        worker.start()
        worker.join(timeout=20)
        assert done, "ThreadPolicy blocked on another process's lock"
        assert done[0].threads == 2
        done[0].__exit__(None, None, None)
    finally:
        release(other)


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
    assert main(common + ["--out", str(tmp_path / "shared")]) == 0
    assert main(common + ["--threads", "1", "--out", str(tmp_path / "given")]) == 0
    shared = json.loads((tmp_path / "shared" / "run.json").read_text())["threads"]
    given = json.loads((tmp_path / "given" / "run.json").read_text())["threads"]
    assert shared["rule"] == "shared" and shared["now"] == 4 and "decided when the run started" in shared["why"]
    assert given["rule"] == "given" and given["now"] == 1 and "--threads" in given["why"]


def test_make_agent_follows_the_same_rule(registry):
    from ha3c_teach.model_io import make_agent
    other = hold(registry, "2")
    try:
        make_agent("InvertedPendulum-v4", "td3", hidden_dim=8)
        assert torch.get_num_threads() == 2
    finally:
        release(other)
