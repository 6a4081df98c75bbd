#!/usr/bin/env bash
# Session 20's view-step change (the best rigid fit's image where the network's features agree along its map,
# ViewConfig.rigid_agreement 0.488, adopted on validation by experiments/rigid_features_gate.py and
# experiments/rigid_gate_real.py) read on the test sets. It can act only on a pair the view step leaves to the
# network path, so exactly the pairs the current default's committed records leave there are run again (the
# default pipeline); every other pair keeps its record (loose_features_per_pair.jsonl: session 19's default),
# which the new code reproduces (its branch comes after the others). Test readings: nothing is chosen from them.
#   bash reports/generalisation/rigid_agreement.sh          # resumable; SETS="loso cuts" picks parts
#   python reports/generalisation/rigid_agreement.py collect   # -> rigid_agreement.json, rigid_agreement_per_pair.jsonl
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
out=runs/eval/rigid_agreement
names() { $PY reports/generalisation/rigid_agreement.py names "$@"; }
for part in ${SETS:-loso cuts}; do
  if [ "$part" = loso ]; then
    for s in ${SUBJECTS:-cat centaur david dog horse michael victoria wolf}; do
      [ "$(names loso $s)" = "[]" ] && continue   # an empty list would select every pair
      $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout \
        --mask_rule expected_iou --union true --views gated --second_opinion proposals \
        --checkpoint runs/loso_v5/ckpt/loso_$s.ckpt --name "loso_v5_$s" --names "$(names loso $s)" \
        --out $out/loso/$s --progress false
    done
  else
    for dec in ${DECS:-1 0.1}; do
      [ "$(names cuts $dec)" = "[]" ] && continue
      $PY eval.py --config configs/eval/default.yaml --fold all --init learned --refine zoomout --mask_rule expected_iou \
        --union true --views gated --second_opinion proposals --checkpoint 'checkpoints/nested_fold{fold}.ckpt' \
        --decimate $dec --names "$(names cuts $dec)" --out $out/cuts-$dec --no-progress
    done
  fi
done
