#!/usr/bin/env bash
# Leave-one-subject-out with a fourth recipe (session 7): the third recipe (loso_v3.sh) plus
# procedural training subjects (`data.sources.synthetic_train_seeds [11, 12]`: twelve subjects of the
# six procedural classes, 12 engine pairs each, never the validation seed 1). Hypothesis tested:
# with 7 real subjects the network memorises "which part of this subject" instead of matching
# (docs/generalisation.md, "Memorisation"); more distinct subjects should push it to match.
# Decided before any of its numbers: seeds, 12 pairs per procedural subject (half the real ones', to
# keep a training near 18 min), and, for the session's budget, the held-out subjects cat and david
# (one quadruped, one human: the first of each alphabetically); once those two were training and
# time was left, centaur and dog (the next two alphabetically), decided before any test number.
#   bash reports/generalisation/loso_v4.sh cat david; bash reports/generalisation/loso_v4.sh centaur dog
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_run loso_v4 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.synthetic_train_seeds "[11, 12]" --data.sources.synthetic_pairs_per_subject 12 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 5
done
