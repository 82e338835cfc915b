"""Where the course's shipped files are: the runs and sweeps in `data/`, the sweep specs in
`sweeps/` and the notebooks in `notebooks/`.

A clone keeps them at its root, where they are made and documented (data/README.md); a
built wheel carries the same folders inside the package (`ha3c_teach/data`, `.../sweeps`,
`.../notebooks`, copied from the root by setup.py when the wheel is built, so there is one
copy of each).  Both are found here, through `importlib.resources` for an installed package,
so the notebooks run wherever the package is installed, with no clone in sight.

The handout (`ha3c-teach notebooks DIR`, `write_course`) writes the notebooks and their
solutions into a folder and keeps every change a student made there (docs/decisions.md D42).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import stat
import time
from importlib import resources
from pathlib import Path, PurePosixPath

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


# ------------------------------------------------------------------ the handout (`ha3c-teach notebooks DIR`)
MANIFEST = ".ha3c_teach.json"        # in the handout: the hash of every file each release wrote there
# Files an earlier release wrote before the handout kept a manifest, by name: their sha256.
EARLIER = {"README.md": {"ae55009642f6982024e6ffd0c4293c92f8450585023904bd5ae33f4cb33d428b"}}   # 0.1.0's README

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
`ha3c-teach notebooks DIR` (ha3c_teach {version}), which records in `.ha3c_teach.json` what each
release wrote here.  Running it again, say after upgrading the package, replaces every file that is
still as a release wrote it.  A file you changed is kept as it is, and the new version is written
beside it (`03b_td3_to_history.new.ipynb`, say, unless you changed that one too); with `--force`,
the files you changed are first moved into a dated `backup-...` folder here, and the new versions
take their place.  Without `.ha3c_teach.json`, a file that differs from the new version counts as
changed.  Nothing else in this folder is touched, and nothing you wrote is deleted.
"""


class HandoutError(RuntimeError):
    """A folder the course cannot be written into, said in one line; nothing was written."""


def course_files() -> dict[str, bytes]:
    """{name in the handout: its bytes}: the notebooks, their solutions and the README."""
    src = notebooks_dir()
    files = {p.name: p.read_bytes() for p in sorted(src.glob("*.ipynb"))}
    files.update({f"solutions/{p.name}": p.read_bytes() for p in sorted((src / "solutions").glob("*.py"))})
    if not files:
        raise FileNotFoundError(f"no notebooks in {src}; reinstall ha3c_teach")
    files["README.md"] = HANDOUT_README.replace("{version}", _version()).encode()
    return files


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _kind(path: Path) -> str | None:
    """None (nothing there), "file", "link", "dir" or "other", without following a link."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    return ("link" if stat.S_ISLNK(mode) else "dir" if stat.S_ISDIR(mode) else "file" if stat.S_ISREG(mode)
            else "other")


def _beside(name: str) -> str:
    """Where the new version of an edited file goes: 03b_x.ipynb -> 03b_x.new.ipynb."""
    p = PurePosixPath(name)
    return str(p.with_name(f"{p.stem}.new{p.suffix}"))


def _read_manifest(dest: Path) -> dict:
    path = dest / MANIFEST
    kind = _kind(path)
    if kind is None:
        return {"format": 1, "releases": []}
    try:
        if kind != "file":
            raise ValueError("not a file")
        manifest = json.loads(path.read_text())
        releases = manifest["releases"]
        if not (isinstance(releases, list) and all(isinstance(r["files"], dict) for r in releases)):
            raise ValueError("not a manifest")
        return manifest
    except (OSError, ValueError, KeyError, TypeError):
        raise HandoutError(f"{path} is not the record this command keeps of what it wrote; move it away "
                           "(the files here then count as changed where they differ from the new versions); "
                           "nothing was written") from None


def plan_course(dest: Path, files: dict[str, bytes], force: bool = False) -> dict:
    """What `write_course` would do, decided before anything is written: {name: action}, with the
    action one of "new", "unchanged", "update" (as an earlier release wrote it), "replace" (changed
    by its user; `force`: moved to the backup first) or "keep" (changed; the new version goes
    beside it, or nowhere when that name is taken by a file of the user's too: "keep-only");
    "stale": the new versions offered beside files that no longer need them."""
    manifest = _read_manifest(dest)
    known: dict[str, set] = {name: set(EARLIER.get(name, ())) for name in files}
    for release in manifest["releases"]:
        for name, digest in release["files"].items():
            known.setdefault(name, set()).add(digest)
    for folder_name in sorted({str(q) for n in files for q in PurePosixPath(n).parents} - {"."}):
        kind = _kind(dest / folder_name)
        if kind not in (None, "dir"):
            raise HandoutError(f"{dest / folder_name} is {'a link' if kind == 'link' else 'not a folder'}; the course "
                               f"writes its {folder_name}/ there: move it away; nothing was written")
    actions, stale = {}, []
    for name, data in files.items():
        kind = _kind(dest / name)
        if kind in ("dir", "other"):
            raise HandoutError(f"{dest / name} is {'a folder' if kind == 'dir' else 'not a regular file'}; the course "
                               f"writes its {name} there: move it away; nothing was written")
        ours = known[name] | {_sha(data)}
        beside = dest / _beside(name)
        offer_is_ours = _kind(beside) == "file" and _sha(beside.read_bytes()) in ours
        digest = _sha((dest / name).read_bytes()) if kind == "file" else None
        if kind is None:
            actions[name] = "new"
        elif digest == _sha(data):
            actions[name] = "unchanged"
        elif digest in known[name]:
            actions[name] = "update"
        elif force:
            actions[name] = "replace"
        else:
            actions[name] = "keep" if _kind(beside) is None or offer_is_ours else "keep-only"
        if offer_is_ours and actions[name] not in ("keep", "keep-only"):
            stale.append(_beside(name))             # a new version offered earlier, not needed once this is in place
    return {"actions": actions, "manifest": manifest, "stale": stale}


def _token() -> str:
    return secrets.token_hex(8)


def _stage(path: Path, data: bytes) -> Path:
    """Write `data` to a new temporary file beside `path` (created with O_EXCL | O_NOFOLLOW, so never
    through a file or link already there); returns its path."""
    tmp = path.with_name(f".{path.name}.{_token()}.part")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0),
                 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def write_course(dest: Path | str, force: bool = False, files: dict[str, bytes] | None = None) -> dict:
    """Write the course's notebooks, their solutions and a README into `dest` (made if missing), and
    record what was written in its manifest (MANIFEST).  A file still as a release wrote it is
    replaced; a changed one is kept, with the new version beside it, or with `force` moved into a
    dated backup folder in `dest` before the new version takes its place.  No other file is
    touched.  Everything is decided, then staged in temporary files, before the first file is
    replaced, so a folder that cannot be written gets nothing (HandoutError, one line).
    A new version offered beside a file in an earlier run is removed once it is in place (it is
    still as this package wrote it).  Returns {action: [names]} (plan_course's actions), "beside":
    {name: new version's name}, "backup": the backup folder or None, and "removed": [names].
    `files` ({name: bytes}) writes another set of files the same way (the instructor's course folder,
    course.classroom); by default course_files()."""
    if not str(dest).strip():
        raise ValueError("give a folder for the notebooks (an empty name; for the current folder, give .)")
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise NotADirectoryError(f"{dest} is a file; give a folder for the notebooks; nothing was written")
    files = course_files() if files is None else files
    try:
        plan = plan_course(dest, files, force)
    except OSError as e:
        raise HandoutError(f"cannot read {e.filename}: {e.strerror or e}; nothing was written") from None
    actions = plan["actions"]
    writes = {name: files[name] for name, a in actions.items() if a in ("new", "update", "replace")}
    beside = {name: _beside(name) for name, a in actions.items() if a == "keep"}
    writes.update({beside[name]: files[name] for name in beside})
    release = {"version": _version(), "files": {name: _sha(data) for name, data in files.items()}}
    manifest = plan["manifest"]
    if not manifest["releases"] or manifest["releases"][-1] != release:
        manifest["releases"].append(release)
    writes[MANIFEST] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
    replaced = sorted(name for name, a in actions.items() if a == "replace")
    made, staged = [], {}
    try:
        inside = sorted({dest / q for n in writes for q in PurePosixPath(n).parents if str(q) != "."})
        for folder_path in [*reversed(dest.absolute().parents), dest] + inside:
            if not folder_path.is_dir():
                folder_path.mkdir()
                made.append(folder_path)
        for name, data in writes.items():
            staged[name] = _stage(dest / name, data)
        backup = _backup_folder(dest) if replaced else None
        if backup is not None:
            backup.mkdir()
            made.append(backup)
    except OSError as e:
        for tmp in staged.values():
            tmp.unlink(missing_ok=True)
        for folder_path in reversed(made):
            with contextlib.suppress(OSError):
                folder_path.rmdir()
        raise HandoutError(f"cannot write the course into {dest}: {e.strerror or e}: {e.filename}; "
                           "nothing was written") from None
    moved = []
    try:
        for name in replaced:
            (backup / name).parent.mkdir(parents=True, exist_ok=True)
            os.rename(dest / name, backup / name)
            moved.append(name)
        for name in list(staged):
            os.replace(staged.pop(name), dest / name)
        for name in plan["stale"]:
            (dest / name).unlink()
    except OSError as e:
        for tmp in staged.values():
            tmp.unlink(missing_ok=True)
        raise HandoutError(f"writing the course into {dest} stopped: {e.strerror or e}: {e.filename}; "
                           f"{f'the changed files moved so far are in {backup}; ' if moved else ''}"
                           "run it again to finish") from None
    done = {a: sorted(n for n, b in actions.items() if b == a)
            for a in ("new", "unchanged", "update", "replace", "keep", "keep-only")}
    return {**done, "beside": beside, "backup": backup, "removed": plan["stale"]}


def _version() -> str:
    from . import __version__
    return __version__


def _backup_folder(dest: Path) -> Path:
    """dest/backup-<date>_<time>, with -2, -3, ... when that name is taken."""
    base = f"backup-{time.strftime('%Y-%m-%d_%H%M%S')}"
    name, n = base, 1
    while _kind(dest / name) is not None:
        n += 1
        name = f"{base}-{n}"
    return dest / name


def describe(done: dict, dest: Path | str) -> list[str]:
    """What `write_course` did, one line a kept or moved file, then one line in all (the command prints them)."""
    lines = [f"kept {n} (changed here); its new version is beside it: {done['beside'][n]}" for n in done["keep"]]
    lines += [f"kept {n} (changed here); its new version was not written, since {_beside(n)} is changed too: move "
              "one of them away and run this again" for n in done["keep-only"]]
    if done["removed"]:
        lines.append(f"removed {', '.join(done['removed'])}: the new version offered there is now in place")
    if done["replace"]:
        lines.append(f"moved {len(done['replace'])} changed file(s) to {done['backup']}: {', '.join(done['replace'])}")
    written = len(done["new"]) + len(done["update"]) + len(done["replace"])
    lines.append(f"wrote {written} file(s) into {dest} ({len(done['update'])} of them updated, "
                 f"{len(done['unchanged'])} already up to date, {len(done['keep']) + len(done['keep-only'])} kept); "
                 f"open them with: jupyter lab {dest}")
    return lines
