"""Where the course's shipped files are: the runs and sweeps in `data/`, the sweep specs in
`sweeps/` and the notebooks in `notebooks/`.

A clone keeps them at its root, where they are made and documented (data/README.md); a
built wheel carries the same folders inside the package (`ha3c_teach/data`, `.../sweeps`,
`.../notebooks`, mapped from the root by pyproject.toml, so there is one copy of each).
Both are found here, through `importlib.resources` for an installed package, so the
notebooks run wherever the package is installed, with no clone in sight.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

FOLDERS = ("data", "sweeps", "notebooks")


def folder(name: str) -> Path:
    """The shipped folder `name` (one of FOLDERS): inside the installed package, else the
    clone's (a source checkout, or an editable install of one)."""
    if name not in FOLDERS:
        raise ValueError(f"unknown shipped folder {name!r}; choose one of {', '.join(FOLDERS)}")
    inside = resources.files("ha3c_teach") / name
    if inside.is_dir():
        return Path(str(inside))
    clone = Path(__file__).resolve().parent.parent / name
    if clone.is_dir():
        return clone
    raise FileNotFoundError(f"the shipped folder {name!r} is neither in the installed package ({inside}) nor in "
                            f"a clone ({clone}); reinstall ha3c_teach from its wheel or run inside its clone")


def data_dir() -> Path:
    """The shipped runs and sweeps (data/)."""
    return folder("data")


def sweeps_dir() -> Path:
    """The sweep specs (sweeps/)."""
    return folder("sweeps")


def notebooks_dir() -> Path:
    """The course's notebooks and their solutions (notebooks/)."""
    return folder("notebooks")


HANDOUT_README = """# The ha3c_teach course

These notebooks teach HA3C (Historical Augmentation Aided Actor-Critic) and the systems around it,
with the installed `ha3c_teach` package doing the work.  Open them with

    jupyter lab .

and run each one top to bottom: every notebook runs in minutes on its small budget and states its
runtime at its top; `HA3C_FULL=1 jupyter lab .` switches to the full budgets (hours).  Begin with
`00_overview.ipynb`.

Each notebook ends with exercises: a code cell to complete, then a cell that checks it and prints
`Correct` or `Not yet: <hint>`.  Worked solutions are in `solutions/` (one Python file per notebook);
try the exercises first.

The shipped runs and sweeps the notebooks read come with the package.  This folder was written by
`ha3c-teach notebooks DIR` (ha3c_teach {version}); running it again refreshes the notebooks and keeps
the ones you edited unless you add `--force`.
"""


def course_files() -> dict[str, Path]:
    """{name in the handout: shipped file}: the notebooks and their solutions."""
    src = notebooks_dir()
    files = {p.name: p for p in sorted(src.glob("*.ipynb"))}
    files.update({f"solutions/{p.name}": p for p in sorted((src / "solutions").glob("*.py"))})
    return files


def write_course(dest: Path, force: bool = False) -> dict:
    """Write the course's notebooks, their solutions and a README into `dest` (made if missing).
    A file already there that differs from the shipped one (a student's edits) is kept, and then
    nothing is written, unless `force`.  Returns {"written": [...], "unchanged": [...]}."""
    from . import __version__
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise NotADirectoryError(f"{dest} is a file; give a folder for the notebooks")
    files = course_files()
    if not files:
        raise FileNotFoundError(f"no notebooks in {notebooks_dir()}; reinstall ha3c_teach")
    edited = [name for name, src in files.items()
              if (dest / name).exists() and (dest / name).read_bytes() != src.read_bytes()]
    if edited and not force:
        raise FileExistsError(f"{dest} holds edited copies of {len(edited)} file(s) ({', '.join(edited[:4])}"
                              f"{', ...' if len(edited) > 4 else ''}); nothing was written. Move them away, or add "
                              "--force to overwrite them")
    written, unchanged = [], []
    for name, src in files.items():
        target = dest / name
        if target.exists() and target.read_bytes() == src.read_bytes():
            unchanged.append(name)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".part")
        tmp.write_bytes(src.read_bytes())
        tmp.replace(target)
        written.append(name)
    (dest / "README.md").write_text(HANDOUT_README.replace("{version}", __version__))
    return {"written": written, "unchanged": unchanged}
