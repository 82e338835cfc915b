"""The notebooks' checked outputs hold on any machine.

nbval compares the stored output of every cell marked ``# NBVAL_CHECK_OUTPUT`` with a fresh
run.  Such an output must not depend on the machine: not on a float's last digits (float
sums round differently with another CPU's vector width, BLAS or thread count), not on a
timing.  It prints a claim and the number it rests on, rounded so that it is stable: a
boolean, an integer, a bound, or a float with few significant digits.  This test reads the
stored outputs of every notebook and fails on what cannot be stable:

* a small number in scientific notation (``7e-16``: a rounding residue) that the cell's
  source does not state itself (a bound such as ``1e-9`` written in the source is a constant);
* a float with more than MAX_DIGITS significant digits;
* a timing: a number followed by a unit of time, or a rate per second.
"""
import json
import re
from pathlib import Path

import pytest
from nbcells import is_checked, output_text

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
MAX_DIGITS = 4          # 26.80 or -104.1 at most: a float's 5th digit is already a rounding matter

SCIENTIFIC = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?[eE][-+]?\d+(?![\w.])")
RESIDUE = re.compile(r"[eE]-")      # a negative exponent: a tiny number, the size of rounding
FLOAT = re.compile(r"(?<![\w.])[-+]?(\d+)\.(\d+)(?![\w.])")
TIMING = re.compile(r"(?<![\w.])\d+(?:\.\d+)?\s*(?:s|ms|us|µs|ns|sec|secs|seconds?|min|minutes?|h|hours?)\b"
                    r"|\b(?:it|steps?|updates?)/s\b", re.I)


def checked_cells(path):
    """(nbval's cell number, source, stored text) of each checked code cell of one notebook."""
    cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
    for n, c in enumerate(cells):
        if is_checked(c):
            yield n, "".join(c["source"]), output_text(c)


def significant_digits(whole: str, frac: str) -> int:
    digits = (whole + frac).lstrip("0")
    return len(digits) if digits else 1


def problems(source: str, text: str) -> list[str]:
    """What in one checked cell's stored output cannot be stable across machines."""
    found = []
    for m in SCIENTIFIC.finditer(text):
        if RESIDUE.search(m.group(0)) and m.group(0).lstrip("+-") not in source:
            found.append(f"scientific notation {m.group(0)!r} (a rounding residue? print a bound: gap < 1e-12)")
    for m in FLOAT.finditer(SCIENTIFIC.sub(" ", text)):
        if significant_digits(m.group(1), m.group(2)) > MAX_DIGITS:
            found.append(f"{m.group(0)!r} has more than {MAX_DIGITS} significant digits")
    for m in TIMING.finditer(text):
        found.append(f"a timing {m.group(0)!r}")
    return found


def test_the_rules_catch_what_they_should():
    # the output that failed on another CPU, and the forms each rule is for
    assert problems("print(f'{gap:.0e} (below 1e-9: {gap < 1e-9})')", "gap 7e-16 (below 1e-9: True)")
    assert problems("", "loss 1.64589") and problems("", "gap 1.2e-07")
    assert problems("", "this run took 84 s") and problems("", "1.46 ms per update") and problems("", "12 it/s")
    # ... and let pass what is stable: a bound stated in the source, booleans, integers, few digits
    assert not problems("print(f'gap below 1e-9: {gap < 1e-9}')", "gap below 1e-9: True")
    assert not problems("", "20,232 parameters; 3 seeds; return -104.1 ± 72.7; lr 0.0005; shape (256, 6, 11)")
    assert not problems("", "Hopper-v4 state (11,) float32; x1.9; 8,000 steps; 95% t interval")


# Known and being fixed: strict, so that the mark must go as soon as the notebook passes.
PENDING: dict[str, str] = {}          # notebook stem -> what it still prints
NOTEBOOK_PATHS = [pytest.param(p, id=p.stem, marks=[pytest.mark.xfail(strict=True, reason=PENDING[p.stem])]
                               if p.stem in PENDING else []) for p in sorted(NOTEBOOKS.glob("*.ipynb"))]


@pytest.mark.parametrize("path", NOTEBOOK_PATHS)
def test_checked_outputs_are_machine_independent(path):
    bad = [f"Cell {n}: {p}" for n, source, text in checked_cells(path) for p in problems(source, text)]
    assert not bad, f"{path.name}: checked outputs that another machine may print differently:\n" + "\n".join(bad)
