"""The course site's own Sphinx extension (see site/conf.py).

- copies ../docs and ../notebooks/*.ipynb into the source folder, so their relative links keep working;
- writes the reference at build time: one page per module of ha3c_teach, grouped as the package is laid out (the
  CLI page is sphinx-argparse's, site/reference/cli.md);
- draws the running-time figure of the reproduction page from data/running_time/ with the package's own plot;
- folds each exercise's solution (read from notebooks/solutions/<notebook>.py) under its exercise cell;
- adds the "run it yourself" note to every notebook page and boxes its objectives and takeaways;
- fills the landing page's lesson table from the notebooks' titles;
- gives every decision of docs/decisions.md the anchor #dN and links each "DN" of the pages to it, code included.
"""
from __future__ import annotations

import html
import os
import re
import shutil
from pathlib import Path

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)

PACKAGE = "ha3c_teach"
MIRRORED = {"docs": "**/*", "notebooks": "*.ipynb"}      # beside site/, shown as pages
GEN = "_generated"
DECISIONS_DOC = "docs/decisions"
DECISION_HEADING = re.compile(r"^(?:##\s+|\*\*)D(\d+)\b", re.M)   # "## D12 ..." or "**D12. ...**"
DECISION_MENTION = re.compile(r"(?<![\w/#.-])D(\d+)(?![\w-])")
# Sub-packages in the order of the reference, with their titles; the package's top level comes first.
GROUPS = {"": "Algorithm and one run", "lab": "Lab: research tooling", "course": "Course helpers",
          "toys": "Toy MDPs"}


def _root(app) -> Path:
    return Path(app.srcdir).resolve().parent


def _write(path: Path, text: str) -> None:
    """Writes only on a change, so that an incremental build re-reads only what changed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


# ---------------------------------------------------------------------------------------------- sources
def mirror_sources(app, config) -> None:
    """Copies docs/ and notebooks/*.ipynb into site/docs and site/notebooks (ignored by git).

    Copies, not symbolic links: MyST resolves a link's target through symbolic links and would then find it outside
    the source folder.  Each copy keeps its file's time stamp, and unchanged files are left alone, so an
    incremental build re-reads only what changed; files gone from docs/ or notebooks/ go from the copy too.
    """
    src, root = Path(app.srcdir), _root(app)
    for name, pattern in MIRRORED.items():
        dst_dir = src / name
        if dst_dir.is_symlink():
            dst_dir.unlink()
        want = {p.relative_to(root / name): p for p in (root / name).glob(pattern) if p.is_file()}
        for rel, p in want.items():
            dst = dst_dir / rel
            if not dst.exists() or dst.stat().st_mtime != p.stat().st_mtime or dst.read_bytes() != p.read_bytes():
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(p, dst)
        if dst_dir.exists():
            for old in dst_dir.rglob("*"):
                if old.is_file() and old.relative_to(dst_dir) not in want:
                    old.unlink()
    dec = root / "docs" / "decisions.md"
    app.config.ha3c_decisions = sorted({int(n) for n in DECISION_HEADING.findall(dec.read_text())}) \
        if dec.exists() else []


# ---------------------------------------------------------------------------------------------- API pages
def modules(root: Path) -> dict[str, list[str]]:
    """Every module of the package, grouped by sub-package ('' for the top level), in name order.

    Read from the files, not from pkgutil, so that a sub-package without an __init__.py (a namespace package) is
    listed too; a module or folder whose name starts with "_" is private and left out.
    """
    groups: dict[str, list[str]] = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts) or "__pycache__" in path.parts:
            continue
        group = parts[1] if len(parts) > 2 or (len(parts) == 2 and path.name == "__init__.py") else ""
        groups.setdefault(group, []).append(".".join(parts))
    return {g: sorted(set(m)) for g, m in groups.items()}


def write_api(app) -> None:
    out = Path(app.srcdir) / GEN / "api"
    groups = modules(_root(app))
    order = list(GROUPS) + sorted(g for g in groups if g not in GROUPS)
    lines = ["# Package reference", "",
             f"Generated from the docstrings of `{PACKAGE}` at build time: one page per module, grouped as the "
             "package is laid out. Every name in one list: {ref}`genindex`; every module: {ref}`modindex`.", ""]
    for group in order:
        if group not in groups:
            continue
        title = GROUPS.get(group, f"{PACKAGE}.{group}")
        lines += [f"## {title}", "", "```{toctree}", ":maxdepth: 1", ""] + groups[group] + ["```", ""]
        for name in groups[group]:
            # A package's page holds its docstring, and its members only where its __init__ defines some (the
            # lab's sweep/, report/, bench/ hold their command there); what a package re-exports is documented on
            # its module's page.
            folder = _root(app) / Path(*name.split("."))
            reexports = folder.is_dir() and not re.search(r"^(def|class) [A-Za-z]", (folder / "__init__.py").read_text(), re.M)
            _write(out / f"{name}.rst", f"{name}\n{'=' * len(name)}\n\n.. automodule:: {name}\n"
                   + ("   :no-members:\n" if reexports else ""))
    _write(out / "index.md", "\n".join(lines))
    keep = {f"{n}.rst" for g in groups.values() for n in g} | {"index.md"}
    for old in out.iterdir():                          # a module that moved or went away loses its page
        if old.name not in keep:
            old.unlink()


def _clean_rst(text: str) -> bool:
    """Whether plain docutils parses `text` with no warning (the package's docstrings are written as plain text)."""
    import io

    from docutils.core import publish_doctree
    stream = io.StringIO()
    try:
        publish_doctree(text, settings_overrides={"report_level": 2, "halt_level": 5, "warning_stream": stream,
                                                  "file_insertion_enabled": False, "raw_enabled": False})
    except Exception:                                   # noqa: BLE001 - any failure means "not clean"
        return False
    return stream.getvalue() == ""


def _as_rst(lines: list[str]) -> list[str]:
    """The package's plain-text docstrings made reStructuredText without changing what they say: a |x| (an absolute
    value, reST's substitution syntax) and a lone * keep their characters, and lines indented under a paragraph (a
    formula, a command, a table) become a literal block after it, shown as written."""
    out, last, block = [], None, None      # last: (index in out, indent) of the last text line; block: its indent
    for line in lines:
        indent = len(line) - len(line.lstrip())
        if block is not None and line.strip() and indent < block:
            if out[-1].strip():
                out.append("")                  # the literal block ends: a blank line before the text goes on
            block = None
        if block is not None or not line.strip():
            out.append(line)
            continue
        if last is not None and indent > last[1]:   # indented under a paragraph: a literal block
            i = last[0]
            text = out[i].rstrip()
            out[i] = text[:-1] + "::" if text.endswith(":") else text + " ::"
            if out[-1].strip():
                out.append("")
            out.append(line)
            block = indent
            continue
        parts = re.split(r"(``[^`]*``|`[^`]*`)", line)          # inline literals stay as they are
        out.append("".join(c if c.startswith("`") else re.sub(r"(?<!\\)([|*])", r"\\\1", c) for c in parts))
        last = (len(out) - 1, indent)
    return out


def plain_docstrings(app, what, name, obj, options, lines) -> None:
    """Docstrings render as reStructuredText: the package writes them as plain text ('|w - phi|', an indented
    formula), which _as_rst makes clean; one that is still not clean is shown as written."""
    if not lines or _clean_rst("\n".join(lines)):
        return
    fixed = _as_rst(lines)
    if _clean_rst("\n".join(fixed)):
        lines[:] = fixed
    else:
        lines[:] = [".. code-block:: text", "   :class: docstring-plain", ""] + \
                   [f"   {line}" if line.strip() else "" for line in lines] + [""]


# ---------------------------------------------------------------------------------------------- figures
def write_figures(app) -> None:
    import json

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ha3c_teach.lab.bench import running_time
    src = _root(app) / "data" / "running_time" / "halfcheetah-v4.json"
    rt = json.loads(src.read_text())
    out = Path(app.srcdir) / GEN / "running_time.png"
    ax = running_time.plot(rt)
    fig = ax.figure if hasattr(ax, "figure") else plt.gcf()
    fig.tight_layout()
    tmp = out.with_suffix(".tmp.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    if out.exists() and out.read_bytes() == tmp.read_bytes():
        tmp.unlink()
    else:
        tmp.replace(out)
    _write(Path(app.srcdir) / GEN / "running_time_table.txt", running_time.format_table(rt).rstrip() + "\n")


def generate(app) -> None:
    write_api(app)
    write_figures(app)


# ---------------------------------------------------------------------------------------------- lessons
LESSONS_MARK = "<!-- lessons -->"


def lesson_rows(root: Path) -> str:
    """The landing page's lesson table: every notebook in file order, with its title and its first sentence."""
    import json
    rows = ["| notebook | what it teaches |", "|---|---|"]
    for path in sorted((root / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        md = ["".join(c["source"]) for c in cells if c["cell_type"] == "markdown"]
        title = next((m.group(1) for t in md for m in [re.search(r"^#\s+(.+)$", t, re.M)] if m), path.stem)
        label, _, rest = title.partition(" — ")
        text = rest or title
        rows.append(f"| [{label if rest else path.stem}](notebooks/{path.name}) | {text.replace('|', '&#124;')} |")
    return "\n".join(rows)


def fill_lessons(app, docname, source) -> None:
    if docname == "index" and LESSONS_MARK in source[0]:
        source[0] = source[0].replace(LESSONS_MARK, lesson_rows(_root(app)))


# ---------------------------------------------------------------------------------------------- solutions
SOLUTION_START = re.compile(r"^# Exercise\s+(\w+)\b", re.M)


def solution_sections(path: Path) -> list[tuple[str, str]]:
    """(label, code) of each '# Exercise X.' section of a solutions file, up to the next one or `def check`."""
    text = path.read_text()
    starts = list(SOLUTION_START.finditer(text))
    end_all = re.search(r"^def check\(", text, re.M)
    out = []
    for i, m in enumerate(starts):
        end = starts[i + 1].start() if i + 1 < len(starts) else (end_all.start() if end_all else len(text))
        out.append((m.group(1), text[m.start():end].rstrip() + "\n"))
    return out


def _is_exercise_cell(node) -> bool:
    return isinstance(node, nodes.container) and "cell" in node["classes"] and "tag_exercise" in node["classes"]


def fold_solutions(app, doctree) -> None:
    docname = app.env.docname
    if not docname.startswith("notebooks/") or docname.count("/") != 1:
        return
    stem = docname.split("/", 1)[1]
    cells = [n for n in doctree.findall(_is_exercise_cell)]
    if not cells:
        return
    sol_file = _root(app) / "notebooks" / "solutions" / f"{stem}.py"
    if not sol_file.exists():
        logger.warning(f"{docname}: {len(cells)} exercise cells but no notebooks/solutions/{stem}.py",
                       location=docname)
        return
    sections = solution_sections(sol_file)
    if len(sections) != len(cells):
        logger.warning(f"{docname}: {len(cells)} cells tagged 'exercise' but {len(sections)} '# Exercise' "
                       f"sections in notebooks/solutions/{stem}.py", location=docname)
    by_label = dict(sections)
    for i, cell in enumerate(cells):
        # The section the cell names ("# Exercise B: ..."), else the one in the same place.
        source = next(iter(cell.findall(nodes.literal_block)), None)
        named = re.search(r"Exercise\s+(\w+)", source.astext()) if source is not None else None
        if named and named.group(1) in by_label:
            label = named.group(1)
        elif i < len(sections):
            label = sections[i][0]
        else:
            continue
        code = by_label[label]
        box = nodes.container(classes=["ha3c-solution"])
        box += nodes.raw("", f'<details class="solution"><summary>Solution to exercise {html.escape(label)} '
                             f'<span class="solution-src">(notebooks/solutions/{stem}.py)</span></summary>',
                         format="html")
        block = nodes.literal_block(code, code, language="python")
        box += block
        box += nodes.raw("", "</details>", format="html")
        cell.parent.insert(cell.parent.index(cell) + 1, box)


# ---------------------------------------------------------------------------------------------- run note
def run_note(app, doctree) -> None:
    docname = app.env.docname
    if not docname.startswith("notebooks/") or docname.count("/") != 1:
        return
    nb = f"{docname}.ipynb"
    note = nodes.admonition(classes=["tip", "run-it-yourself"])
    note += nodes.title("", "Run it yourself")
    para = nodes.paragraph()
    para += nodes.Text("This page shows the outputs the notebook was committed with. Three ways to run it: "
                       "from a clone of the repository (the set-up once),")
    note += para
    cmds = f"bash scripts/setup.sh\n. .venv/bin/activate\njupyter lab {nb}\n"
    note += nodes.literal_block(cmds, cmds, language="bash")
    para = nodes.paragraph()
    para += nodes.Text("or from the installed package, in any folder (its notebooks, their solutions and the "
                       "shipped runs come with it; the wheel is built in a clone with pip wheel --no-deps -w dist .),")
    note += para
    cmds = (f"pip install torch==2.13.0 dist/ha3c_teach-*.whl\nha3c-teach notebooks course\n"
            f"jupyter lab course/{nb.split('/')[-1]}\n")
    note += nodes.literal_block(cmds, cmds, language="bash")
    para = nodes.paragraph()
    para += nodes.Text("or read it here, as it is.")
    note += para
    para = nodes.paragraph()
    para += nodes.Text("Headless: ")
    para += nodes.literal("", f"jupyter nbconvert --to notebook --execute --output-dir course_output {nb}")
    para += nodes.Text("; with ")
    para += nodes.literal("", "HA3C_FULL=1")
    para += nodes.Text(" in the environment it runs the full budgets (hours).")
    note += para
    top = next(iter(doctree.findall(nodes.section)), None)
    if top is None:
        return
    box_sections(top)
    # At the end of the notebook's introduction (objectives, prerequisites, time): before its first code cell or
    # section.
    first = next((i for i, c in enumerate(top.children) if isinstance(c, nodes.section) or
                  (isinstance(c, nodes.container) and "cell" in c["classes"])), len(top.children))
    top.insert(first, note)


BOXED = (("learning objectives", "learning-objectives"), ("key takeaways", "key-takeaways"))


def _bold_lead(node) -> str | None:
    """The text of the bold words that open a paragraph ("**Learning objectives.** ..."), lower case, or None."""
    if not isinstance(node, nodes.paragraph):
        return None
    head = next((c for c in node.children if not (isinstance(c, nodes.Text) and not c.strip())), None)
    return head.astext().strip().lower() if isinstance(head, nodes.strong) else None


def box_sections(top) -> None:
    """Gives the objectives and the takeaways of a notebook a class (site.css draws the box), whether each is a
    section ("## Key takeaways") or a bold-led paragraph with the list that follows it ("**Learning objectives.**
    After this notebook you can" and its numbered list)."""
    for sec in top.findall(nodes.section):
        head = sec[0].astext().strip().lower()
        for text, cls in BOXED:
            if head.startswith(text):
                sec["classes"].append(cls)
    for parent in list(top.findall(nodes.Element)):
        for text, cls in BOXED:
            start = next((i for i, c in enumerate(parent.children)
                          if (_bold_lead(c) or "").startswith(text)), None)
            if start is None:
                continue
            end = start + 1                             # the paragraph, and the list that follows it if any
            if end < len(parent.children) and isinstance(parent[end], (nodes.bullet_list, nodes.enumerated_list)):
                end += 1
            box = nodes.container(classes=[cls])
            box.extend(parent.children[start:end])
            parent[start:end] = [box]


# ---------------------------------------------------------------------------------------------- decisions
def decision_anchors(app, doctree) -> None:
    """Each decision (a paragraph opening with a bold "D12.", or a heading "D12 ...") gets the anchor #d12."""
    if app.env.docname != DECISIONS_DOC:
        return
    std = app.env.domains.standard_domain
    for node in doctree.findall(lambda n: isinstance(n, (nodes.section, nodes.paragraph))):
        if isinstance(node, nodes.section):
            head = node[0]
        else:                                           # MyST may open a paragraph with an empty text node
            head = next((c for c in node.children if not (isinstance(c, nodes.Text) and not c.strip())), None)
            if not isinstance(head, nodes.strong):
                continue
        m = re.match(r"D(\d+)\b", head.astext())
        if not m:
            continue
        anchor = f"d{m.group(1)}"
        if anchor in doctree.ids:
            logger.warning(f"{DECISIONS_DOC}: decision D{m.group(1)} appears twice", location=node)
            continue
        node["ids"].insert(0, anchor)
        doctree.ids[anchor] = node
        head["classes"].append("decision-head")       # its own number is not linked to itself
        if isinstance(node, nodes.paragraph):
            head += nodes.reference("", "#", refuri=f"#{anchor}", classes=["decision-anchor"],
                                    reftitle=f"Link to D{m.group(1)}")
        std.labels[anchor] = (DECISIONS_DOC, anchor, head.astext().rstrip("#").strip())
        std.anonlabels[anchor] = (DECISIONS_DOC, anchor)


def _skip(node) -> bool:
    p = node.parent
    while p is not None:
        if isinstance(p, (nodes.reference, nodes.literal_block, nodes.title, nodes.raw, nodes.FixedTextElement,
                          nodes.literal)) or "decision-head" in p.get("classes", ()):
            return True
        p = p.parent
    return False


def link_decisions(app, doctree, docname) -> None:
    known = set(app.config.ha3c_decisions)
    if not known or app.builder.format != "html":
        return
    base = app.builder.get_relative_uri(docname, DECISIONS_DOC)
    for text in list(doctree.findall(nodes.Text)):
        if text.parent is None or not DECISION_MENTION.search(text) or _skip(text):
            continue
        s, pos, new = str(text), 0, []
        for m in DECISION_MENTION.finditer(s):
            if int(m.group(1)) not in known:
                continue
            new.append(nodes.Text(s[pos:m.start()]))
            uri = f"#d{m.group(1)}" if docname == DECISIONS_DOC else f"{base}#d{m.group(1)}"
            new.append(nodes.reference(m.group(0), m.group(0), refuri=uri, classes=["decision-ref"],
                                       internal=True))
            pos = m.end()
        if not new:
            continue
        new.append(nodes.Text(s[pos:]))
        text.parent.replace(text, new)


PRE = re.compile(r"(<pre[^>]*>)(.*?)(</pre>)", re.S)
TAG_OR_TEXT = re.compile(r"(<[^>]+>)|([^<]+)")


def link_decisions_in_code(app, exc) -> None:
    """Links 'DN' inside the highlighted code of every page (notebook cells, source pages) to its decision."""
    if exc is not None or app.builder.format != "html":
        return
    known = set(app.config.ha3c_decisions)
    out = Path(app.outdir)
    target = out / (DECISIONS_DOC + ".html")
    for page in out.rglob("*.html"):
        text = page.read_text()
        if "<pre" not in text or not DECISION_MENTION.search(text):
            continue
        rel = os.path.relpath(target, page.parent).replace(os.sep, "/")

        def code(m, rel=rel):
            def piece(t):
                if t.group(1):
                    return t.group(1)
                return DECISION_MENTION.sub(
                    lambda d: (f'<a class="decision-ref" href="{rel}#d{d.group(1)}">{d.group(0)}</a>'
                               if int(d.group(1)) in known else d.group(0)), t.group(2))
            return m.group(1) + TAG_OR_TEXT.sub(piece, m.group(2)) + m.group(3)

        new = PRE.sub(code, text)
        if new != text:
            page.write_text(new)


# ------------------------------------------------------------------------------------------ test markers
MARKER = "# NBVAL_CHECK_OUTPUT"


def hide_test_markers(app, doctree) -> None:
    """`# NBVAL_CHECK_OUTPUT` tells the test suite to compare a cell's output; it is not course content, so the
    notebook pages show the cell without it."""
    if not app.env.docname.startswith("notebooks/"):
        return
    for block in list(doctree.findall(nodes.literal_block)):
        text = block.astext()
        if MARKER not in text:
            continue
        kept = "\n".join(line for line in text.split("\n") if line.strip() != MARKER)
        block.children = [nodes.Text(kept)]
        block.rawsource = kept


# ---------------------------------------------------------------------------------------------- source pages
def source_titles(app, pagename, templatename, context, doctree):
    """A module's highlighted source (sphinx.ext.viewcode's _modules/ pages) is titled "Source of <module>", so that
    it does not share its title with the module's API page in the browser tab, the history and search."""
    if pagename.startswith("_modules/") and pagename != "_modules/index" and context.get("title"):
        context["title"] = f"Source of {context['title']}"


def setup(app):
    app.add_config_value("ha3c_decisions", [], "env")
    app.connect("config-inited", mirror_sources)
    app.connect("builder-inited", generate)
    app.connect("source-read", fill_lessons)
    app.connect("autodoc-process-docstring", plain_docstrings)
    app.connect("doctree-read", fold_solutions)
    app.connect("doctree-read", run_note)
    app.connect("doctree-read", hide_test_markers)
    app.connect("doctree-read", decision_anchors)
    app.connect("doctree-resolved", link_decisions)
    app.connect("build-finished", link_decisions_in_code)
    app.connect("html-page-context", source_titles)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
