"""The course as a student gets it, made once for a test run.

In a scratch folder: the wheel built from this checkout (`dist/`), installed alone with --no-deps
(`site/`, beside this environment's dependencies), the notebooks and solutions written by
`python -m ha3c_teach notebooks` into an empty folder (`course/`), and a Jupyter kernel named
`ha3c-wheel` (`jupyter/kernels/`) that imports only that wheel's ha3c_teach and runs torch on
another CPU kernel path than this machine's own (OTHER_PATH).

scripts/test.sh runs `python tests/wheelcourse.py DIR` before pytest, then nbval on DIR/course
with `--nbval-kernel-name ha3c-wheel` (JUPYTER_PATH=DIR/jupyter): so each notebook runs once,
outside the clone, from the wheel, and every output-checked cell must print on the other kernel
path what the committed notebook stores -- which was made on some CPU's own kernels.  A check that
leans on one CPU's last digits fails there, on any machine.  tests/conftest.py reuses DIR when
HA3C_WHEEL_DIR names it, else makes its own.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KERNEL = "ha3c-wheel"
OTHER_PATH = {"ATEN_CPU_CAPABILITY": "default", "DNNL_MAX_CPU_ISA": "AVX2"}


def environment(scratch: Path) -> dict:
    """What a process needs to see only the wheel's ha3c_teach, on the other kernel path."""
    return {"PYTHONPATH": str(Path(scratch) / "site"), "MPLBACKEND": "Agg", **OTHER_PATH}


def prepare(scratch: Path) -> Path:
    """Builds, installs and hands out the course into `scratch` (once: a `done` file marks it); returns the wheel."""
    scratch = Path(scratch)
    done = scratch / "done"
    if done.exists():
        return scratch / "dist" / done.read_text()
    scratch.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(ROOT / "build", ignore_errors=True)                  # no stale files of an older build
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                        str(scratch / "dist"), str(ROOT)], capture_output=True, text=True, timeout=600)
    if p.returncode:
        raise RuntimeError(f"building the wheel failed:\n{p.stderr[-3000:]}")
    wheel = next((scratch / "dist").glob("ha3c_teach-*.whl"))
    p = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(scratch / "site"),
                        str(wheel)], capture_output=True, text=True, timeout=600)
    if p.returncode:
        raise RuntimeError(f"installing the wheel failed:\n{p.stderr[-3000:]}")
    env = {**_clean_env(), **environment(scratch)}
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "notebooks", "course"], cwd=scratch, env=env,
                       capture_output=True, text=True, timeout=300)
    if p.returncode:
        raise RuntimeError(f"`ha3c_teach notebooks` failed:\n{p.stderr[-3000:]}")
    spec = scratch / "jupyter" / "kernels" / KERNEL
    spec.mkdir(parents=True, exist_ok=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "ha3c_teach from the wheel, default CPU kernels", "language": "python",
        "env": environment(scratch)}, indent=1))
    done.write_text(wheel.name)
    return wheel


def _clean_env() -> dict:
    env = dict(os.environ)
    env.pop("HA3C_FULL", None)
    return env


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python tests/wheelcourse.py SCRATCH_DIR")
    try:
        print(prepare(Path(sys.argv[1])).name)
    except RuntimeError as e:
        sys.exit(str(e))
