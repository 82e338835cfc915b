#!/usr/bin/env bash
# The shipped runs on the paper's other task suites, at a reduced budget (not the paper's):
#   BipedalWalkerHardcore-v3 (paper H.1, Table 6) and dmc:walker-run (paper H.2, Table 7),
#   presets ha3c and no_aug, seeds 0 and 1, with the options of the shipped Hopper-v4 runs
#   (data/README.md): 25K steps, 5K random start steps, batch 256, an evaluation every 2,500
#   steps over 10 episodes, 3,000 visited states, one torch thread per run, JOBS runs at a time.
#
#   bash scripts/ship_suites.sh            # from a clean checkout; hours (see data/README.md)
#
# Each run writes ROOT/<env folder>/<preset>_s<seed>/ (its log in train.log next to run.json).
# A finished run is skipped and an interrupted one resumed, so the script can be started again.
# When every run of an env has finished, its folders are copied into DATA/<env folder>/ by
# scripts/ship_runs.sh (without model.pt and state.pt) and its curves plotted against the paper.
# Every setting can be changed from the environment, e.g. for a dry run:
#   STEPS=1200 START=200 EVAL_FREQ=600 EVAL_EPISODES=1 ROOT=/tmp/s DATA=/tmp/s/data bash scripts/ship_suites.sh
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f .venv/bin/activate ] && . .venv/bin/activate
STEPS=${STEPS:-25000}
START=${START:-5000}
BATCH=${BATCH:-256}
EVAL_FREQ=${EVAL_FREQ:-2500}
EVAL_EPISODES=${EVAL_EPISODES:-10}
SAVE_STATES=${SAVE_STATES:-3000}
SEEDS=${SEEDS:-"0 1"}
PRESETS=${PRESETS:-"ha3c no_aug"}
JOBS=${JOBS:-2}
ROOT=${ROOT:-runs/suites}
DATA=${DATA:-data/runs}
# env id = folder name under ROOT and DATA
SUITES=${SUITES:-"BipedalWalkerHardcore-v3=bipedalwalkerhardcore-v3 dmc:walker-run=dmc-walker-run-v0"}

if [ -n "$(git status --porcelain --untracked-files=no 2>/dev/null)" ]; then
  echo "note: the checkout has local changes; each run.json's git_commit will end in +dirty" >&2
fi

one_run() {  # env folder preset seed
  local env=$1 folder=$2 preset=$3 seed=$4 out="$ROOT/$2/$3_s$4"
  if grep -q '"finished": true' "$out/run.json" 2>/dev/null; then
    echo "done already: $out"; return 0
  fi
  mkdir -p "$out"
  if [ -f "$out/state.pt" ]; then
    echo "resuming $out"
    python -m ha3c_teach train --resume "$out" --threads 1 --no-progress >>"$out/train.log" 2>&1
  else
    echo "starting $out"
    python -m ha3c_teach train --algo "$preset" --env "$env" --steps "$STEPS" --seed "$seed" --start-steps "$START" \
      --batch-size "$BATCH" --eval-freq "$EVAL_FREQ" --eval-episodes "$EVAL_EPISODES" --save-states "$SAVE_STATES" \
      --threads 1 --no-progress --out "$out" >"$out/train.log" 2>&1
  fi
  echo "finished $out: $(tail -n 1 "$out/train.log")"
}
export -f one_run
export STEPS START BATCH EVAL_FREQ EVAL_EPISODES SAVE_STATES ROOT

jobs_list=()
for pair in $SUITES; do
  for seed in $SEEDS; do
    for preset in $PRESETS; do
      jobs_list+=("${pair%%=*} ${pair#*=} $preset $seed")
    done
  done
done
printf '%s\n' "${jobs_list[@]}" | xargs -P "$JOBS" -L 1 bash -c 'one_run $0 $1 $2 $3'

for pair in $SUITES; do
  folder=${pair#*=}
  bash scripts/ship_runs.sh "$ROOT/$folder" "$DATA/$folder"
  python -m ha3c_teach plot "$DATA/$folder" --out "$DATA/$folder/curves.png"
done
