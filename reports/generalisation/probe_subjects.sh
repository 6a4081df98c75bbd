#!/usr/bin/env bash
# A diagnosis training (session 26), not a recipe: does subject variety teach the network to condition its mask
# on the partial for a *new* subject of a kind it has seen many of? The eighth recipe with cat held out plus 36
# procedural training subjects (synthetic_subjects(65) .. (70): the six procedural kinds, 6 subjects each, 8
# engine draws a subject). experiments/subjects_probe.py then measures, on the unseen procedural subjects 63-64
# (new subjects of the same six kinds), how much the mask depends on the partial, against the eighth recipe's
# cat model (partial_dependence_probe.json: specificity 0.017). Reading fixed before the training: a margin of
# at least 0.10 says many subjects of a kind teach matching within that kind (the lever for real subjects is
# then many real-like subjects); less says subject variety alone does not (the lever is the architecture).
#   bash reports/generalisation/probe_subjects.sh        (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
loso_train probe_subjects cat --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
  --data.sources.pairs_per_subject 72 --trainer.max_epochs 5 \
  --data.sources.synthetic_train_seeds "[65, 66, 67, 68, 69, 70]" --data.sources.synthetic_pairs_per_subject 8
