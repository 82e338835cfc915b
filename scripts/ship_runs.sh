#!/usr/bin/env bash
# Copies the finished run folders under SRC into DST without their large model.pt and state.pt, and writes
# DST/RUNS.md (ha3c_teach/lab/ship.py), in the project's virtual environment:
#   bash scripts/ship_runs.sh runs/table1_hopper data/runs/table1_hopper
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
exec "$here/.venv/bin/python" -m ha3c_teach.lab.ship "$@"
