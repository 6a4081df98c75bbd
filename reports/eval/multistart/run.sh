#!/usr/bin/env bash
# The axiomatic multi-start on all 120 SHREC'16 CUTS shapes with the current solver and stopping rule,
# with per-shape records (issues 13 and 16): the default truncated search in the three modes (the
# paper's ranking dual > LBO ~ SI at the same budget), the wider search, and the full search (every
# one of the 41 starts optimised until the stopping rule ends it, then SHOT selection; issue 13 item 3),
# and (session 10) the region proposals that replaced it as the default search, in the three modes.
#   bash reports/eval/multistart/run.sh [setting ...]     # resumable: evaluated shapes are skipped
#   FOLD=0 bash reports/eval/multistart/run.sh multistart-lbo multistart-si    # one fold's 40 shapes
#   FOLD=0 LIMIT=1 bash reports/eval/multistart/run.sh multistart-dual-full     # its first shape per class
#   FOLD=0 LIMIT=1 JOBS=2 bash reports/eval/multistart/run.sh multistart-lbo-full multistart-si-full
#       # the single-metric full searches on those 8 shapes (the paper's ranking at the full budget)
# then: python reports/eval/multistart/collect.py && python reports/tables.py
# No checkpoint is involved; the search settings are RefineConfig's defaults, fixed before these runs.
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-python}
JOBS=${JOBS:-1}
FOLD=${FOLD:-all}
LIMIT=${LIMIT:+--limit_per_class $LIMIT}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
runs=runs/eval/multistart
BALLS="--refine_settings.search balls"  # the paper's multi-start (the default search before session 10)
COST="--refine_settings.proposal_select cost"  # session 10's choice among the proposals
declare -A args=(
  [multistart-dual]="--refine dual $BALLS"
  [multistart-lbo]="--refine lbo $BALLS"
  [multistart-si]="--refine si $BALLS"
  [multistart-dual-wide]="--refine dual $BALLS --refine_settings.screen_iter 10 --refine_settings.n_keep 6"
  [multistart-dual-full]="--refine dual $BALLS --refine_settings.screen_iter 150 --refine_settings.n_keep 41 --refine_settings.ms_max_iter 1"
  [multistart-lbo-full]="--refine lbo $BALLS --refine_settings.screen_iter 150 --refine_settings.n_keep 41 --refine_settings.ms_max_iter 1"
  [multistart-si-full]="--refine si $BALLS --refine_settings.screen_iter 150 --refine_settings.n_keep 41 --refine_settings.ms_max_iter 1"
  # session 10: the default search, region proposals (mmpartial/proposals.py), in the three modes
  # (session 15: the session-10 choice among them, proposal_select cost, is no longer the default)
  [proposals-dual]="--refine dual $COST"
  [proposals-lbo]="--refine lbo $COST"
  [proposals-si]="--refine si $COST"
  # session 13: what `mmpartial localize --init multistart` ran, the gated rigid view step first
  [proposals-dual-gated]="--refine dual --views gated $COST"
  # session 15: the default choice, the proposal the partial fits best rigidly, refined
  # (proposal_select fit-refined, experiments/proposals_fit_refine.py), alone, per metric, and as shipped
  [proposals-fit-dual]="--refine dual"
  [proposals-fit-lbo]="--refine lbo"
  [proposals-fit-si]="--refine si"
  [proposals-fit-dual-gated]="--refine dual --views gated"
)
order=(multistart-dual multistart-lbo multistart-si multistart-dual-full multistart-dual-wide)
[ $# -gt 0 ] && order=("$@")
for name in "${order[@]}"; do
  echo "== $(date -Is) $name"
  # shellcheck disable=SC2086
  $PY eval.py --config configs/eval/default.yaml --fold "$FOLD" --init multistart ${args[$name]} \
      $LIMIT --jobs "$JOBS" --out "$runs/$name" --no-progress
done
echo "== $(date -Is) done"
