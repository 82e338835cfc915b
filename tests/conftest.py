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


@pytest.fixture(scope="session")
def built_wheel(tmp_path_factory):
    """(the wheel built from this checkout, a folder where it is installed with --no-deps), made once
    for all xdist workers: pip builds in the source tree (build/, *.egg-info), so two builds at once
    would collide; the first worker builds under a lock, the others reuse it."""
    import subprocess
    import sys
    from pathlib import Path
    from filelock import FileLock
    root = Path(__file__).resolve().parent.parent
    shared = tmp_path_factory.getbasetemp().parent / "built_wheel"      # one folder for all workers of this run
    shared.mkdir(exist_ok=True)
    with FileLock(str(shared / ".lock")):
        done = shared / "done"
        if not done.exists():
            import shutil
            shutil.rmtree(root / "build", ignore_errors=True)            # no stale files of an older build
            p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                                str(shared / "dist"), str(root)], capture_output=True, text=True, timeout=600)
            assert p.returncode == 0, p.stderr[-3000:]
            wheel = next((shared / "dist").glob("ha3c_teach-*.whl"))
            p = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                                str(shared / "site"), str(wheel)], capture_output=True, text=True, timeout=600)
            assert p.returncode == 0, p.stderr[-3000:]
            done.write_text(wheel.name)
        return shared / "dist" / done.read_text(), shared / "site"
