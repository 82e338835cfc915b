#!/usr/bin/env bash
# Sets up .venv and runs the whole test suite: unit tests, every notebook under nbval (run from the built wheel)
# and the website in a browser.
# pytest's exit code 5 ("no tests collected") fails this script like any other failure.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh docs                # docs: the website's extra, in the same install step
. .venv/bin/activate
export MPLBACKEND=Agg HA3C_FIGURES="${TMPDIR:-/tmp}/ha3c_test_figures"
# The course website: its extra and Debian's Chromium installed here; tests/conftest.py builds it (a build warning
# fails the tests that read it) while the other worker runs other tests, and tests/test_site.py reads it in Chromium.
bash scripts/site.sh --browser --no-build
rm -rf site/_build/html
# The course as a student gets it (tests/wheelcourse.py): the wheel built from this checkout, installed alone in a
# scratch folder, writes the notebooks into an empty folder there; nbval runs them in the `ha3c-wheel` kernel, which
# imports only that wheel and runs torch on another CPU kernel path, so a checked output that leans on one CPU's
# last digits fails on any machine.  The folder is inside the clone (ignored by git) only so that pytest names the
# notebooks' cells by distinct paths.
scratch="$PWD/.wheelcourse"
rm -rf "$scratch"
trap 'rm -rf "$scratch"' EXIT
python tests/wheelcourse.py "$scratch" >/dev/null
export HA3C_WHEEL_DIR="$scratch" JUPYTER_PATH="$scratch/jupyter"
# Both cores (pytest-xdist): each notebook's cells, and the website's browser tests, stay in one worker
# (conftest.py groups them); the longest work starts first.  HA3C_TEST_WORKERS=0 runs it in this one process.
python -m pytest -c pyproject.toml tests "$scratch/course" --nbval-lax --nbval-kernel-name ha3c-wheel --nbval-cell-timeout=900 \
  -p no:cacheprovider -n "${HA3C_TEST_WORKERS:-auto}" --dist loadgroup --no-loadscope-reorder "$@"
