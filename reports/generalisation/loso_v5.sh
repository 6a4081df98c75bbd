#!/usr/bin/env bash
# Leave-one-subject-out with a fifth recipe (session 7): the third recipe (loso_v3.sh) trained for
# 12 epochs instead of 5. Why: the third recipe's models under-fit their own training pairs
# (train_fit.py: 0.503 against all-ones 0.489) and every validation curve was still rising at its last
# epoch. Decided before any of its numbers: 12 epochs (the shipped recipe's count), everything else
# as loso_v3.sh; held-out subject cat for the session's budget (the first alphabetically), then
# david (the first human) once cat's numbers, validation and test, were in: a second measurement of
# the same fixed recipe, nothing chosen from it; then centaur and dog (the next alphabetically) with
# the time left in the session; in session 8 the other four, so that the recipe covers all eight.
#   bash reports/generalisation/loso_v5.sh cat david centaur dog horse michael victoria wolf   (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_run loso_v5 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 12
done
