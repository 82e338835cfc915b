#!/usr/bin/env bash
# Runs the whole course on its small default budget: executes every notebook headless.
# Executed copies go to course_output/, their figures to course_output/figures/.
# HA3C_FULL=1 bash scripts/course.sh runs the full budgets instead (hours).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export HA3C_FIGURES="$PWD/course_output/figures"
mkdir -p course_output/figures
for nb in notebooks/*.ipynb; do
  echo "== $nb"
  jupyter nbconvert --to notebook --execute --ExecutePreprocessor.timeout=1800 \
    --output-dir course_output "$nb"
done
echo "executed notebooks in course_output/, figures in course_output/figures/"
