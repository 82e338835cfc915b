"""The course outside a clone, on a second kernel path.

The built wheel is installed with --no-deps into a scratch folder beside this environment's
dependencies; `python -m ha3c_teach notebooks DIR` writes the course into an empty folder; each
notebook then runs there top to bottom (its small budget) and each solution file through its
checkers, with no clone on sys.path -- and with torch forced onto another CPU kernel path
(ATEN_CPU_CAPABILITY=default, DNNL_MAX_CPU_ISA=AVX2).  Every output-checked cell must print what
the committed notebook stores, which the nbval pass got on this machine's own kernels: a check
that leans on the last digits of one CPU fails here, on any machine.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from nbcells import is_checked, output_text

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb"))
OTHER_PATH = {"ATEN_CPU_CAPABILITY": "default", "DNNL_MAX_CPU_ISA": "AVX2"}
# Runs one notebook in its folder with nbclient (the kernel inherits this process's environment).
EXECUTE = """
import sys, nbformat
from nbclient import NotebookClient
path, out = sys.argv[1], sys.argv[2]
nb = nbformat.read(path, as_version=4)
NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": sys.argv[3]}}).execute()
nbformat.write(nb, out)
"""


@pytest.fixture(scope="session")
def installed(built_wheel):
    """(environment, scratch target, wheel) with only the wheel's ha3c_teach importable, on another kernel path."""
    wheel, target = built_wheel
    env = dict(os.environ, PYTHONPATH=str(target), MPLBACKEND="Agg", **OTHER_PATH)
    env.pop("HA3C_FULL", None)
    return env, target, wheel


@pytest.fixture(scope="session")
def handout(installed, tmp_path_factory):
    env, target, _ = installed
    room = tmp_path_factory.mktemp("classroom")                   # an empty folder, far from the clone
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "notebooks", "course"], cwd=room, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    where = subprocess.run([sys.executable, "-c", "import ha3c_teach, ha3c_teach.shipped as s; "
                            "print(ha3c_teach.__file__); print(s.data_dir())"],
                           cwd=room / "course", env=env, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr[-3000:]
    assert all(line.startswith(str(target)) for line in where.stdout.split()), where.stdout
    return room / "course"


def test_the_wheel_carries_the_course_and_the_command_keeps_edits(installed, handout):
    import zipfile
    env, _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"ha3c_teach/notebooks/{n}" for n in NOTEBOOKS} <= names
    assert "ha3c_teach/data/sweeps/pendulum_partial/spec.json" in names and "ha3c_teach/sweeps/hopper_partial.json" in names
    assert not any(n.endswith(("state.pt", "model.pt")) for n in names)
    assert sorted(p.name for p in handout.glob("*.ipynb")) == NOTEBOOKS and (handout / "README.md").exists()
    assert len(list((handout / "solutions").glob("*.py"))) == len(NOTEBOOKS)
    edited = handout.parent / "edited"
    subprocess.run([sys.executable, "-m", "ha3c_teach", "notebooks", str(edited)], env=env, check=True,
                   capture_output=True, timeout=300)
    (edited / NOTEBOOKS[1]).write_text((edited / NOTEBOOKS[1]).read_text() + " ")      # a student's edit
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "notebooks", str(edited)], env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 2 and NOTEBOOKS[1] in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert (edited / NOTEBOOKS[1]).read_text().endswith(" ")                           # nothing lost
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "notebooks", str(edited), "--force"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and not (edited / NOTEBOOKS[1]).read_text().endswith(" ")


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_from_the_wheel_and_its_checked_outputs_hold_on_another_kernel_path(installed, handout, name):
    env, _, _ = installed
    out = handout / f"executed_{name}"
    p = subprocess.run([sys.executable, "-c", EXECUTE, str(handout / name), str(out), str(handout)], env=env,
                       capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, p.stderr[-4000:]
    stored = json.loads((ROOT / "notebooks" / name).read_text())["cells"]
    ran = json.loads(out.read_text())["cells"]
    differ = []
    for i, (a, b) in enumerate(zip(stored, ran)):
        # what nbval compares here: stdout and plain-text results (conftest.py skips stderr)
        stored, now = output_text(a, streams=("stdout",)), output_text(b, streams=("stdout",))
        if is_checked(a) and stored != now:
            differ.append(f"cell {i}:\n--- stored\n{stored}\n--- on {OTHER_PATH}\n{now}")
    assert not differ, "\n".join(differ)
    solution = handout / "solutions" / name.replace(".ipynb", ".py")
    p = subprocess.run([sys.executable, str(solution)], cwd=handout, env=env, capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "Not yet" not in p.stdout and "Correct" in p.stdout, p.stdout[-2000:]
