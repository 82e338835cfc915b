"""Unit tests use tiny networks: one torch thread is faster for them than several, and it
keeps timings sane when other processes share the cores."""
import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(autouse=True)
def callers_thread(one_torch_thread):
    """Each test starts on one thread that the caller chose: a test that left the package's own count
    behind (`train --threads N` in-process, `threads.apply_shared`) would hand the next test of its
    worker a sharing run, whose count then follows the other worker's runs and the machine's
    (ha3c_teach/threads.py)."""
    from ha3c_teach import threads
    threads._last_set = None
    torch.set_num_threads(1)
    yield


def _run_dir(tmp_path_factory):
    """The folder of this test run, shared by its xdist workers (each worker's base folder is popen-gwN inside it)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if base.name.startswith("popen-gw") else base


@pytest.fixture(scope="session")
def built_wheel(tmp_path_factory):
    """(the wheel built from this checkout, the scratch folder of tests/wheelcourse.py: site/ holds it
    installed with --no-deps, course/ the notebooks it hands out).  scripts/test.sh makes that folder
    before pytest starts and names it in HA3C_WHEEL_DIR; otherwise it is made here, once for all xdist
    workers: pip builds in the source tree (build/, *.egg-info), so the first worker builds under a
    lock and the others reuse it."""
    import os
    from pathlib import Path
    from filelock import FileLock
    import wheelcourse
    given = os.environ.get("HA3C_WHEEL_DIR")
    scratch = Path(given) if given else _run_dir(tmp_path_factory) / "built_wheel"
    scratch.mkdir(parents=True, exist_ok=True)
    with FileLock(str(scratch / ".lock")):
        try:
            return wheelcourse.prepare(scratch), scratch
        except RuntimeError as e:
            pytest.fail(str(e))


@pytest.fixture(scope="session")
def built_site(tmp_path_factory):
    """site/_build/html (or $HA3C_SITE_HTML): built by `bash scripts/site.sh` (warnings are errors) when it has
    no index.html -- scripts/test.sh removes it first, so the suite reads the site this checkout builds, built
    while the other worker runs other tests.  Once for all xdist workers, under a lock; a failed build fails
    every test that reads the site, with the build's warnings."""
    import os
    import subprocess
    from pathlib import Path
    from filelock import FileLock
    root = Path(__file__).resolve().parent.parent
    html = Path(os.environ.get("HA3C_SITE_HTML", root / "site" / "_build" / "html"))
    shared = _run_dir(tmp_path_factory)
    with FileLock(str(shared / ".built_site.lock")):
        failed = shared / "built_site_failed"
        if not failed.exists() and not (html / "index.html").exists():
            p = subprocess.run(["bash", str(root / "scripts" / "site.sh")], cwd=root, capture_output=True, text=True,
                               timeout=1800)
            if p.returncode:
                failed.write_text(f"bash scripts/site.sh failed (exit {p.returncode}):\n{(p.stdout + p.stderr)[-6000:]}")
        if failed.exists():
            pytest.fail(failed.read_text(), pytrace=False)
    return html
