"""Sphinx configuration of the course's website; `bash scripts/site.sh` builds it into site/_build/html.

The pages: the landing page (index.md), every notebook in notebooks/ with its stored outputs (never executed here),
every page in docs/, the reproduction page, and a reference generated at build time from the package itself (one
page per module, from the docstrings) and from the package's argument parser (sphinx-argparse).  The local extension
_ext/ha3c_site.py does the generating, folds each exercise's solution under it, links D-numbers to docs/decisions.md
and adds the "run it yourself" note.  Nothing is fetched at build time or at reading time: MathJax, RequireJS and the
widget manager are served from _static/vendor (see its VENDOR.md).
"""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(ROOT))

project = "ha3c_teach"
html_title = "HA3C, taught and reimplemented"
author = "the ha3c_teach authors"
copyright = "the ha3c_teach authors, MIT licence"

extensions = [
    "myst_nb",                  # notebooks and Markdown (it loads myst_parser)
    "sphinx.ext.autodoc",
    "sphinx.ext.viewcode",
    "sphinx_copybutton",
    "sphinxarg.ext",            # the CLI page, from the package's argparse parser
    "ha3c_site",                # _ext/ha3c_site.py
]

# docs/ and notebooks/ live beside site/; ha3c_site copies them in as site/docs and site/notebooks (ignored by git).
exclude_patterns = ["_build", "_static", "_ext", "README.md", "**/.ipynb_checkpoints", "notebooks/solutions",
                    "notebooks/figures", "notebooks/README.md"]
root_doc = "index"

# The notebooks as committed: CI's nbval run executed them, so the site shows what CI checked.
nb_execution_mode = "off"
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 4            # docs link to each other's headings as page.md#heading-text
myst_dmath_double_inline = True

# Served from _static, never from a CDN.
mathjax_path = "vendor/mathjax/tex-mml-chtml.js"
nb_ipywidgets_js = {
    "vendor/require.js": {},
    "widgets-setup.js": {},         # where the manager finds its fonts; MathJax 2's Hub.Queue for its labels
    "vendor/html-manager/embed-amd.js": {},
}

autodoc_typehints = "none"          # signatures as written; a type name is not a page of this site
autodoc_member_order = "bysource"
autodoc_inherit_docstrings = False  # a method that overrides gymnasium's or torch's shows only its own docstring
autodoc_preserve_defaults = True    # defaults as written in the source ("progress=print", not "<built-in function print>")
autodoc_default_options = {"members": True, "show-inheritance": False}

html_theme = "sphinx_book_theme"
html_static_path = ["_static"]
html_css_files = ["site.css"]
# Lessons rank before the API entries whose names hold the searched word (the file says why).
html_search_scorer = str(Path(__file__).resolve().parent / "_static" / "scorer.js")
html_js_files = ["site.js"]          # the sidebar buttons above each article work on a narrow screen
html_theme_options = {
    "home_page_in_toc": True,
    "show_toc_level": 2,
    "use_download_button": True,
    "use_fullscreen_button": False,
    "navigation_with_keys": False,
}
html_context = {"default_mode": "light"}     # the theme reports an empty mode on a first visit otherwise
html_favicon = "_static/favicon.svg"         # else the browser asks for /favicon.ico, which the site has not
html_last_updated_fmt = None
html_copy_source = True
html_show_sourcelink = True

smartquotes_action = "qe"   # quotes and ellipses only: an option's "--" in a help text stays two hyphens

copybutton_exclude = ".linenos, .gp, .go"

# Warnings are errors (scripts/site.sh passes -W --keep-going -n).  None is silenced: a docstring that is not clean
# reStructuredText is shown as written (_ext/ha3c_site.py, plain_docstrings) rather than hiding its warnings.
nitpick_ignore_regex = [(r"py:.*", r"(torch|np|numpy|nn|gym|gymnasium|pd|plt|nbgrader)\..*")]
