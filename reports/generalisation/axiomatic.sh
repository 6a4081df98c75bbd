#!/usr/bin/env bash
# The axiomatic search (session 10's default: region proposals, no network) on every subject's test set
# of the out-of-distribution protocol (runs/ood/<subject>, made by make_sets.py). Nothing is trained, so
# every subject is unseen; nothing is chosen here (the search was chosen on the nested validation pairs,
# experiments/proposals.py).
# Since session 15 the search chooses among the proposals by a rigid fit (RefineConfig.proposal_select
# fit-refined, chosen on training-side validation, experiments/proposals_fit_refine.py): runs/eval/axiomatic-fit.
# SELECT=cost reproduces session 10's records (runs/eval/axiomatic).
#   bash reports/generalisation/axiomatic.sh [subject ...]   # resumable; then collect.py and tables.py
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
if [ "${SELECT:-}" = cost ]; then dir=axiomatic; extra=(--refine_settings.proposal_select cost); else dir=axiomatic-fit; extra=(); fi
for s in ${@:-cat centaur david dog horse michael victoria wolf}; do
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init multistart --refine dual "${extra[@]}" \
    --name "axiomatic_$s" --out "runs/eval/$dir/$s/multistart-dual" --jobs "${JOBS:-1}" --progress false
done
