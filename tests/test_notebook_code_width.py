"""The notebooks' code fits the column the website shows it in: 88 characters a line (Black's
default), comments included, so that no code block of a lesson scrolls sideways."""
import json
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
WIDTH = 88


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("0*.ipynb")), ids=lambda p: p.stem)
def test_every_code_line_fits_the_column(path):
    cells = json.loads(path.read_text())["cells"]
    long = [(i, line) for i, c in enumerate(cells) if c["cell_type"] == "code"
            for line in "".join(c["source"]).splitlines() if len(line) > WIDTH]
    assert not long, "\n".join(f"cell {i} ({len(line)} chars): {line}" for i, line in long[:10])

