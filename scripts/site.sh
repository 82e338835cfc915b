#!/usr/bin/env bash
# Builds the course's website into site/_build/html from the committed notebooks (never executed here: the test
# suite runs them under nbval, so the site shows what it checked), docs/*.md and the package's docstrings.
# Offline: once the `docs` extra is installed nothing is fetched, at build time or by the pages (MathJax, RequireJS
# and the widget manager are served from site/_static/vendor).  Warnings are errors (-W --keep-going -n).
#   bash scripts/site.sh             build (installs the docs extra first if it is missing)
#   bash scripts/site.sh --browser   also install Debian's Chromium for tests/test_site.py when it is missing
#   bash scripts/site.sh --browser --no-build   install only (scripts/test.sh: the tests build the site themselves)
# Extra arguments after the flag go to sphinx-build.
set -euo pipefail
cd "$(dirname "$0")/.."
BROWSER=0 BUILD=1
if [ "${1:-}" = "--browser" ]; then BROWSER=1; shift; fi
if [ "${1:-}" = "--no-build" ]; then BUILD=0; shift; fi
[ -x .venv/bin/python ] && . .venv/bin/activate
if ! python -c "import sphinx, myst_nb, sphinx_book_theme, sphinx_copybutton, sphinxarg, playwright" 2>/dev/null; then
  python -m pip install --quiet -e ".[docs]"
fi
if [ "$BROWSER" = 1 ] && ! command -v chromium >/dev/null; then
  # playwright's own browser download reaches outside the package registries; Debian's Chromium does not.
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "tests/test_site.py needs Chromium: install it (Debian: apt-get install chromium) or set HA3C_CHROMIUM" >&2
  fi
fi
[ "$BUILD" = 1 ] || exit 0
export MPLBACKEND=Agg
# From scratch every time: an incremental build keeps source pages (_modules/) that link to objects that moved.
rm -rf site/_build/html
python -m sphinx -b html -E -W --keep-going -n -q site site/_build/html "$@"
echo "site built: site/_build/html/index.html"
