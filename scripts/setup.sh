#!/usr/bin/env bash
# Creates .venv and installs the package with its test extra.  torch is pinned to the
# CPU build first, so that pyproject's range is met without pulling a CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet "torch==2.13.0"
python -m pip install --quiet -e ".[test]"
# The extras for sweeps, peers and statistics (README "Sweeps, peers and statistics"): sb3, stats (rliable with
# pandas < 3), ray, tensorboard; about 45 s more on a fresh venv.
python -m pip install --quiet -e ".[sb3,stats,ray,tensorboard]"
python -m ipykernel install --sys-prefix --name python3 >/dev/null
