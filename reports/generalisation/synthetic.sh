#!/usr/bin/env bash
# Protocol part (c): make_benchmark(seed=0) (3 classes x 2 poses x 2 partials, 2000 vertices; no model trained
# on it) with the shipped model: network alone, + ZoomOut, + dual, the default pipeline before session 11
# (expected-IoU mask ∪ ZoomOut), the default of session 11 (views: gated first), the default of session 12
# (the same, coarse meshes fitted on densified copies), the default since session 13 (the gate's own
# threshold on densified full shapes: one benchmark class has 1996 vertices) and session 12's candidate that was not adopted (the
# piecewise-rigid refinement's image gated by its score), and the default with template adaptation (session 14,
# `--adapt`, mmpartial.adapt). Resumable.
#   bash reports/generalisation/synthetic.sh     # -> reports/generalisation/synthetic/ (then python reports/tables.py)
#   ONLY_NEW=1 bash reports/generalisation/synthetic.sh   # sessions 20 and 16 alone -> reports/generalisation/synthetic_{rigid_agreement,second_opinion}/
#   ONLY_NEW=2 bash reports/generalisation/synthetic.sh   # session 20's default alone
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
common=(--config configs/eval/synthetic.yaml --init learned
        --synthetic "{seed: 0, n_classes: 3, poses_per_class: 2, partials_per_pose: 2, n_vertices: 2000}"
        --baselines.n_draws 10 --checkpoint mmpartial/models/shipped/default.ckpt --progress false)
out=runs/eval/synthetic-default
# session 16: the default pipeline since then (step 7, the axiomatic search's second opinion); collected on its own
# session 20: the default since then (the view step's rigid image where the network's features agree)
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated \
  --second_opinion proposals --out $out/learned-rigid-agreement
$PY eval.py --collect $out/learned-rigid-agreement --labels rigid_agreement --out reports/generalisation/synthetic_rigid_agreement
[ "${ONLY_NEW:-0}" = 2 ] && exit 0   # ONLY_NEW=2: the session-20 default alone
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated \
  --second_opinion proposals --view '{rigid_agreement: null}' --out $out/learned-second-opinion
$PY eval.py --collect $out/learned-second-opinion --labels second_opinion --out reports/generalisation/synthetic_second_opinion
[ "${ONLY_NEW:-0}" = 1 ] && exit 0   # ONLY_NEW=1: the session-16 and -20 settings alone (the others' records are committed)
$PY eval.py "${common[@]}" --refine off --out $out/learned-off
$PY eval.py "${common[@]}" --refine zoomout --out $out/learned-zoomout
$PY eval.py "${common[@]}" --refine dual --refine_settings "{}" --out $out/learned-dual
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --out $out/learned-default
s11='{articulated_score: null, min_partial_vertices: 0, min_full_vertices: 0}'  # the view step of session 11
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated --view "$s11" \
  --out $out/learned-gated
s12='{rigid_score_densified: 0.0665}'  # session 12's view step: one gate threshold at every resolution
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated --view "$s12" \
  --out $out/learned-gated12
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated --out $out/learned-gated13
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated \
  --view '{articulated_score: 0.0914, rigid_score_densified: 0.0665}' --out $out/learned-articulated   # session 12's candidate, not adopted
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated --adapt true \
  --cache runs/cache-adapt --out $out/learned-adapted   # session 14: the default with template adaptation (--adapt)
$PY eval.py --collect $out/learned-off $out/learned-zoomout $out/learned-dual $out/learned-default $out/learned-gated \
  $out/learned-gated12 $out/learned-gated13 $out/learned-articulated $out/learned-adapted \
  --labels network zoomout dual default gated gated12 gated13 articulated adapted \
  --out reports/generalisation/synthetic
