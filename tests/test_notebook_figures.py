"""Every notebook is committed with its figures: a notebook executed with a non-interactive
matplotlib backend (MPLBACKEND=Agg) stores none, and the website and a reader see no plots."""
import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_committed_notebook_holds_its_figures(path):
    cells = json.loads(path.read_text())["cells"]
    draws = sum("plt." in "".join(c["source"]) or "plot" in "".join(c["source"]) for c in cells if c["cell_type"] == "code")
    images = sum("image/png" in o.get("data", {}) for c in cells for o in c.get("outputs", []))
    assert not draws or images, (f"{path.name} draws in {draws} cells but stores no figure: execute it with an inline "
                                 "backend (not MPLBACKEND=Agg), e.g. `env -u MPLBACKEND jupyter nbconvert --execute --inplace`")


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("0*.ipynb")),
                         ids=lambda p: p.stem)
def test_every_figure_has_a_description(path):
    # MyST-NB writes mystnb.image.alt as the figure's alt text on the website: a sentence that reads it
    cells = json.loads(path.read_text())["cells"]
    figures = [i for i, c in enumerate(cells) if c["cell_type"] == "code"
               and any("image/png" in o.get("data", {}) for o in c.get("outputs", []))]
    missing = [i for i in figures
               if len(cells[i]["metadata"].get("mystnb", {}).get("image", {}).get("alt", "")) < 40]
    assert not missing, f"figure cells without a description: {missing}"
