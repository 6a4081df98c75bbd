#!/usr/bin/env bash
# The single-view step (mmpartial.views, chosen on training-side validation: experiments/scan_views.py) on
# every subject's test set of the out-of-distribution protocol (runs/ood/<subject>, make_sets.py). No
# network: a pair the step does not take keeps the all-ones mask here, and collect.py's composite setting
# takes the default pipeline's committed record for it instead (what the pipeline does with views: single).
#   bash reports/generalisation/views.sh [subject ...]   # resumable; then collect.py and tables.py
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
for s in ${@:-cat centaur david dog horse michael victoria wolf}; do
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init none --refine off --views single \
    --name "views_$s" --out "runs/eval/views/$s/none-off" --jobs "${JOBS:-1}" --progress false
done
