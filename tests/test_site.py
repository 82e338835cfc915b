"""The course website, read the way a person reads it: in a real (headless) browser.

Builds site/_build/html with scripts/site.sh when it is missing (the built_site fixture), serves it on 127.0.0.1 and drives Debian's Chromium
with Playwright (`playwright install` downloads its own browsers from outside the package registries; Debian's
`apt-get install chromium` does not; `bash scripts/site.sh --browser` installs it).  Every request to another host
is blocked and fails the test.  Screenshots of the landing page and of notebook 01 go to $HA3C_SITE_ARTIFACTS
(default site/_build/screenshots).
"""
import functools
import html.parser
import http.server
import os
import re
import shutil
import threading
import urllib.parse
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HTML = Path(os.environ.get("HA3C_SITE_HTML", ROOT / "site" / "_build" / "html"))     # another build, to check the checks
ARTIFACTS = Path(os.environ.get("HA3C_SITE_ARTIFACTS", ROOT / "site" / "_build" / "screenshots"))
NB01 = "notebooks/01_fibonacci.html"

sync_api = pytest.importorskip("playwright.sync_api", reason="the docs extra: pip install -e '.[docs]'")


def _chromium():
    for path in (os.environ.get("HA3C_CHROMIUM"), shutil.which("chromium"), shutil.which("chromium-browser"),
                 "/usr/bin/chromium"):
        if path and Path(path).exists():
            return path
    if os.environ.get("CI"):
        pytest.fail("no Chromium: bash scripts/site.sh --browser installs Debian's")
    pytest.skip("no Chromium (Debian: apt-get install chromium, or set HA3C_CHROMIUM)")


@pytest.fixture(scope="module")
def site(built_site):
    handler = functools.partial(_QuietHandler, directory=str(HTML))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=_chromium(), args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


class Visit:
    """A browser page whose requests to any host but 127.0.0.1 are blocked and recorded, with its errors."""

    def __init__(self, browser):
        self.outside, self.errors = [], []
        self.context = browser.new_context(viewport={"width": 1280, "height": 900})
        self.context.route("**/*", self._route)
        self.page = self.context.new_page()
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(f"console.error: {m.text}"))

    def _route(self, route):
        url = route.request.url
        if urllib.parse.urlsplit(url).hostname == "127.0.0.1" or url.startswith(("data:", "blob:", "about:")):
            route.continue_()
        else:
            self.outside.append(url)
            route.abort()

    def close(self):
        self.context.close()


@pytest.fixture
def visit(browser):
    v = Visit(browser)
    yield v
    v.close()


class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k == "id" or (k == "name" and tag == "a"):
                self.ids.add(v)


@functools.lru_cache(maxsize=None)
def _ids(path: Path) -> frozenset:
    p = _Ids()
    p.feed(path.read_text(errors="replace"))
    return frozenset(p.ids)


def _pages():
    return sorted(str(p.relative_to(HTML)) for p in HTML.rglob("*.html") if "_static" not in p.parts)


def _check_page(v: Visit, base: str, rel: str) -> list[str]:
    problems = []
    resp = v.page.goto(base + rel, wait_until="load")
    if resp is None or resp.status != 200:
        return [f"HTTP {resp.status if resp else None}"]
    if v.page.locator(".math").count():
        try:
            v.page.wait_for_function("window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=20000)
            v.page.evaluate("MathJax.startup.promise")
        except sync_api.Error as e:
            problems.append(f"MathJax did not start: {str(e).splitlines()[0]}")
        n_math, n_out, n_err = v.page.evaluate(
            "[document.querySelectorAll('.math').length, document.querySelectorAll('mjx-container').length,"
            " document.querySelectorAll('mjx-merror').length]")
        if n_out < n_math or n_err:
            problems.append(f"math: {n_math} .math elements, {n_out} rendered by MathJax, {n_err} errors")
    broken = v.page.evaluate("""async () => {
        const bad = [];
        for (const img of document.images) {
            img.loading = 'eager';
            if (!img.complete) await new Promise(r => { img.onload = r; img.onerror = r; });
            if (!(img.naturalWidth > 0 && img.naturalHeight > 0)) bad.push(img.getAttribute('src'));
        }
        return bad; }""")
    problems += [f"image with no size: {src}" for src in broken]
    for href in set(v.page.eval_on_selector_all("a[href]", "els => els.map(e => e.href)")):
        parts = urllib.parse.urlsplit(href)
        if parts.scheme not in ("http", "https") or parts.netloc != urllib.parse.urlsplit(base).netloc:
            continue
        target = HTML / urllib.parse.unquote(parts.path).lstrip("/")
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            problems.append(f"broken link: {href}")
        elif parts.fragment and target.suffix == ".html" and \
                urllib.parse.unquote(parts.fragment) not in _ids(target):
            problems.append(f"broken fragment: {href}")
    return problems


def test_every_page_loads_clean(site, visit):
    pages = _pages()
    assert "index.html" in pages and NB01 in pages and "docs/decisions.html" in pages
    failures = {}
    for rel in pages:
        visit.errors.clear()
        visit.outside.clear()
        problems = _check_page(visit, site, rel) + list(visit.errors)
        problems += [f"request outside the site (blocked): {url}" for url in sorted(set(visit.outside))]
        if problems:
            failures[rel] = problems
    assert not failures, "\n".join(f"{rel}: {p}" for rel, ps in failures.items() for p in ps[:5])


def _search(visit, site, term):
    visit.page.goto(f"{site}search.html?q={term}")
    # The summary line is made empty when the search starts and filled once the last result is listed
    # ("Search finished, ..." or "did not match"): wait for its text, not for the first hit.
    visit.page.wait_for_function(
        "(() => { const s = document.querySelector('#search-results .search-summary');"
        " return s !== null && s.innerText.trim() !== ''; })()",
        timeout=60000)
    return visit.page.eval_on_selector_all("#search-results ul.search li a", "els => els.map(e => e.href)")


@pytest.mark.parametrize("term, page", [("LAP", "notebooks/04_ha3c_mujoco.html"), ("Fibonacci", NB01)])
def test_search_finds_the_right_page(site, visit, term, page):
    hits = _search(visit, site, term)
    assert hits, f"no search result for {term!r}"
    assert any(urllib.parse.urlsplit(h).path.lstrip("/") == page for h in hits), (term, hits[:10])
    # the lesson that teaches the concept comes first, before the API entries whose names contain it
    assert urllib.parse.urlsplit(hits[0]).path.lstrip("/") == page, (term, hits[:5])
    assert not visit.errors and not visit.outside


def test_slider_moves_the_displayed_value(site, visit):
    visit.page.goto(site + NB01)
    readout = visit.page.locator(".widget-slider .widget-readout").first
    readout.wait_for(state="visible", timeout=30000)
    before = readout.inner_text()
    handle = visit.page.locator(".widget-slider .noUi-handle").first
    handle.scroll_into_view_if_needed()
    handle.focus()
    for _ in range(5):
        visit.page.keyboard.press("ArrowRight")
    assert readout.inner_text() != before, f"the readout stayed at {before!r}"
    box = handle.bounding_box()
    visit.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    visit.page.mouse.down()
    visit.page.mouse.move(box["x"] - 150, box["y"] + box["height"] / 2, steps=5)
    visit.page.mouse.up()
    dragged = readout.inner_text()
    assert dragged not in (before,), f"dragging left the readout at {dragged!r}"
    assert not visit.errors and not visit.outside


def test_solution_is_folded_and_opens_on_a_click(site, visit):
    visit.page.goto(site + NB01)
    details = visit.page.locator("details.solution")
    assert details.count() >= 2, "notebook 01 has two exercises, each with its solution"
    first = details.first
    code = first.locator("pre")
    assert first.get_attribute("open") is None and not code.is_visible(), "a solution shows before any click"
    assert "def b_return" in code.text_content()        # notebooks/solutions/01_fibonacci.py, exercise A
    assert visit.page.locator(".cell .highlight button.copybtn").count() > 0, "code cells have a copy button"
    first.locator("summary").click()
    assert first.get_attribute("open") is not None and code.is_visible()
    first.locator("summary").click()
    assert first.get_attribute("open") is None and not code.is_visible()
    # Every exercise cell of every notebook page is followed by its folded solution.
    for rel in (p for p in _pages() if p.startswith("notebooks/")):
        visit.page.goto(site + rel)
        n_ex = visit.page.locator(".cell.tag_exercise").count()
        n_sol = visit.page.locator(".cell.tag_exercise + .ha3c-solution details.solution:not([open])").count()
        assert n_ex == n_sol, f"{rel}: {n_ex} exercises, {n_sol} folded solutions"
        # A cell that names its exercise ("# Exercise B: ...") is followed by that exercise's solution.
        pairs = visit.page.eval_on_selector_all(".cell.tag_exercise", """cells => cells.map(c => [
            (c.querySelector('pre') || c).textContent.match(/Exercise\\s+(\\w+)/)?.[1] ?? null,
            c.nextElementSibling.querySelector('summary').textContent])""")
        for named, summary in pairs:
            assert named is None or f"exercise {named} " in summary, (rel, named, summary)


def test_notebook_pages_say_how_to_run_them_and_what_they_teach(site, visit):
    for rel in (p for p in _pages() if p.startswith("notebooks/")):
        visit.page.goto(site + rel)
        note = visit.page.locator(".run-it-yourself")
        assert note.count() == 1, rel
        assert f"jupyter lab {rel[:-5]}.ipynb" in note.inner_text(), rel
        h2 = [t.strip().rstrip("#").strip().lower() for t in visit.page.locator("article section h2").all_inner_texts()]
        takeaways = [i for i, h in enumerate(h2) if h.startswith("key takeaways")]
        assert takeaways, f"{rel}: no 'Key takeaways' heading in {h2}"
        # Takeaways at the bottom: at most "References" and "Where next" after them.
        assert len(h2) - 1 - takeaways[-1] <= 2, f"{rel}: key takeaways not at the bottom: {h2}"
        # Objectives at the top: boxed, before the first section, and before the run-it-yourself note.
        order = visit.page.evaluate("""() => {
            const box = document.querySelector('.learning-objectives'), h2 = document.querySelector('article section h2'),
                  note = document.querySelector('.run-it-yourself');
            if (!box) return null;
            const before = (a, b) => !b || (a.compareDocumentPosition(b) & Node.DOCUMENT_POSITION_FOLLOWING) > 0;
            return [box.textContent.slice(0, 40), before(box, h2), before(box, note)]; }""")
        assert order is not None, f"{rel}: no learning objectives"
        assert order[0].strip().lower().startswith("learning objectives") and order[1] and order[2], (rel, order)


def test_decisions_are_linked_from_code(site, visit):
    visit.page.goto(site + "docs/decisions.html#d3")
    assert visit.page.locator("#d3").is_visible()
    # A D-number in shown code (a source page, a code cell) links to its decision.
    in_code = [p for p in _pages() if any('class="decision-ref"' in pre for pre in
                                          re.findall(r"<pre.*?</pre>", (HTML / p).read_text(), re.S))]
    assert any(p.startswith("_modules/") for p in in_code), in_code
    visit.page.goto(site + "_generated/api/ha3c_teach.agent.html")
    ref = visit.page.locator("a.decision-ref").first
    ref.click()
    visit.page.wait_for_load_state()
    frag = urllib.parse.urlsplit(visit.page.url).fragment
    assert visit.page.url.split("#")[0].endswith("docs/decisions.html") and frag.startswith("d")
    assert visit.page.locator(f"#{frag}").is_visible()


def test_screenshots(site, visit):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    visit.page.goto(site + "index.html")
    visit.page.screenshot(path=str(ARTIFACTS / "landing.png"), full_page=True)
    visit.page.goto(site + NB01)
    visit.page.locator(".widget-slider").first.wait_for(state="visible", timeout=30000)
    visit.page.evaluate("MathJax.startup.promise")
    visit.page.screenshot(path=str(ARTIFACTS / "notebook_01.png"))
    visit.page.locator(".widget-slider").first.scroll_into_view_if_needed()
    visit.page.screenshot(path=str(ARTIFACTS / "notebook_01_slider.png"))
    sol = visit.page.locator("details.solution").first
    sol.locator("summary").click()
    sol.scroll_into_view_if_needed()
    visit.page.screenshot(path=str(ARTIFACTS / "notebook_01_solution.png"))
    for name in ("landing.png", "notebook_01.png"):
        assert (ARTIFACTS / name).stat().st_size > 10_000


def test_navigation_opens_on_a_narrow_screen(site, browser):
    v = Visit(browser)
    try:
        v.page.set_viewport_size({"width": 400, "height": 800})
        v.page.goto(site + NB01)
        assert not v.page.locator("#pst-primary-sidebar-modal").evaluate("d => d.open")
        v.page.locator(".bd-header-article .primary-toggle").first.click()
        link = v.page.locator("#pst-primary-sidebar-modal a[href*='04_ha3c_mujoco']").first
        link.wait_for(state="visible", timeout=5000)
        link.click()
        v.page.wait_for_load_state()
        assert v.page.url.split("#")[0].endswith("notebooks/04_ha3c_mujoco.html")
        assert not v.errors and not v.outside
    finally:
        v.close()


def _text(markup: str) -> str:
    """What a reader reads of some HTML: the tags dropped, the entities decoded."""
    return html.unescape(re.sub(r"<[^>]+>", "", markup))


def _title(path: Path) -> str:
    return re.search(r"<title>(.*?)</title>", path.read_text(), re.S).group(1).strip()


def test_the_cli_reference_shows_every_command_and_option(built_site):
    # sphinx-argparse renders the package's own parser: every (sub)command gets its heading, every option its
    # entry, written as typed (no "--" turned into a dash)
    import argparse

    from ha3c_teach.lab.cli import build_parser
    page = (HTML / "reference" / "cli.html").read_text()
    text = _text(page)
    shown = {opt.strip() for kbd in re.findall(r"<kbd>(.*?)</kbd>", page) for opt in kbd.split(",")}
    missing, todo = [], [([], build_parser())]
    while todo:
        path, parser = todo.pop()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo += [(path + [name], sub) for name, sub in action.choices.items()]
            for opt in action.option_strings:
                if opt not in shown and opt not in ("-h", "--help"):
                    missing.append((" ".join(path), opt))
        anchor = "-".join(["python-m-ha3c_teach", *path])
        if path and f'id="{anchor}"' not in page:
            missing.append((" ".join(path), "(its section)"))
    assert not missing, missing[:10]
    assert "–algos" not in text and "--algos" in text


def _content_pages():
    skip = ("genindex.html", "search.html", "py-modindex.html", "404.html")
    return [p for p in _pages() if not p.endswith(skip) and not p.startswith(("_sources", "_images"))]


def test_no_page_is_wider_than_a_phone(site, browser):
    # At 400 px nothing but a code block's own box may scroll sideways: long names, signatures and inline code wrap.
    v = Visit(browser)
    try:
        v.page.set_viewport_size({"width": 400, "height": 800})
        wide = {}
        for rel in _content_pages():
            v.page.goto(site + rel, wait_until="load")
            width, culprit = v.page.evaluate("""() => {
                const w = document.documentElement.scrollWidth;
                let worst = null, right = 0;
                for (const el of document.querySelectorAll('article *')) {
                    if (el.closest('pre, .highlight, mjx-container, table, .MathJax')) continue;
                    const r = el.getBoundingClientRect().right;
                    if (r > right) { right = r; worst = el.tagName + '.' + el.className + ': '
                                     + (el.textContent || '').trim().slice(0, 60); }
                }
                return [w, right > 401 ? worst : null]; }""")
            if width > 401 or culprit:
                wide[rel] = (width, culprit)
        assert not wide, "\n".join(f"{rel}: {w} px, widest {c}" for rel, (w, c) in list(wide.items())[:12])
        assert len(_content_pages()) > 50
    finally:
        v.close()


def test_every_notebook_figure_has_alt_text(built_site):
    # the description, not the file's path
    for page in sorted((HTML / "notebooks").glob("0*.html")):
        imgs = re.findall(r"<img\b[^>]*>", page.read_text())
        assert imgs, page.name
        for tag in imgs:
            alt = re.search(r'\balt="([^"]*)"', tag)
            src = re.search(r'\bsrc="([^"]*)"', tag)
            assert alt and len(alt.group(1)) > 20 and alt.group(1) != (src.group(1) if src else None), (page.name, tag[:200])


def _luminance(rgb):
    def channel(c):
        c = c / 255
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4
    r, g, b = (channel(float(x)) for x in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def _rgb(css):
    return [float(x) for x in re.findall(r"[\d.]+", css)[:3]]


@pytest.mark.parametrize("mode", ["light", "dark"])
def test_the_solution_heading_reads_at_the_contrast_wcag_asks(site, visit, mode):
    # WCAG 2 AA: 4.5:1 for text of normal size, in both of the theme's modes
    visit.page.goto(site + NB01)
    visit.page.evaluate(f"document.documentElement.dataset.theme = '{mode}'")
    fg, bg = visit.page.evaluate("""() => {
        const s = document.querySelector('details.solution > summary');
        let el = s, bg = 'rgba(0, 0, 0, 0)';
        while (el && (bg === 'rgba(0, 0, 0, 0)' || bg === 'transparent')) {
            bg = getComputedStyle(el).backgroundColor; el = el.parentElement; }
        return [getComputedStyle(s).color, bg]; }""")
    lighter, darker = sorted((_luminance(_rgb(fg)), _luminance(_rgb(bg))), reverse=True)
    ratio = (lighter + 0.05) / (darker + 0.05)
    assert ratio >= 4.5, (mode, fg, bg, round(ratio, 2))


@pytest.mark.parametrize("term", ["target", "window", "encoder", "LAP"])
def test_search_snippets_read_as_text(site, visit, term):
    # no TeX source of a formula, and none of the theme's button labels
    _search(visit, site, term)
    visit.page.wait_for_timeout(1500)                       # the snippets arrive after the list
    snippets = visit.page.eval_on_selector_all("#search-results ul.search li p.context", "els => els.map(e => e.innerText)")
    assert len(snippets) > 5, snippets
    # TeX's delimiters, its commands with or without their backslash
    tex = r"\\\(|\\\)|\\\[|\$\$|\\[A-Za-z]|\bmath(rm|cal|bf)\b|\bbig\("
    bad = [s for s in snippets if re.search(tex + "|System Settings|Light Dark", s)]
    assert not bad, bad[:3]


def test_the_page_a_result_opens_highlights_the_word(site, visit):
    _search(visit, site, "LAP")
    visit.page.locator("#search-results ul.search li a").first.click()
    visit.page.wait_for_load_state()
    assert "04_ha3c_mujoco" in visit.page.url
    visit.page.wait_for_selector("article span.highlighted", state="attached", timeout=5000)
    words = visit.page.eval_on_selector_all("article span.highlighted", "els => els.map(e => e.textContent.toLowerCase())")
    assert words and set(words) == {"lap"}, words[:5]


def test_the_decisions_write_their_formulas_as_math(built_site):
    # s_{k,t}, sigma^F and the rest render through MathJax, not as raw subscripts in the text
    page = (HTML / "docs" / "decisions.html").read_text()
    assert page.count('class="math') >= 40
    body = re.sub(r'<span class="math[^"]*">.*?</span>|<code\b.*?</code>|<pre>.*?</pre>', "", page, flags=re.S)
    text = _text(body)
    raw = re.findall(r"\S*(?:σ\^|_\{|\^\{)\S*", text)
    assert not raw, raw[:10]


def test_source_pages_have_titles_of_their_own(built_site):
    sources = sorted((HTML / "_modules").rglob("*.html"))
    sources = [p for p in sources if p.name != "index.html" or p.parent != HTML / "_modules"]
    assert len(sources) > 20
    titles = {p: _title(p) for p in sources}
    api_titles = {_title(p) for p in (HTML / "_generated" / "api").glob("*.html")}
    shared = [t for t in titles.values() if t in api_titles or not html.unescape(t).startswith("Source of ")]
    assert not shared, shared[:5]


def test_api_docstrings_render_as_text_not_as_preformatted_blocks(built_site):
    # the package's plain-text docstrings (|x|, indented formulas) are made reStructuredText at build time
    plain = {p.name: p.read_text().count("docstring-plain") for p in (HTML / "_generated" / "api").glob("*.html")}
    assert not {k: v for k, v in plain.items() if v}, plain
    agent = (HTML / "_generated" / "api" / "ha3c_teach.agent.html").read_text()
    assert "|delta|" in _text(agent).replace(" ", "")
