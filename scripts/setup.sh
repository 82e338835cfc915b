#!/usr/bin/env bash
# Creates .venv and installs the package with its test extra and the task suites' extras
# (box2d: BipedalWalker; dmc: the DeepMind Control suite).  torch is pinned to the
# CPU build first, so that pyproject's range is met without pulling a CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet "torch==2.13.0"
# swig first: Box2D (the box2d extra) builds with it where no wheel fits this Python.
python -m pip install --quiet "swig>=4,<5"
python -m pip install --quiet -e ".[test,box2d,dmc]"
# UMAP's numba kernels compile once and are cached on disk: on the other core, while the rest installs.
python -c "from ha3c_teach.course import state_maps; state_maps.warm_up()" >/dev/null 2>&1 & warm=$!
# The extras for sweeps, peers and statistics (docs/sweeps.md): sb3, stats (rliable with
# pandas < 3), ray, tensorboard; class: nbgrader, for `class DIR` (docs/teaching.md); about 45 s
# more on a fresh venv.  Arguments name more extras to install in the same step (scripts/test.sh:
# docs, for the website).
extras="sb3,stats,ray,tensorboard,class"
for e in "$@"; do extras="$extras,$e"; done
python -m pip install --quiet -e ".[$extras]"
python -m ipykernel install --sys-prefix --name python3 >/dev/null
wait "$warm" || echo "note: compiling UMAP's kernels ahead failed; notebook 05's first map will compile them" >&2
