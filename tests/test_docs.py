"""The decisions file and the code agree: every decision the code cites exists, and every
test a decision names exists."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "decisions.md").read_text()


def test_decisions_cited_by_the_code_exist():
    defined = set(re.findall(r"^\*\*(D\d+)\.", DOC, flags=re.M))
    cited = set()
    for path in (ROOT / "ha3c_teach").rglob("*.py"):
        cited |= set(re.findall(r"decisions\.md[^\n]*?\b(D\d+)", path.read_text()))
        cited |= set(re.findall(r"\b(D\d+)\s*\(docs/decisions\.md\)", path.read_text()))
    assert cited, "the code cites no decision: the pattern above is stale"
    assert cited <= defined, f"cited but not written: {sorted(cited - defined)}"


def test_tests_named_by_the_decisions_exist():
    tests = {p.name: p.read_text() for p in (ROOT / "tests").glob("test_*.py")}
    current = None
    for m in re.finditer(r"`tests/(test_\w+\.py)(?:::(\w+))?`|`::(\w+)`", DOC):
        if m.group(1):
            current = m.group(1)
            assert current in tests, current
        name = m.group(2) or m.group(3)
        if name:
            assert f"def {name}(" in tests[current], f"{current}::{name}"


# ------------------------------------------------------------------ the README is the front door, docs/ the reference
README = (ROOT / "README.md").read_text()
PAGES = {p.name: p.read_text() for p in sorted((ROOT / "docs").glob("*.md"))}
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def prose(text: str) -> str:
    """`text` without fenced code blocks and code spans (where <, > and # are not markup)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    return re.sub(r"`[^`\n]*`", "", text)


def anchor(heading: str) -> str:
    """MyST's (and GitHub's) anchor of a heading: lower case, punctuation dropped, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", heading.replace("`", "").strip().lower()).replace(" ", "-")


def headings(text: str) -> list[tuple[int, str]]:
    return [(len(m.group(1)), m.group(2)) for m in re.finditer(r"^(#+) (.+)$", prose(text), flags=re.M)]


def test_readme_is_short_and_states_the_commands_ci_runs():
    assert len(README.splitlines()) <= 200, "the README is the front door: move reference material to docs/"
    for command in ("bash scripts/course.sh", "bash scripts/test.sh", "bash scripts/site.sh"):
        assert command in README, command
    assert "bash scripts/test.sh" in (ROOT / ".ci" / "run").read_text(), "CI no longer runs the README's test command"
    for script in ("course.sh", "test.sh", "site.sh"):
        assert (ROOT / "scripts" / script).is_file(), script


def test_readme_links_every_docs_page_and_every_link_resolves():
    linked = {t.split("#")[0] for t in LINK.findall(README)}
    assert {f"docs/{name}" for name in PAGES} <= linked, f"not linked from the README: {sorted({f'docs/{n}' for n in PAGES} - linked)}"
    sources = {ROOT / "README.md": README} | {ROOT / "docs" / n: t for n, t in PAGES.items()}
    for path, text in sources.items():
        for target in LINK.findall(prose(text)) + LINK.findall(text):
            if re.match(r"[a-z]+://", target):
                continue
            file, _, frag = target.partition("#")
            dest = (path.parent / file).resolve() if file else path
            assert dest.exists(), f"{path.name}: broken link {target}"
            if frag and dest.suffix == ".md":
                assert frag in {anchor(h) for _, h in headings(dest.read_text())}, f"{path.name}: no heading for {target}"


def test_docs_pages_start_with_a_title_and_what_they_cover():
    """The website renders docs/*.md: one '#' title, heading levels that never skip, a paragraph
    after the title, links between pages, and no raw HTML."""
    for name, text in PAGES.items():
        levels = [lvl for lvl, _ in headings(text)]
        assert text.startswith("# ") and levels.count(1) == 1, f"{name}: one '#' title, first"
        assert all(b <= a + 1 for a, b in zip(levels, levels[1:])), f"{name}: a heading level is skipped"
        first = text.split("\n\n")[1]
        assert not first.startswith(("#", "|", "*", "`")), f"{name}: the title is not followed by what the page covers"
        assert not re.search(r"</?[A-Za-z][^>]*>", prose(text)), f"{name}: raw HTML"


def package_map() -> dict[str, set[str]]:
    """The README's package table: the names in its first column, per layer (the bold rows), as paths within the
    layer without .py: `sweep/` names the folder, `(`grid.py`, ...)` after it the folder's modules, and
    `report/power.py` one module in a folder."""
    layers, layer = {}, None
    for row in re.findall(r"^\| (.+?) \|", README.split("## The package", 1)[1], flags=re.M):
        bold = re.match(r"\*\*[^*]+\*\* \(`ha3c_teach/(\w*)/?`\)$", row)
        if bold:
            layer = bold.group(1)
            layers[layer] = set()
        elif layer is not None:
            for folder, inner in re.findall(r"`(\w+)/` \(([^)]*)\)", row):
                layers[layer] |= {f"{folder}/{n.removesuffix('.py')}" for n in re.findall(r"`([^`]+)`", inner)}
            row = re.sub(r"(`\w+/`) \([^)]*\)", r"\1", row)
            layers[layer] |= {n.rstrip("/").removesuffix(".py") for n in re.findall(r"`([^`]+)`", row)}
    return layers


def test_package_map_names_every_module_in_its_layer():
    pkg = ROOT / "ha3c_teach"
    layers = package_map()
    assert set(layers) == {"", "lab", "course"}, sorted(layers)
    for layer, names in layers.items():
        folder = pkg / layer if layer else pkg
        modules = {p.stem for p in folder.glob("*.py") if not p.stem.startswith("__")}
        modules |= {p.name for p in folder.iterdir() if (p / "__init__.py").is_file() and p.name not in ("lab", "course")}
        if layer == "lab":                                     # the lab's folders: each of their modules is named
            modules |= {f"{p.parent.name}/{p.stem}" for p in folder.glob("*/*.py") if not p.stem.startswith("__")}
        assert modules == names, f"ha3c_teach/{layer}: missing {sorted(modules - names)}, not a module {sorted(names - modules)}"
