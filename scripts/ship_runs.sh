#!/usr/bin/env bash
# Copies finished run folders into data/runs/ without their (large) model.pt:
#   bash scripts/ship_runs.sh runs/hopper data/runs/hopper-v4
set -euo pipefail
src=$1; dst=$2
mkdir -p "$dst"
for run in "$src"/*/; do
  name=$(basename "$run")
  grep -q '"finished": true' "$run/run.json" 2>/dev/null || { echo "skip $name (not finished)"; continue; }
  mkdir -p "$dst/$name"
  cp "$run/run.json" "$run/evaluations.csv" "$dst/$name/"
  [ -f "$run/visited_states.npz" ] && cp "$run/visited_states.npz" "$dst/$name/"
  echo "shipped $name"
done
