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
