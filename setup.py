"""Only what pyproject.toml cannot say: a built wheel carries the clone's data/, sweeps/ and notebooks/
inside the package (ha3c_teach/data, ...), copied when the wheel is built, so that the clone keeps the one
copy of each and an installed package still finds them (ha3c_teach/shipped.py).  An editable install
reads them from the clone instead."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
# (folder, files to carry): what the notebooks and `ha3c-teach notebooks` read; model and state files never ship.
SHIPPED = {"data": ("README.md", "*.png", "runs/**/*", "sweeps/**/*", "running_time/*", "exercises/*"),
           "sweeps": ("*.json",),
           "notebooks": ("*.ipynb", "solutions/*.py")}


class BuildWithShipped(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for name, patterns in SHIPPED.items():
            for pattern in patterns:
                for src in sorted((ROOT / name).glob(pattern)):
                    if src.is_file():
                        dst = Path(self.build_lib) / "ha3c_teach" / name / src.relative_to(ROOT / name)
                        dst.parent.mkdir(parents=True, exist_ok=True)
                        shutil.copy2(src, dst)


setup(cmdclass={"build_py": BuildWithShipped})
