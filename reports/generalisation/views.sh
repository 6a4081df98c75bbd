#!/usr/bin/env bash
# The rigid view step of the pipeline (mmpartial.views) on every subject's test set of the out-of-distribution
# protocol (runs/ood/<subject>, make_sets.py): VIEWS=single (session 11's first step, chosen by
# experiments/scan_views.py) or VIEWS=gated (the default since session 11, experiments/rigid_gate.py; since session
# 12 with the piecewise-rigid refinement, experiments/articulated_fit.py: OUT=views-articulated). No
# network: a pair the step does not place keeps the all-ones mask here, and collect.py's composite settings
# take the fifth recipe's committed default-pipeline record for it instead (what the pipeline does with it).
#   VIEWS=single|gated bash reports/generalisation/views.sh [subject ...]   # resumable; then collect.py, tables.py
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
VIEWS=${VIEWS:-single}
out=views; [ "$VIEWS" = single ] || out="views-$VIEWS"
VIEW=${VIEW:-"{}"}   # ViewConfig overrides; session 11's gate: VIEW='{articulated_score: null, min_partial_vertices: 0, min_full_vertices: 0}'
out=${OUT:-$out}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
for s in ${@:-cat centaur david dog horse michael victoria wolf}; do
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init none --refine off --views "$VIEWS" --view "$VIEW" \
    --name "${out}_$s" --out "runs/eval/$out/$s/none-off" --jobs "${JOBS:-1}" --progress false
done
