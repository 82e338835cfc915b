#!/usr/bin/env bash
# Sets up .venv and runs the whole test suite: unit tests and every notebook under nbval.
# pytest's exit code 5 ("no tests collected") fails this script like any other failure.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MPLBACKEND=Agg HA3C_FIGURES="${TMPDIR:-/tmp}/ha3c_test_figures"
python -m pytest tests notebooks --nbval-lax --nbval-current-env --nbval-cell-timeout=900 -p no:cacheprovider "$@"
