#!/usr/bin/env bash
# Sets up .venv and runs the whole test suite: unit tests and every notebook under nbval.
# pytest's exit code 5 ("no tests collected") fails this script like any other failure.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MPLBACKEND=Agg HA3C_FIGURES="${TMPDIR:-/tmp}/ha3c_test_figures"
# The course website, read by tests/test_site.py in Debian's Chromium (--browser installs it); a build warning
# fails this script too, once the tests have run.
site=0; bash scripts/site.sh --browser || site=$?
# Both cores (pytest-xdist): each notebook's cells, and the website's browser tests, stay in one worker
# (conftest.py groups them); the longest work starts first.  HA3C_TEST_WORKERS=0 runs it in this one process.
python -m pytest tests notebooks --nbval-lax --nbval-current-env --nbval-cell-timeout=900 -p no:cacheprovider \
  -n "${HA3C_TEST_WORKERS:-auto}" --dist loadgroup --no-loadscope-reorder "$@"
[ "$site" = 0 ] || { echo "scripts/site.sh failed (exit $site): its warnings are above" >&2; exit "$site"; }
