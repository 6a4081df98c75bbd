#!/usr/bin/env bash
# Leave-one-subject-out with a seventh recipe (session 9): the fifth (loso_v5.sh: the third recipe with
# 12 epochs, width 64) with per-shape standardised inputs (model.input_norm: each HKS channel
# standardised by its area-weighted mean and deviation on its own shape, plus the shape's log area as
# a channel). Why: experiments/descriptor_robustness.py measured the HKS nearest-neighbour matching
# error between partial and full shape at 0.66 (normalised units) with the full shape's statistics and
# 0.39 with each shape's own, on the procedural validation subjects: the large-t channels are nearly
# constant on a shape but offset between the two shapes by the log area ratio, which the network must
# otherwise learn to cancel for every area ratio. Decided before any of its numbers: everything else
# as loso_v5.sh; held-out subjects cat, centaur and david, as the sixth recipe.
#   bash reports/generalisation/loso_v7.sh cat centaur david      (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  [ -d runs/ood/$s ] || "${PY:-.venv/bin/python}" reports/generalisation/make_sets.py --out runs/ood --subjects $s
  loso_run loso_v7 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 --model.input_norm true
done
