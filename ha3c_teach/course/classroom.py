"""The instructor's course folder for nbgrader (`ha3c-teach class DIR`, docs/teaching.md, docs/decisions.md D47).

`class DIR` writes an nbgrader course folder: `nbgrader_config.py`, a README for the instructor, and
`source/<notebook>/<notebook>.ipynb` for each course notebook with exercises, built at command time from the
course's notebooks and their worked solutions (notebooks/solutions/), so there is no second copy to keep in step:

* each exercise cell keeps its text, and its worked solution follows it between nbgrader's
  `### BEGIN SOLUTION` / `### END SOLUTION` markers (an nbgrader "solution" cell); releasing removes the
  solution and puts nothing in its place, so the student gets the cell as the handout has it, `...` and all;
* the cell that checks the exercise is its autograded test cell (grade_id `exercise_<letter>`, one point):
  around the visible checker call, hidden lines (`### BEGIN HIDDEN TESTS`) make the cell fail when the
  checker returns False ("Not yet").  Releasing removes them, so the student's check cell is the handout's;
  grading puts them back (nbgrader restores a test cell from the source) and runs the whole notebook, so a
  checker that needs the notebook's earlier cells has them.

The folder is written through the handout's machinery (shipped.write_course and its manifest of hashes): a
file still as an earlier `class DIR` wrote it is updated; a file the instructor changed makes the command
refuse, unless --force moves it into a dated backup-... folder first (a new version offered beside it, as
`notebooks DIR` does, would be a second notebook of the assignment for nbgrader).

The nbgrader side (the preprocessor that releases the exact cells, the gradebook exporter) is in
classroom_grading.py; `expect_correct` below is what a hidden test calls inside the student's kernel.
"""
from __future__ import annotations

import importlib
import json
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from .. import shipped

TIMEOUT_S = 900                 # per cell under `nbgrader autograde`: > 2x the longest course cell on its small budget
POINTS = 1                      # per exercise
CONFIG = "nbgrader_config.py"
BEGIN_SOLUTION, END_SOLUTION = "### BEGIN SOLUTION", "### END SOLUTION"
BEGIN_HIDDEN, END_HIDDEN = "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"
_MODULE = re.compile(r"^from ha3c_teach\.course\.exercises import (nb\w+) as exercises\s*$", re.M)
_CHECKER = re.compile(r"\bexercises\.(check_\w+)\(")
_SOLUTION_PART = re.compile(r"^# Exercise ([A-Z])\.", re.M)


@dataclass(frozen=True)
class Exercise:
    """One exercise of a notebook: its letter, the cells that hold it, its checker and its worked solution."""
    letter: str
    answer_cell: int            # index of the exercise cell (tagged "exercise") in the notebook
    check_cell: int             # index of the code cell after it, which calls the checker
    module: str                 # the checkers' module, ha3c_teach.course.exercises.nbXX
    checker: str                # check_... in it
    solution: str               # the solution file's imports and this exercise's part of it

    @property
    def grade_id(self) -> str:
        """The name of its test cell in nbgrader's gradebook (exercise_A, ...)."""
        return f"exercise_{self.letter}"


def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def solution_parts(text: str, name: str) -> tuple[str, list[tuple[str, str]]]:
    """(the imports before the first exercise, [(letter, that exercise's code), ...]) of a solution file,
    split at its `# Exercise X.` lines; each part ends where the next begins or at `def check(`."""
    body = text.split("\ndef check(")[0]
    marks = list(_SOLUTION_PART.finditer(body))
    if not marks:
        raise ValueError(f"{name} has no '# Exercise A.' line; the class folder cannot place its solutions")
    head = [ln for ln in body[:marks[0].start()].splitlines() if ln.startswith(("import ", "from "))]
    parts = [(m.group(1), body[m.start():nxt].strip("\n"))
             for m, nxt in zip(marks, [n.start() for n in marks[1:]] + [len(body)])]
    return "\n".join(head), parts


def exercises_of(nb: dict, solution_text: str, stem: str) -> list[Exercise]:
    """The exercises of notebook `stem` (its cells tagged "exercise", in order, each with the next code
    cell as its check cell) matched with the parts of its solution file, by order."""
    cells = nb["cells"]
    code = "\n".join(_source(c) for c in cells if c["cell_type"] == "code")
    module = _MODULE.search(code)
    answers = [i for i, c in enumerate(cells) if "exercise" in c.get("metadata", {}).get("tags", [])]
    if not answers:
        return []
    if module is None:
        raise ValueError(f"{stem}.ipynb imports no checkers module (from ha3c_teach.course.exercises import nbXX "
                         "as exercises)")
    head, parts = solution_parts(solution_text, f"solutions/{stem}.py")
    if len(parts) != len(answers):
        raise ValueError(f"{stem}.ipynb has {len(answers)} exercise cells but solutions/{stem}.py solves "
                         f"{len(parts)} exercises")
    out = []
    for i, (letter, part) in zip(answers, parts):
        check = next((j for j in range(i + 1, len(cells)) if cells[j]["cell_type"] == "code"), None)
        called = _CHECKER.findall(_source(cells[check])) if check is not None else []
        if not called:
            raise ValueError(f"{stem}.ipynb: the code cell after exercise {letter} calls no exercises.check_...")
        out.append(Exercise(letter, i, check, f"ha3c_teach.course.exercises.{module.group(1)}", called[-1],
                            f"{head}\n\n{part}" if head else part))
    return out


def source_notebook(nb: dict, exercises: list[Exercise]) -> dict:
    """The nbgrader source version of a course notebook: outputs cleared, each exercise cell followed by
    its worked solution (a solution cell), each check cell an autograded test cell with hidden lines."""
    nb = json.loads(json.dumps(nb))
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            cell["outputs"], cell["execution_count"] = [], None
    for ex in exercises:
        answer, check = nb["cells"][ex.answer_cell], nb["cells"][ex.check_cell]
        answer["source"] = _source(answer) + "\n" + "\n".join([BEGIN_SOLUTION, ex.solution, END_SOLUTION])
        answer["metadata"]["nbgrader"] = {"grade": False, "solution": True, "locked": False, "task": False,
                                          "grade_id": f"{ex.grade_id}_answer", "schema_version": 3}
        check["source"] = "\n".join([
            BEGIN_HIDDEN, "from ha3c_teach.course.classroom import expect_correct as _expect_correct",
            f"_verdict = _expect_correct({ex.module!r}, {ex.checker!r})", END_HIDDEN,
            _source(check), BEGIN_HIDDEN, "_verdict.require()", END_HIDDEN])
        check["metadata"]["nbgrader"] = {"grade": True, "solution": False, "locked": True, "task": False,
                                         "grade_id": ex.grade_id, "points": POINTS, "schema_version": 3}
    return nb


def recorded_times(nb: dict) -> tuple[float, float] | None:
    """(seconds of the whole run, seconds of its slowest cell) from the notebook's stored execution
    records (the course's last run on its small budget), or None without them."""
    spans = []
    for cell in nb["cells"]:
        rec = cell.get("metadata", {}).get("execution", {})
        if "iopub.execute_input" in rec and "shell.execute_reply" in rec:
            start, end = (datetime.fromisoformat(rec[k].replace("Z", "+00:00"))
                          for k in ("iopub.execute_input", "shell.execute_reply"))
            spans.append((end - start).total_seconds())
    return (sum(spans), max(spans)) if spans else None


def course_notebooks() -> dict[str, tuple[dict, list[Exercise]]]:
    """{stem: (the course notebook, its exercises)} for every course notebook with exercises."""
    src = shipped.notebooks_dir()
    out = {}
    for path in sorted(src.glob("*.ipynb")):
        solution = src / "solutions" / f"{path.stem}.py"
        nb = json.loads(path.read_text(encoding="utf-8"))
        if not any("exercise" in c.get("metadata", {}).get("tags", []) for c in nb["cells"]):
            continue
        if not solution.is_file():
            raise FileNotFoundError(f"{path.name} has exercises but {solution} is missing; reinstall ha3c_teach")
        out[path.stem] = (nb, exercises_of(nb, solution.read_text(encoding="utf-8"), path.stem))
    if not out:
        raise FileNotFoundError(f"no notebooks with exercises in {src}; reinstall ha3c_teach")
    return out


def _json(nb: dict) -> bytes:
    return (json.dumps(nb, indent=1, ensure_ascii=False) + "\n").encode("utf-8")


def class_files(timeout: int = TIMEOUT_S) -> dict[str, bytes]:
    """{name in the course folder: its bytes}: the config, the README and the source notebooks."""
    notebooks = course_notebooks()
    files = {f"source/{stem}/{stem}.ipynb": _json(source_notebook(nb, exs)) for stem, (nb, exs) in notebooks.items()}
    files[CONFIG] = config_text(timeout, notebooks).encode()
    files["README.md"] = readme_text(timeout, notebooks, shipped._version()).encode()
    return files


def write_class(dest: Path | str, force: bool = False, timeout: int = TIMEOUT_S) -> dict:
    """Write the course folder into `dest` (shipped.write_course's rules and manifest), refusing a folder
    where the instructor changed a file this command wrote (or one it writes), unless `force`."""
    if not str(dest).strip():
        raise ValueError("give a folder for the course (an empty name; for the current folder, give .)")
    if isinstance(timeout, bool) or not isinstance(timeout, int) or timeout < 1:
        raise ValueError(f"--timeout {timeout} must be a whole number of seconds >= 1")
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise NotADirectoryError(f"{dest} is a file; give a folder for the course; nothing was written")
    files = class_files(timeout)
    if not force:
        try:
            actions = shipped.plan_course(dest, files)["actions"]
        except OSError as e:
            raise shipped.HandoutError(f"cannot read {e.filename}: {e.strerror or e}; nothing was written") from None
        changed = sorted(n for n, a in actions.items() if a in ("keep", "keep-only"))
        if changed:
            raise FileExistsError(f"{dest} holds your changes to {', '.join(changed)}; move them away, or run with "
                                  "--force to move them into a dated backup-... folder there first; nothing was written")
    return shipped.write_course(dest, force=force, files=files)


# ------------------------------------------------------------------ the config and the README
def config_text(timeout: int, notebooks: dict) -> str:
    """nbgrader_config.py: the course id, the small budget, the per-cell limit, the exact release, the export."""
    longest = max((t[1] for nb, _ in notebooks.values() if (t := recorded_times(nb))), default=0.0)
    return f'''"""nbgrader's configuration for the ha3c_teach course, written by `ha3c-teach class DIR` (README.md)."""
import os

from ha3c_teach.course import classroom_grading

c = get_config()  # noqa: F821 (nbgrader defines it)
c.CourseDirectory.course_id = "ha3c_teach"

# Grading runs each notebook on its small budget, whatever the shell says (HA3C_FULL=1 would take hours).
os.environ.pop("HA3C_FULL", None)

# nbgrader autograde stops a cell after this many seconds and goes on with the next one: a student's endless
# loop costs that exercise, not the rest.  The slowest course cell took {longest:.0f} s in the course's own run.
c.Execute.timeout = {timeout}

# Releasing removes each worked solution and puts nothing in its place: the student gets the exercise cell as
# the handout has it, with its ... placeholders (classroom_grading.ExactClearSolutions).
c.ClearSolutions.code_stub = {{"python": ""}}
c.GenerateAssignment.preprocessors = classroom_grading.generate_preprocessors()

# nbgrader export: one row per student, one column per exercise, then each notebook's total and the sum.
c.ExportApp.plugin_class = classroom_grading.ExerciseCsvExport
'''


def readme_text(timeout: int, notebooks: dict, version: str) -> str:
    """The folder's README.md: the assignments, their points and times, what grading does, the cycle."""
    from .exercises import nb03b
    rows = []
    for stem, (nb, exs) in notebooks.items():
        t = recorded_times(nb)
        rows.append(f"| {stem} | {', '.join(e.letter for e in exs)} | {len(exs) * POINTS} | "
                    + (f"{t[0]:.0f} s | {t[1]:.0f} s |" if t else "not recorded | |"))
    total = sum(len(exs) for _, exs in notebooks.values()) * POINTS
    table = "\n".join(rows)
    return f"""# The ha3c_teach course for nbgrader

Written by `ha3c-teach class DIR` (ha3c_teach {version}).  One assignment per notebook with exercises:
`source/<assignment>/<assignment>.ipynb` is the course's notebook with each exercise's worked solution between
`### BEGIN SOLUTION` and `### END SOLUTION`, and with the cell that checks the exercise turned into an
autograded test ({POINTS} point): hidden lines make it fail when the checker says "Not yet".
`nbgrader generate_assignment` gives the students the handout's notebook: the same cells, the same `...`
placeholders, checkers and hints (without stored outputs: they run it top to bottom, as the notebook says).

| assignment | exercises | points | the course's own run | its slowest cell |
| --- | --- | --- | --- | --- |
{table}

{total} points in all.  **Nothing is graded by hand**: every exercise has a checker, and its verdict is the
grade.  Grading runs each submission whole, in a fresh kernel, on the notebook's small budget (the config
unsets HA3C_FULL), so a submission costs about the notebook's run above; `nbgrader autograde` stops a cell after
{timeout} s (`c.Execute.timeout` in nbgrader_config.py, or `ha3c-teach class DIR --timeout S`) and goes on, so
an endless loop costs its exercise and that much time.  One checker trains: 03b exercise A trains a plain TD3
agent on the student's observation for a fixed budget of {nb03b.TWO_FRAMES_STEPS:,d} steps (seed
{nb03b.TWO_FRAMES_SEED}) and passes when its last evaluation beats {nb03b.TWO_FRAMES_THRESHOLD:.0f}; an
answer near that line may pass on one CPU and not on another, so read that cell's output in the feedback
before overriding its grade in the formgrader.

## The cycle (docs/teaching.md of the package has it in full, with JupyterHub and without)

    cd DIR
    nbgrader generate_assignment 01_fibonacci     # release/01_fibonacci/: what the students get
    nbgrader release_assignment 01_fibonacci      # JupyterHub (else hand out release/01_fibonacci/)
    nbgrader collect 01_fibonacci                 # JupyterHub (else nbgrader zip_collect, or copy them into
                                                  #   submitted/<student>/01_fibonacci/)
    nbgrader autograde 01_fibonacci
    nbgrader export --to grades.csv               # one row per student, one column per exercise

Run `ha3c-teach class DIR` again after upgrading the package: it updates each file still as it wrote it
(recorded in `.ha3c_teach.json`), and refuses a folder where you changed one of them, unless `--force`, which
first moves your changed files into a dated `backup-...` folder here.  nbgrader's own files (gradebook.db,
release/, submitted/, autograded/, feedback/) are never touched.
"""


# ------------------------------------------------------------------ inside the student's kernel, at grading
class _Verdict:
    """The checker `module.checker`, wrapped for one call: records what it returns, then puts it back."""

    def __init__(self, module: str, checker: str):
        self.module, self.checker, self.returned = importlib.import_module(module), checker, []
        original = getattr(self.module, checker)
        self.original = getattr(original, "_graded_original", original)

        def recorded(*args, **kwargs):
            try:
                out = self.original(*args, **kwargs)
            finally:
                setattr(self.module, checker, self.original)
            self.returned.append(out)
            return out
        recorded._graded_original = self.original
        setattr(self.module, checker, recorded)

    def require(self) -> None:
        """Raise AssertionError unless the checker was called and said "Correct" (returned True)."""
        setattr(self.module, self.checker, self.original)
        if not self.returned:
            raise AssertionError(f"{self.checker} was not called: the cell above must run it on your answer")
        if self.returned[-1] is not True:
            raise AssertionError("Not yet: the checker did not accept this answer (its hint is printed above)")


def expect_correct(module: str, checker: str) -> _Verdict:
    """Called by an exercise's hidden test before the visible checker call; `.require()` after it fails
    the test cell unless that call returned True."""
    return _Verdict(module, checker)


# ------------------------------------------------------------------ the command
def add_parser(sub) -> None:
    """The `class` command's options."""
    import argparse
    c = sub.add_parser("class", help="write an nbgrader course folder (config, instructor's README, source "
                       "notebooks with the worked solutions and one autograded test per exercise) into a folder")
    c.add_argument("dir", help="the course folder (made if missing); run nbgrader's commands inside it "
                   "(docs/teaching.md); run again after an upgrade, it updates the files no one changed")
    c.add_argument("--timeout", type=int, default=TIMEOUT_S, metavar="SECONDS",
                   help=f"the longest a cell may run under nbgrader autograde (default {TIMEOUT_S}); a student's "
                   "endless loop costs that exercise and this much time")
    c.add_argument("--force", action="store_true", help="move the files you changed into a dated backup-... "
                   "folder in DIR first, and write the new versions in their place")
    c.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show full tracebacks on errors")


def cmd_class(args) -> int:
    """`class DIR`: write the nbgrader course folder (write_class)."""
    done = write_class(args.dir, force=args.force, timeout=args.timeout)
    lines = shipped.describe(done, args.dir)[:-1]
    written = len(done["new"]) + len(done["update"]) + len(done["replace"])
    first = sorted(n for n in done["new"] + done["update"] + done["replace"] + done["unchanged"]
                   if n.startswith("source/"))
    lines.append(f"wrote {written} file(s) into {args.dir} ({len(done['update'])} of them updated, "
                 f"{len(done['unchanged'])} already up to date); next, in that folder: nbgrader generate_assignment "
                 f"{first[0].split('/')[1] if first else 'NAME'} (README.md there gives the whole cycle)")
    print("\n".join(lines))
    return 0
