"""Numbers in prose: every number a notebook's markdown states is carried by something beside it.

Each number (tests/prose_numbers.py says what counts) must do one of three things:

* appear in an output of the same notebook, at the rounding printed (or be a printed number rounded to fewer
  decimals);
* be computable from the shipped data by a line this test names (COMPUTED);
* carry a source in the allow-list beside this test (tests/prose_numbers_allowed.py): a paper table or section, a
  definition (a package default, an exercise's own input, a toy's parameter), a cited benchmark, another notebook.

The failure names the cell and the number.  HA3C_CHECK_NOTEBOOKS=<folder> runs the check on other copies of the
notebooks (an earlier commit's); the numbers it checked, per notebook, are printed with -s.
"""
import json
import os
from pathlib import Path

import pytest

import prose_numbers as pn
from prose_numbers_allowed import ALLOWED, COMPUTED

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = Path(os.environ.get("HA3C_CHECK_NOTEBOOKS", ROOT / "notebooks"))
STEMS = sorted(p.stem for p in (ROOT / "notebooks").glob("0[0-9]*.ipynb"))


def _computed(stem, token):
    entry = COMPUTED.get(stem, {}).get(token)
    if entry is None:
        return False
    _, line = entry
    values = line(ROOT)
    values = values if isinstance(values, (list, tuple, set)) else [values]
    return pn.carried(token, [f"{v:.{max(pn.decimals(token), 0)}f}" if isinstance(v, float) else str(v)
                              for v in values])


def unsupported(stem):
    """[(cell, number)] of the notebook's prose numbers that nothing carries, and the count of those checked."""
    cells = json.loads((NOTEBOOKS / f"{stem}.ipynb").read_text())["cells"]
    outputs = pn.printed(cells)
    allowed = ALLOWED.get(stem, {})
    bad, counts = [], {"printed": 0, "computed": 0, "allowed": 0}
    for i, c in enumerate(cells):
        if c["cell_type"] != "markdown":
            continue
        for token in pn.prose_numbers("".join(c["source"])):
            if pn.carried(token, outputs):
                counts["printed"] += 1
            elif _computed(stem, token):
                counts["computed"] += 1
            elif token in allowed:
                counts["allowed"] += 1
            else:
                bad.append((i, token))
    return bad, counts


@pytest.mark.parametrize("stem", STEMS)
def test_every_number_in_the_prose_is_carried(stem):
    bad, counts = unsupported(stem)
    print(f"{stem}: {sum(counts.values())} numbers checked: {counts}")
    assert not bad, (f"{stem}: numbers in the prose that no output prints, no named line computes and no allow-list "
                     "entry sources: " + ", ".join(f"cell {i}: {t}" for i, t in bad))


def test_every_allow_list_entry_names_its_source():
    for stem, entries in ALLOWED.items():
        assert stem in STEMS, stem
        for token, source in entries.items():
            assert isinstance(source, str) and len(source) > 8, (stem, token)


def test_the_rules_catch_what_they_should():
    # the forms of the defects this check was written for, and what it must let pass
    assert pn.prose_numbers("8,000 steps (2,000 of them uniformly random)") == ["8,000", "2,000"]
    assert pn.prose_numbers("differ (−1212.67 against −1200.80)") == ["1212.67", "1200.80"]
    assert not pn.carried("1003", ["1012", "1013", "541"])
    assert pn.carried("13.6", ["13.55"]) and pn.carried("1,290", ["1290"]) and pn.carried("0.0107", ["0.0107"])
    assert not pn.carried("13.5", ["13.55"]) and not pn.carried("14", ["13.4"])
    assert pn.prose_numbers("Table 6, §5.3, H.6, eq. 3, notebook 04, `Hopper-v4`, <https://x.org/1802.09477>") == []
    assert pn.prose_numbers("(Fujimoto et al., 2018)") == []
