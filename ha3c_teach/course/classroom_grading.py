"""nbgrader's side of the course folder (course/classroom.py, docs/decisions.md D47): imported by the folder's
nbgrader_config.py, so it needs nbgrader (the `class` extra).

* ExactClearSolutions: nbgrader's ClearSolutions, except that an empty code stub leaves nothing where the
  solution was (nbgrader's own leaves one empty line), so the student's exercise cell is the handout's.
* generate_preprocessors(): nbgrader's list for generate_assignment with that one swapped in.
* ExerciseCsvExport: `nbgrader export` as one row per student and one column per exercise
  (`<assignment>/exercise_<letter>`), then each assignment's total and the sum; nbgrader's own CSV has one
  row per student and assignment.  A submission that was not graded (missing, or not a notebook) scores 0.
"""
from __future__ import annotations

import csv

from nbgrader.api import Gradebook, MissingEntry
from nbgrader.converters import GenerateAssignment
from nbgrader.plugins import ExportPlugin
from nbgrader.preprocessors import ClearSolutions


class ExactClearSolutions(ClearSolutions):
    """ClearSolutions; with an empty stub, the lines of a solution region go and nothing takes their place."""

    def _replace_solution_region(self, cell, language: str) -> bool:
        stub = self.code_stub[language] if cell.cell_type == "code" else self.text_stub
        if stub:
            return super()._replace_solution_region(cell, language)
        kept, inside, found = [], False, False
        for line in cell.source.split("\n"):
            if self.begin_solution_delimeter in line:
                if inside:
                    raise RuntimeError("encountered nested begin solution statements")
                inside = found = True
            elif self.end_solution_delimeter in line:
                inside = False
            elif not inside:
                kept.append(line)
        if inside:
            raise RuntimeError("no end solution statement found")
        cell.source = "\n".join(kept)
        return found


def generate_preprocessors() -> list:
    """nbgrader's generate_assignment preprocessors, in its order, with ExactClearSolutions for ClearSolutions."""
    default = GenerateAssignment.class_traits()["preprocessors"].default()
    return [ExactClearSolutions if p is ClearSolutions else p for p in default]


def gradebook_rows(gradebook: Gradebook, assignments=(), students=()) -> tuple[list[str], list[list]]:
    """(the header, one row per student): each exercise's score, each assignment's total, the sum."""
    chosen = [a for a in sorted(gradebook.assignments, key=lambda a: a.name) if not assignments or a.name in assignments]
    columns = [(a.name, nb.name, cell.name) for a in chosen for nb in sorted(a.notebooks, key=lambda n: n.name)
               for cell in sorted(nb.grade_cells, key=lambda c: c.name)]
    header = ["student_id"] + [f"{a}/{cell}" for a, _, cell in columns] + [f"{a.name} total" for a in chosen]
    header += ["total", "max_score"]
    rows = []
    for student in sorted(gradebook.students, key=lambda s: s.id):
        if students and student.id not in students:
            continue
        scores = {}
        for a, nb, cell in columns:
            try:
                scores[a, cell] = gradebook.find_grade(cell, nb, a, student.id).score
            except MissingEntry:
                scores[a, cell] = 0.0
        totals = [sum(v for (name, _), v in scores.items() if name == a.name) for a in chosen]
        rows.append([student.id] + [scores[a, cell] for a, _, cell in columns] + totals
                    + [sum(totals), sum(a.max_score for a in chosen)])
    return header, rows


class ExerciseCsvExport(ExportPlugin):
    """`nbgrader export`: one row per student, one column per exercise (default file grades.csv)."""

    def export(self, gradebook: Gradebook) -> None:
        """Write gradebook_rows to --to (grades.csv), limited to --assignment and --student where given."""
        dest = self.to or "grades.csv"
        header, rows = gradebook_rows(gradebook, [str(a) for a in self.assignment], [str(s) for s in self.student])
        self.log.info("Exporting one row per student, one column per exercise, to %s", dest)
        with open(dest, "w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(header)
            out.writerows([[f"{v:g}" if isinstance(v, float) else v for v in row] for row in rows])
