"""A regular install (a built wheel) carries what the package reads at run time."""
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_ships_the_paper_tables(tmp_path, built_wheel):
    wheel = built_wheel[0]
    with zipfile.ZipFile(wheel) as z:
        assert "ha3c_teach/lab/paper_results.json" in z.namelist()
        z.extractall(tmp_path / "site")
    # Import the package from the unpacked wheel, away from the checkout, and read Table 1.
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import ha3c_teach, ha3c_teach.lab.plots as p; "
            "assert ha3c_teach.__file__.startswith(sys.argv[1]), ha3c_teach.__file__; "
            "print(p.paper_numbers('Hopper')['HA3C'])")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "site")], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip().startswith("(3607")


# As on Windows: no fcntl (and, on this system, no msvcrt either).  Every module imports, the parser builds, each
# command prints its --help, and a sweep's lock degrades to one line instead of failing.
WITHOUT_FCNTL = r"""
import contextlib, importlib, io, pkgutil, sys
sys.modules["fcntl"] = None
import ha3c_teach
for m in pkgutil.walk_packages(ha3c_teach.__path__, "ha3c_teach."):
    if not m.name.endswith("__main__"):
        importlib.import_module(m.name)
from ha3c_teach.lab import cli
from ha3c_teach.lab.sweep import backends as sweep_backends
assert sweep_backends.fcntl is None
parser = cli.build_parser()
commands = next(a for a in parser._actions if a.choices and "train" in a.choices).choices
for name in commands:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            cli.main([name, "--help"])
        except SystemExit as e:
            assert e.code == 0, (name, e.code)
    assert out.getvalue().startswith("usage:"), name
with open(sys.argv[1], "a") as fh:
    assert sweep_backends.try_lock(fh) and sweep_backends.try_lock(fh)
print(" ".join(commands))
"""


def test_every_command_starts_without_fcntl(tmp_path):
    p = subprocess.run([sys.executable, "-c", WITHOUT_FCNTL, str(tmp_path / ".lock")], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert {"train", "sweep", "notebooks", "report", "plot"} <= set(p.stdout.split())
    assert [ln for ln in p.stderr.splitlines() if ln.strip()] == [
        "sweep: no file locks on this system (neither fcntl nor msvcrt); two sweeps on one folder are not kept apart"]


def test_a_sweep_lock_is_exclusive_between_processes(tmp_path):
    from ha3c_teach.lab.sweep import backends as sweep_backends
    with open(tmp_path / ".lock", "a") as fh:
        assert sweep_backends.try_lock(fh)
        other = subprocess.run([sys.executable, "-c", "import sys; from ha3c_teach.lab.sweep.backends import try_lock; "
                                "print(try_lock(open(sys.argv[1], 'a')))", str(tmp_path / ".lock")],
                               capture_output=True, text=True, timeout=300)
        assert other.stdout.strip() == "False", other.stderr[-2000:]


COURSE = ("data", "sweeps", "notebooks")


def _tracked(where: Path, *paths) -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z", "--", *paths], cwd=where, capture_output=True, check=True).stdout
    return [n for n in out.decode().split("\0") if n]


def test_the_sdist_and_the_wheel_built_from_it_carry_every_tracked_course_file(tmp_path):
    """`python -m build`: the sdist, then a wheel built from the unpacked sdist (no .git there), as `pip install`
    of an sdist does.  Built from a copy of this checkout's tracked files, where a run's model.pt and a stray file
    lie untracked, which neither may carry.  --no-isolation: the test extra holds the build requirements (setuptools),
    so the build needs no network and takes half the time of an isolated one."""
    import tarfile
    src = tmp_path / "src"
    for name in _tracked(ROOT):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            (src / name).write_bytes((ROOT / name).read_bytes())
    subprocess.run(["git", "init", "-q"], cwd=src, check=True)
    subprocess.run(["git", "add", "-A"], cwd=src, check=True)
    planted = ["data/runs/untracked_run/model.pt", "data/runs/untracked_run/state.pt", "notebooks/figures/stray.png"]
    for name in planted:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_bytes(b"not the course's")
    p = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(tmp_path / "dist"), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    course = _tracked(src, *COURSE)
    assert {n.split("/")[0] for n in course} == set(COURSE) and len(course) > 100
    with tarfile.open(next((tmp_path / "dist").glob("*.tar.gz"))) as t:
        in_sdist = {n.split("/", 1)[1] for n in t.getnames() if "/" in n}
    wheel = set(zipfile.ZipFile(next((tmp_path / "dist").glob("*.whl"))).namelist())
    assert sorted(set(course) - in_sdist) == []
    assert sorted({f"ha3c_teach/{n}" for n in course} - wheel) == []
    assert not set(planted) & in_sdist and not {f"ha3c_teach/{n}" for n in planted} & wheel


PLOTS_WITHOUT_DATA = r"""
import ha3c_teach.shipped as shipped
def missing(name):
    raise FileNotFoundError(f"the shipped folder {name!r} is missing")
shipped.folder = missing                         # an install without the course's folders
import ha3c_teach.lab.plots as plots
print(plots.paper_numbers("Hopper")["HA3C"][0])
try:
    plots.DATA_DIR
except FileNotFoundError as e:
    print(e)
"""


def test_plots_imports_without_the_data_folder_and_finds_it_when_used(tmp_path):
    p = subprocess.run([sys.executable, "-c", PLOTS_WITHOUT_DATA], capture_output=True, text=True, cwd=tmp_path,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split("\n")[1] == "the shipped folder 'data' is missing"
    from ha3c_teach import shipped
    from ha3c_teach.lab import plots
    assert plots.DATA_DIR == shipped.data_dir() and (plots.DATA_DIR / "runs").is_dir()
