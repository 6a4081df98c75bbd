#!/usr/bin/env bash
# The axiomatic search (session 10's default: region proposals, no network) on every subject's test set
# of the out-of-distribution protocol (runs/ood/<subject>, made by make_sets.py). Nothing is trained, so
# every subject is unseen; nothing is chosen here (the search was chosen on the nested validation pairs,
# experiments/proposals.py).
#   bash reports/generalisation/axiomatic.sh [subject ...]   # resumable; then collect.py and tables.py
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
for s in ${@:-cat centaur david dog horse michael victoria wolf}; do
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init multistart --refine dual \
    --name "axiomatic_$s" --out "runs/eval/axiomatic/$s/multistart-dual" --jobs "${JOBS:-1}" --progress false
done
