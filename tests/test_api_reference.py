"""The website's API reference is complete: every public class and function of every module, and every
public method of those classes, has a docstring and an entry on its module's page (autodoc lists only
members with a docstring, so a missing one silently drops a name from the reference)."""
import ast
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HTML = Path(os.environ.get("HA3C_SITE_HTML", ROOT / "site" / "_build" / "html"))       # as the built_site fixture
PACKAGE = ROOT / "ha3c_teach"


def public_names(path: Path) -> list[str]:
    """The module's own public classes and functions, and the public methods of those classes."""
    tree = ast.parse(path.read_text())
    names = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
            names.append(node.name)
            if isinstance(node, ast.ClassDef):
                names += [f"{node.name}.{m.name}" for m in node.body
                          if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef)) and not m.name.startswith("_")]
    return names


def modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name in ("__init__.py", "__main__.py"):
            continue
        out.append((".".join(path.relative_to(ROOT).with_suffix("").parts), path))
    return out


def test_every_public_name_has_a_docstring():
    missing = []
    for mod, path in modules():
        tree = ast.parse(path.read_text())
        for node in tree.body:                         # the module's own names (not classes inside functions)
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                for m in [node] + [m for m in node.body if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))]:
                    if not m.name.startswith("_") and ast.get_docstring(m) is None:
                        missing.append(f"{mod}.{node.name}" + ("" if m is node else f".{m.name}"))
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_") \
                    and ast.get_docstring(node) is None:
                missing.append(f"{mod}.{node.name}")
    assert not missing, f"{len(missing)} public names without a docstring: {sorted(set(missing))[:20]}"


def test_every_public_name_is_on_its_api_page(built_site):
    missing = {}
    for mod, path in modules():
        page = HTML / "_generated" / "api" / f"{mod}.html"
        if not page.exists():
            missing[mod] = ["(no page)"]
            continue
        text = page.read_text()
        lost = [n for n in public_names(path) if f'id="{mod}.{n}"' not in text]
        if lost:
            missing[mod] = lost
    assert not missing, "names missing from the API reference: " + "; ".join(
        f"{m}: {', '.join(v[:6])}" for m, v in sorted(missing.items()))


def test_notebook_pages_do_not_show_the_test_marker(built_site):
    """`# NBVAL_CHECK_OUTPUT` is for the test suite, not for a reader: the site hides it in code cells."""
    pages = sorted((HTML / "notebooks").glob("*.html"))
    assert len(pages) >= 9
    shown = [p.name for p in pages if "NBVAL_CHECK_OUTPUT" in p.read_text()]
    assert not shown, f"the test marker shows on {shown}"


def test_the_site_has_a_404_page_its_indexes_linked_and_says_where_to_start(built_site):
    assert 'href="index.html"' in (HTML / "404.html").read_text()
    api = (HTML / "_generated" / "api" / "index.html").read_text()
    assert "genindex.html" in api and "py-modindex.html" in api
    assert (HTML / "genindex.html").exists() and (HTML / "py-modindex.html").exists()
    landing = (HTML / "index.html").read_text()
    start = landing.find("Start here")
    assert 0 < start < landing.find('id="for-whom"') and "notebooks/00_overview.html" in landing[start:start + 400]
