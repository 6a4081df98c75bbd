#!/usr/bin/env bash
# The default pipeline since session 11 (views: gated, then expected-IoU mask ∪ ZoomOut for the pairs the
# rigid view step does not place) on the 120 SHREC'16 CUTS shapes with the nested fold checkpoints: a test
# set, it reports (the gate was chosen on training-side validation, experiments/rigid_gate.py).
#   bash reports/eval/nested/views_gated.sh [extra eval.py flags, e.g. --jobs 2]   # resumable
#   DECIMATE=0.1 bash reports/eval/nested/views_gated.sh --jobs 2   # the full shapes at 10 % of their vertices
#   then python reports/eval/nested/views_gated_collect.py
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
# VIEW: ViewConfig overrides, OUT: the run folder; session 12's candidate (not adopted):
#   VIEW='{articulated_score: 0.0914, rigid_score_densified: 0.0665}' OUT=runs/eval/nested-gated/articulated bash reports/eval/nested/views_gated.sh --jobs 2
#   python reports/eval/nested/views_gated_collect.py --runs runs/eval/nested-gated/articulated --stem views_articulated
VIEW=${VIEW:-"{}"}
dec=(); out=${OUT:-runs/eval/nested-gated/default-pipeline}
if [ -n "${DECIMATE:-}" ]; then dec=(--decimate "$DECIMATE"); out="$out-$DECIMATE"; fi
$PY eval.py --config configs/eval/default.yaml --fold all --init learned --refine zoomout --mask_rule expected_iou \
  --union true --views gated --view "$VIEW" --checkpoint 'checkpoints/nested_fold{fold}.ckpt' "${dec[@]}" \
  --out "$out" --no-progress "$@"
